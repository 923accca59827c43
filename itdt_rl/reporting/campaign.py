"""The jobs of a results campaign (``scripts/results_runs.py``): train, score and export one
run; score one reference policy; score one Fig. 4a policy zero-shot at another scale; each
writes its record (:mod:`~itdt_rl.reporting.record_fields`) and is skipped if the record
exists, so a campaign cut short is continued by the same command.

The records are written by this process under ``docs/results/`` of :attr:`Campaign.root`;
the training and the scoring run with the :class:`~itdt_rl.reporting.learner.Learner`'s
library, in subprocesses.
"""
from __future__ import annotations

import argparse
import json
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from itdt_rl.reporting import record_fields
from itdt_rl.reporting.constants import ZERO_SHOT
from itdt_rl.reporting.learner import Learner
from itdt_rl.reporting.records import env_mapping
from itdt_rl.training.logs import read_scalars

#: The scoring protocol: the 16 seeded scoring episodes of ``python -m itdt_rl.evaluate``.
SCORING = ["episodes=16", "seed=12345", "plot_trajectories=false"]


@dataclass(frozen=True)
class Campaign:
    """Where a campaign's records go and which library learns.

    Args:
        root: the repository whose ``docs/results/<figure>/`` holds the records (and
            Fig. 4a's policy files that warm-started and zero-shot runs read).
        learner: the library that trains and scores.

    Examples:
        >>> import itdt_rl
        >>> root = Path(itdt_rl.__file__).resolve().parents[1]
        >>> source = Campaign(root, Learner(root, in_process=True)).warm_source("su_hatd3", 0)
        >>> source["init_from"]
        'docs/results/fig4a/runs/su_hatd3_seed0.policy.pt'
    """

    root: Path
    learner: Learner

    @property
    def fig4a_runs(self) -> Path:
        return self.root / "docs" / "results" / "fig4a" / "runs"

    def run_one(self, figure: str, algo: str, seed: int, frames: int, overrides: list[str],
                name: str, work: Path, out: Path, *, warm: dict | None = None) -> dict:
        """Trains, scores and exports one run; its record ``out/<name>.json`` (skipped if
        it exists). ``warm`` (:meth:`warm_source`): the run starts from that policy file
        (``train.init_from``), and its record names the source and holds ``WARM_START``
        among its overrides. The run's replay-holding checkpoint is deleted."""
        record_path = out / f"{name}.json"
        if record_path.exists():
            return json.loads(record_path.read_text())
        run_dir = work / name
        if run_dir.exists():
            shutil.rmtree(run_dir)  # an interrupted run: start it again
        start = time.perf_counter()
        self.learner.run(
            ["-m", "itdt_rl.train", f"algo={algo}", f"seed={seed}", "train.threads=1",
             "train.progress=false", "train.max_minutes=null", f"train.total_frames={frames}",
             "train.checkpoint_every=100000", f"hydra.run.dir={run_dir}", *overrides,
             *([f"train.init_from={self.root / warm['init_from']}"] if warm else [])],
            work / f"{name}.train.log")
        wall = time.perf_counter() - start
        env_overrides = [o for o in overrides if o.startswith("env.")]
        self.learner.run(["-m", "itdt_rl.evaluate", f"policy={run_dir}", *SCORING,
                          f"hydra.run.dir={run_dir}/score", *env_overrides],
                         work / f"{name}.eval.log")
        self.learner.run(["-m", "itdt_rl.export", str(run_dir), str(out / f"{name}.policy.pt")],
                         work / f"{name}.export.log")
        scalars = {k: list(zip(*v, strict=True)) for k, v in read_scalars(run_dir).items()}
        config = run_dir / "config.yaml"
        algo_config = yaml.safe_load(config.read_text())["algo"] if config.is_file() else None
        record = record_fields.run_record(
            figure=figure, name=name, algo=algo, seed=seed, overrides=overrides, warm=warm,
            commit=self.learner.commit(), budget_frames=frames,
            trained=json.loads((run_dir / "summary.json").read_text()), wall_seconds=wall,
            scored=json.loads((run_dir / "score" / "summary.json").read_text()),
            run_curve=record_fields.curve(scalars["eval_utility"], dict(scalars["frames"]),
                                          dict(scalars["frames_per_s"])),
            algo_config=algo_config)
        record_path.write_text(json.dumps(record, indent=1) + "\n")
        (run_dir / "checkpoints" / "last.pt").unlink(missing_ok=True)  # the replay: gigabytes
        return record

    def _fig4a_source(self, name: str, what: str) -> tuple[Path, dict]:
        source, policy = self.fig4a_runs / f"{name}.json", self.fig4a_runs / f"{name}.policy.pt"
        if not source.is_file() or not policy.is_file():
            raise SystemExit(f"no Fig. 4a policy {str(policy)!r} (and its record) to {what}")
        return policy, json.loads(source.read_text())

    def warm_source(self, algo: str, seed: int, tag: str = "") -> dict:
        """Fig. 4a's policy file of ``algo``, ``seed`` (and ``tag``) that a warm-started
        run starts from, and what its record says of it: the path, the source run's
        learner (commit) and budget. A SystemExit naming the file if it or its record is
        missing."""
        policy, src = self._fig4a_source(f"{algo}_seed{seed}{tag}", "warm-start from")
        return {"init_from": str(policy.relative_to(self.root)), "source_commit": src["commit"],
                "source_frames": src["frames"], "source_updates": src["updates"]}

    def reference_one(self, figure: str, policy: str, overrides: list[str], name: str,
                      work: Path, out: Path, extra: dict | None = None) -> dict:
        """Scores the reference ``policy`` on the 16 scoring episodes; its record
        ``out/<name>.json`` (updated with ``extra``), skipped if it exists."""
        record_path = out / f"{name}.json"
        if record_path.exists():
            return json.loads(record_path.read_text())
        run_dir = work / name
        work.mkdir(parents=True, exist_ok=True)
        if self.learner.in_process:
            from itdt_rl.evaluate import evaluate
            scored = evaluate(policy, env_mapping(overrides), 16, 12345, run_dir,
                              plot_trajectories=False)
        else:
            self.learner.run(["-m", "itdt_rl.evaluate", f"policy={policy}", *SCORING,
                              f"hydra.run.dir={run_dir}", *overrides], work / f"{name}.eval.log")
            scored = json.loads((run_dir / "summary.json").read_text())
        record = record_fields.reference_record(
            figure=figure, name=name, policy=policy, overrides=overrides,
            commit=self.learner.commit(), scored=scored, extra=extra)
        record_path.write_text(json.dumps(record, indent=1) + "\n")
        return record

    def zero_shot_one(self, figure: str, algo: str, seed: int, overrides: list[str], tag: str,
                      work: Path) -> dict:
        """Scores Fig. 4a's ``algo`` seed ``seed`` policy file zero-shot at the env of
        ``overrides``; its record in ``docs/results/<figure>/zero_shot/``, with the source
        run's learner (commit) and budget, so that the page names them."""
        policy, src = self._fig4a_source(f"{algo}_seed{seed}", "score zero-shot")
        out = self.root / "docs" / "results" / figure / "zero_shot"
        out.mkdir(parents=True, exist_ok=True)
        extra = {"algo": algo, "seed": seed, "overrides": [*overrides, ZERO_SHOT],
                 "source": str(policy.relative_to(self.root)),
                 "scored_with": self.learner.commit(), "commit": src["commit"],
                 **{k: src[k] for k in ("frames", "updates", "wall_minutes")}}
        return self.reference_one(figure, str(policy), overrides, f"{algo}_seed{seed}{tag}",
                                  work / "zero_shot", out, extra)


