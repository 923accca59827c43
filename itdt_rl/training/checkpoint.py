"""Checkpoints and policy files: plain data, written atomically, loaded without running code.

Two file kinds, both ``torch.save`` of a dict of tensors and plain Python data (dicts,
lists, tuples, strings, numbers, booleans, None), read back with
``torch.load(..., weights_only=True)``, which can only build those types: a file holding a
pickled object of any other class (or a callable) is refused, and nothing in it runs.

- A training checkpoint (``checkpoints/last.pt``, ``format: "itdt_rl-checkpoint"``): the
  run config, counters, the policy, loss and optimizer states and the RNG states
  (:func:`rng_state`). Its ``replay`` entry names the file beside it that holds
  the replay buffer's filled part (``checkpoints/replay-<iteration>.pt``,
  ``format: "itdt_rl-replay"``, :func:`itdt_rl.replay.replay_state_dict`; the larger
  file by far: docs/experiments.md gives both sizes), or is None once a finished run
  has removed it (see
  :func:`save_checkpoint_files`). A single-file checkpoint, whose ``replay`` entry is the
  replay state itself, loads too.
- A policy file (``format: "itdt_rl-policy"``, written by :mod:`itdt_rl.export`): the env
  and model configs and the policy's weights alone.

This module writes and reads the files and checks their format; rebuilding the policy a
checkpoint or policy file holds is :mod:`itdt_rl.training.policy_file`'s.
"""
from __future__ import annotations

import copy
import os
import pickle
import random
import re
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

CHECKPOINT_DIR = "checkpoints"
LAST = "last.pt"
CHECKPOINT_FORMAT = "itdt_rl-checkpoint"
POLICY_FORMAT = "itdt_rl-policy"
REPLAY_FORMAT = "itdt_rl-replay"
REPLAY_GLOB = "replay-*.pt*"
VERSION = 1
#: The entries every file of a format holds (besides ``format`` and ``version``).
REQUIRED_KEYS = {
    CHECKPOINT_FORMAT: ("config", "iteration", "frames", "elapsed", "best_eval", "last_eval",
                        "policy", "loss", "updater", "exploration_frames", "replay", "env_rng",
                        "rng"),
    POLICY_FORMAT: ("env", "model", "policy"),
    REPLAY_FORMAT: ("iteration", "replay"),
}
_KIND = {CHECKPOINT_FORMAT: "an itdt_rl training checkpoint", POLICY_FORMAT: "an itdt_rl policy file",
         REPLAY_FORMAT: "an itdt_rl replay file"}


class CheckpointError(ValueError):
    """A file that is not a loadable itdt_rl checkpoint or policy file; the message names
    the file and what is wrong with it.

    Examples:
        >>> isinstance(CheckpointError("'x.pt' is truncated"), ValueError)
        True
    """


def checkpoint_path(run_dir: Path | str) -> Path:
    """The latest checkpoint of a run.

    Examples:
        >>> checkpoint_path("outputs/run").as_posix()
        'outputs/run/checkpoints/last.pt'
    """
    return Path(run_dir) / CHECKPOINT_DIR / LAST


def rng_state() -> dict:
    """The global RNG states of torch, numpy and Python, as tensors and plain data.

    Examples:
        >>> state = rng_state(); a = torch.rand(1); set_rng_state(state)
        >>> torch.equal(torch.rand(1), a)
        True
        >>> sorted(state["numpy"]), type(state["python"][1])
        (['bit_generator', 'cached_gaussian', 'has_gauss', 'key', 'pos'], <class 'list'>)
    """
    name, key, pos, has_gauss, cached = np.random.get_state()
    version, internal, gauss_next = random.getstate()
    return {
        "torch": torch.get_rng_state(),
        "numpy": {"bit_generator": str(name), "key": torch.from_numpy(key.astype(np.int64)),
                  "pos": int(pos), "has_gauss": int(has_gauss), "cached_gaussian": float(cached)},
        "python": [version, list(internal), gauss_next],
    }


