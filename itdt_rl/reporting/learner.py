"""The library that trains and scores a campaign's runs: a tree of this repository (the
working tree, or a git worktree of one commit) whose ``itdt_rl`` is run in subprocesses
(``cwd`` and ``PYTHONPATH`` at that tree's root), so that the process that writes the
records may be of another commit than the one that learns."""
from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Learner:
    """A tree whose library trains and scores.

    Args:
        code: the tree's root (its ``itdt_rl`` is the one run).
        in_process: whether ``code``'s library is the one this process imports: a
            reference of it is then scored in this process (a fresh one per reference
            costs more than the scoring).

    Examples:
        >>> import itdt_rl
        >>> here = Learner(Path(itdt_rl.__file__).resolve().parents[1], in_process=True)
        >>> len(here.commit())
        40
    """

    code: Path
    in_process: bool = False

    def run(self, args: list[str], log: Path) -> None:
        """``python ARGS`` with the tree's library, its output in ``log``; a
        ``CalledProcessError`` if it fails."""
        with log.open("w") as out:
            subprocess.run([sys.executable, *args], check=True, stdout=out,
                           stderr=subprocess.STDOUT, cwd=self.code,
                           env={**os.environ, "PYTHONPATH": str(self.code)})

    def commit(self) -> str:
        """The tree's commit (``git rev-parse HEAD``)."""
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              cwd=self.code, check=False).stdout.strip()


def checkout(commit: str, work: Path, repository: Path) -> Path:
    """A worktree of ``commit`` of ``repository`` at ``work/code-<12 hex>`` (made once), to
    train and score with; a ``SystemExit`` naming ``commit`` if it is not one of its commits.

    Examples:
        >>> import itdt_rl
        >>> checkout("no-such-commit", Path("/tmp"), Path(itdt_rl.__file__).parents[1])
        Traceback (most recent call last):
        ...
        SystemExit: --at 'no-such-commit': not a commit of this repository
    """
    full = subprocess.run(["git", "rev-parse", "--verify", f"{commit}^{{commit}}"],
                          cwd=repository, capture_output=True, text=True, check=False)
    if full.returncode != 0:
        raise SystemExit(f"--at {commit!r}: not a commit of this repository")
    path = work / f"code-{full.stdout.strip()[:12]}"
    if not path.exists():
        subprocess.run(["git", "worktree", "add", "--detach", str(path), full.stdout.strip()],
                       cwd=repository, check=True, capture_output=True)
    return path