def check_arguments(args: argparse.Namespace) -> None:
    """A ``ValueError`` naming the offending value if the command line of
    ``scripts/results_runs.py`` asks for something it cannot do, before any work starts.

    Examples:
        >>> args = argparse.Namespace(jobs=1, frames=10, warm_tag="", warm_from=None,
        ...     zero_shot=False, references=["greedy"], point=None, overrides=["algo=td3"],
        ...     tag="", at=None)
        >>> check_arguments(args)
        Traceback (most recent call last):
        ...
        ValueError: a reference takes env.* overrides only, got ['algo=td3']
    """
    if args.jobs < 1:
        raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
    if args.frames < 1:
        raise ValueError(f"--frames must be positive, got {args.frames}")
    if args.warm_tag and not args.warm_from:
        raise ValueError(f"--warm-tag {args.warm_tag!r} goes with --warm-from")
    if args.warm_from and (args.zero_shot or args.references):
        raise ValueError("--warm-from trains: not with --zero-shot or --references")
    if args.point is not None and not args.zero_shot:
        raise ValueError(f"--point {args.point} goes with --zero-shot")
    if args.point is not None and (args.overrides or args.tag):
        raise ValueError(f"--point replaces --tag and the overrides after --, got --tag "
                         f"{args.tag!r} and {args.overrides}")
    if args.zero_shot:
        points = args.point if args.point is not None else [[args.tag, *args.overrides]]
        bad = [o for _, *overrides in points for o in overrides if not o.startswith("env.")]
        if bad or args.at is not None:
            raise ValueError(f"--zero-shot takes env.* overrides only and no --at, got {bad}"
                             + (f" and --at {args.at!r}" if args.at is not None else ""))
    if args.references:
        bad = [o for o in args.overrides if not o.startswith("env.")]
        if bad:
            raise ValueError(f"a reference takes env.* overrides only, got {bad}")