def set_rng_state(state: dict) -> None:
    """Restores :func:`rng_state` (see its example).

    Examples:
        >>> set_rng_state(rng_state())
    """
    torch.set_rng_state(state["torch"])
    n = state["numpy"]
    key = np.asarray(n["key"].numpy(), dtype=np.uint32)
    np.random.set_state((n["bit_generator"], key, int(n["pos"]), int(n["has_gauss"]),
                         float(n["cached_gaussian"])))
    version, internal, gauss_next = state["python"]
    random.setstate((int(version), tuple(int(x) for x in internal), gauss_next))


def on_cpu(obj: Any) -> Any:
    """``obj`` with every tensor in its dicts, lists and tuples on the CPU (a CPU tensor
    is kept as is, not copied).

    Examples:
        >>> on_cpu({"w": [torch.ones(1)], "n": (1, "a")})
        {'w': [tensor([1.])], 'n': (1, 'a')}
    """
    if isinstance(obj, torch.Tensor):
        return obj.cpu()
    if isinstance(obj, dict):
        out = copy.copy(obj)  # keeps the class and attributes of a state_dict's OrderedDict
        out.update((key, on_cpu(value)) for key, value in obj.items())
        return out
    if type(obj) in (list, tuple):
        return type(obj)(on_cpu(value) for value in obj)
    return obj


def save_atomic(obj: dict, path: Path) -> None:
    """``torch.save`` to a temporary file, then an atomic rename: never a torn file. Its
    tensors are saved on the CPU (:func:`on_cpu`), so that a run trained on a GPU loads
    on any machine.

    Examples:
        >>> import tempfile
        >>> path = Path(tempfile.mkdtemp()) / "a" / "state.pt"
        >>> save_atomic({"x": 1}, path)
        >>> torch.load(path), sorted(p.name for p in path.parent.iterdir())
        ({'x': 1}, ['state.pt'])
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(on_cpu(obj), tmp)
    os.replace(tmp, path)


def save_checkpoint_files(state: dict, replay: dict | None, run_dir: Path | str) -> Path:
    """Writes a training checkpoint ``state`` (without its replay) and the ``replay``
    state beside it, both or neither; returns the checkpoint's path.

    The replay goes first, to a file of its own named by the iteration
    (``replay-<iteration>.pt``); then ``last.pt``, which names it, replaces the old
    checkpoint atomically: that rename is the commit point. An interruption before it
    leaves the old pair (the old ``last.pt`` names the old replay file, still there); after
    it, only replay files that no checkpoint names, which this removes. ``replay=None``
    (a finished run that keeps no replay) writes a checkpoint that names none, and removes
    every replay file.

    Examples:
        >>> import tempfile
        >>> run_dir = Path(tempfile.mkdtemp())
        >>> state = {"iteration": 3, "frames": 30}
        >>> path = save_checkpoint_files(state, {"len": 0}, run_dir)
        >>> sorted(p.name for p in path.parent.iterdir()), torch.load(path)["replay"]
        (['last.pt', 'replay-00000003.pt'], 'replay-00000003.pt')
        >>> _ = save_checkpoint_files({"iteration": 4, "frames": 40}, None, run_dir)
        >>> sorted(p.name for p in path.parent.iterdir()), torch.load(path)["replay"] is None
        (['last.pt'], True)
    """
    path = checkpoint_path(run_dir)
    name = None
    if replay is not None:
        name = f"replay-{int(state['iteration']):08d}.pt"
        save_atomic({"format": REPLAY_FORMAT, "version": VERSION, "iteration": state["iteration"],
                     "replay": replay}, path.parent / name)
    save_atomic({**state, "replay": name}, path)
    for old in path.parent.glob(REPLAY_GLOB):
        if old.name != name:
            old.unlink()
    return path


def load_replay(state: dict, path: Path | str) -> dict:
    """The replay state of a loaded training checkpoint ``state`` read from ``path``: from
    the replay file it names (or, in a single-file checkpoint, from itself).

    Raises:
        CheckpointError: the checkpoint names no replay (a finished run removed it), its
            replay file is missing, or that file is not the checkpoint's.

    Examples:
        >>> load_replay({"iteration": 5, "replay": None}, "run/checkpoints/last.pt")
        Traceback (most recent call last):
        ...
        itdt_rl.training.checkpoint.CheckpointError: 'run/checkpoints/last.pt' cannot be resumed: the run finished at iteration 5 and its replay buffer was removed (train.keep_replay=false); its policy, networks and logs are kept; train a new run, or pass train.keep_replay=true to keep a run resumable
    """
    path = Path(path)
    replay = state["replay"]
    if isinstance(replay, Mapping):  # a single-file checkpoint: the replay state itself
        return dict(replay)
    if replay is None:
        raise CheckpointError(
            f"{str(path)!r} cannot be resumed: the run finished at iteration {state['iteration']} "
            "and its replay buffer was removed (train.keep_replay=false); its policy, networks "
            "and logs are kept; train a new run, or pass train.keep_replay=true to keep a run "
            "resumable")
    if not isinstance(replay, str) or Path(replay).name != replay:
        raise CheckpointError(f"{str(path)!r}: its replay entry must name a file beside it, "
                              f"got {replay!r:.100}")
    file = path.parent / replay
    if not file.is_file():
        raise CheckpointError(f"{str(path)!r} names the replay file {str(file)!r}, which is missing")
    saved = check_format(safe_load(file), file, (REPLAY_FORMAT,))
    if saved["iteration"] != state["iteration"]:
        raise CheckpointError(f"{str(file)!r} holds the replay of iteration {saved['iteration']!r}, "
                              f"but {str(path)!r} is of iteration {state['iteration']!r}")
    return saved["replay"]


#: How every file ``torch.save`` writes begins: a zip archive (torch >= 1.6), or the pickled
#: magic number of torch's legacy format.
_ZIP_HEAD = b"PK\x03\x04"
_LEGACY_TORCH_HEAD = b"\x80\x02\x8a\n"


def _load_failure(path: Path, error: Exception) -> str:
    """Why ``torch.load(path, weights_only=True)`` failed, in one line."""
    text = str(error)
    found = re.search(r"GLOBAL ([\w.]+)", text)
    if found:
        name = found.group(1)
        old = (" (checkpoints of itdt_rl before its plain-data format hold TensorDicts and "
               "numpy arrays: retrain, or load that trusted file with torch.load yourself)"
               if name.startswith(("tensordict.", "numpy.")) else "")
        return (f"it holds a pickled object ({name}), not only tensors and plain data; "
                f"refused without running it{old}")
    if path.stat().st_size == 0:
        return "the file is empty"
    with path.open("rb") as file:
        head = file.read(len(_LEGACY_TORCH_HEAD))
    if not head.startswith((_ZIP_HEAD, _LEGACY_TORCH_HEAD)):
        return f"it is not a torch file (it starts with {head[:4]!r}, not a zip archive)"
    if isinstance(error, pickle.UnpicklingError):
        detail = re.search(r"Unsupported operand \d+", text)
        return ("it is not a torch file of tensors and plain data"
                + (f" ({detail.group(0)})" if detail else ""))
    first = text.split(". ")[0].strip() or type(error).__name__
    return f"it is truncated or corrupted ({first})"


def safe_load(path: Path | str) -> Any:
    """``torch.load(path, weights_only=True)`` onto the CPU: tensors and plain data only.

    Raises:
        CheckpointError: the file is empty, truncated, not a torch file, or holds a
            pickled object other than tensors and plain data (which is never run).

    Examples:
        >>> import tempfile
        >>> path = Path(tempfile.mkdtemp()) / "x.pt"
        >>> torch.save({"w": torch.ones(2), "n": [1, "a", None]}, path)
        >>> safe_load(path)
        {'w': tensor([1., 1.]), 'n': [1, 'a', None]}
        >>> _ = path.write_bytes(path.read_bytes()[:40])
        >>> safe_load(path)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        itdt_rl.training.checkpoint.CheckpointError: cannot load '.../x.pt': it is truncated or corrupted (...)
    """
    path = Path(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "pickle protocol 4" of foreign files
            return torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError, TypeError,
            AttributeError, IndexError, KeyError, OverflowError, MemoryError) as error:
        raise CheckpointError(f"cannot load {str(path)!r}: {_load_failure(path, error)}") from error


def checkpoint_file(path: Path | str) -> Path:
    """The file a checkpoint path names: the file itself, or a run directory's
    ``checkpoints/last.pt``.

    Raises:
        FileNotFoundError: naming the path, when there is no such file.

    Examples:
        >>> import tempfile
        >>> run_dir = Path(tempfile.mkdtemp())
        >>> (run_dir / CHECKPOINT_DIR).mkdir(); (run_dir / CHECKPOINT_DIR / LAST).touch()
        >>> checkpoint_file(run_dir).relative_to(run_dir).as_posix()
        'checkpoints/last.pt'
        >>> checkpoint_file(run_dir / "other")
        Traceback (most recent call last):
        ...
        FileNotFoundError: no checkpoint at '.../other'
    """
    path = Path(path)
    if path.is_dir():
        path = checkpoint_path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {str(path)!r}")
    return path


def check_format(state: Any, path: Path, formats: tuple[str, ...]) -> dict:
    """``state`` if it is a dict of one of ``formats`` with all its entries, else an error.

    Raises:
        CheckpointError: naming ``path`` and what is wrong (not a dict, another format,
            another version, missing entries).

    Examples:
        >>> state = {"format": POLICY_FORMAT, "version": VERSION, "env": {}, "model": {}}
        >>> check_format(state, Path("p.pt"), (POLICY_FORMAT,))
        Traceback (most recent call last):
        ...
        itdt_rl.training.checkpoint.CheckpointError: 'p.pt' is an incomplete itdt_rl-policy file: it lacks ['policy']
        >>> check_format(state, Path("p.pt"), (CHECKPOINT_FORMAT,))
        Traceback (most recent call last):
        ...
        itdt_rl.training.checkpoint.CheckpointError: 'p.pt' is not an itdt_rl training checkpoint: it is an itdt_rl policy file
    """
    wanted = " or ".join(_KIND[f] for f in formats)
    where = f"{str(path)!r} is not {wanted}"
    if not isinstance(state, dict):
        raise CheckpointError(f"{where}: it holds a {type(state).__name__}, not a dict")
    fmt = state.get("format")
    if fmt not in formats:
        if isinstance(fmt, str) and fmt in _KIND:
            raise CheckpointError(f"{where}: it is {_KIND[fmt]}")
        shown = sorted(map(str, state))[:8]
        raise CheckpointError(f"{where}: its format is {fmt!r} (expected {' or '.join(map(repr, formats))}); "
                              f"it holds the keys {shown}")
    if state.get("version") != VERSION:
        raise CheckpointError(f"{str(path)!r}: {fmt} version {state.get('version')!r}, but "
                              f"this itdt_rl reads version {VERSION}")
    missing = [key for key in REQUIRED_KEYS[fmt] if key not in state]
    if missing:
        raise CheckpointError(f"{str(path)!r} is an incomplete {fmt} file: it lacks {missing}")
    config = state.get("config")
    if fmt == CHECKPOINT_FORMAT and not (
        isinstance(config, dict) and all(isinstance(config.get(k), dict) for k in ("env", "model"))
    ):
        raise CheckpointError(f"{str(path)!r}: its config is not a dict with 'env' and 'model' dicts")
    return state


def load_checkpoint(path: Path | str) -> dict:
    """Loads a training checkpoint (a file or a run directory) with :func:`safe_load`.

    Raises:
        FileNotFoundError: no such file (or no ``checkpoints/last.pt`` in the directory).
        CheckpointError: the file is not a complete itdt_rl training checkpoint.

    Examples:
        >>> load_checkpoint("no/such/run")
        Traceback (most recent call last):
        ...
        FileNotFoundError: no checkpoint at 'no/such/run'
        >>> import tempfile
        >>> path = Path(tempfile.mkdtemp()) / "foo.pt"
        >>> torch.save({"foo": 1}, path)
        >>> load_checkpoint(path)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        itdt_rl.training.checkpoint.CheckpointError: '.../foo.pt' is not an itdt_rl training checkpoint: its format is None (expected 'itdt_rl-checkpoint'); it holds the keys ['foo']
    """
    path = checkpoint_file(path)
    return check_format(safe_load(path), path, (CHECKPOINT_FORMAT,))
