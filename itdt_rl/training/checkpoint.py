"""Checkpoints: everything a resumed run needs, written atomically."""
from __future__ import annotations

import os
import random
from pathlib import Path

import numpy as np
import torch

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.modules.builders import ModelConfig, build_joint_policy
from itdt_rl.modules.policy import JointPolicy

CHECKPOINT_DIR = "checkpoints"
LAST = "last.pt"


def checkpoint_path(run_dir: Path | str) -> Path:
    """The latest checkpoint of a run.

    Examples:
        >>> checkpoint_path("outputs/run").as_posix()
        'outputs/run/checkpoints/last.pt'
    """
    return Path(run_dir) / CHECKPOINT_DIR / LAST


def rng_state() -> dict:
    """The global RNG states of torch, numpy and Python.

    Examples:
        >>> state = rng_state(); a = torch.rand(1); set_rng_state(state)
        >>> torch.equal(torch.rand(1), a)
        True
    """
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}


def set_rng_state(state: dict) -> None:
    """Restores :func:`rng_state` (see its example).

    Examples:
        >>> set_rng_state(rng_state())
    """
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])


def save_atomic(obj: dict, path: Path) -> None:
    """``torch.save`` to a temporary file, then an atomic rename: never a torn file.

    Examples:
        >>> import tempfile
        >>> path = Path(tempfile.mkdtemp()) / "a" / "state.pt"
        >>> save_atomic({"x": 1}, path)
        >>> torch.load(path), sorted(p.name for p in path.parent.iterdir())
        ({'x': 1}, ['state.pt'])
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def load_checkpoint(path: Path | str) -> dict:
    """Loads a checkpoint (a file or a run directory), with a clear error for a missing
    or foreign file.

    Examples:
        >>> load_checkpoint("no/such/run")
        Traceback (most recent call last):
        ...
        FileNotFoundError: no checkpoint at 'no/such/run'
    """
    path = Path(path)
    if path.is_dir():
        path = checkpoint_path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {str(path)!r}")
    state = torch.load(path, map_location="cpu", weights_only=False)
    if not isinstance(state, dict) or "policy" not in state or "config" not in state:
        raise ValueError(f"{str(path)!r} is not an itdt_rl training checkpoint")
    return state


def load_policy(path: Path | str) -> tuple[JointPolicy, ITDTConfig]:
    """The trained joint policy of a checkpoint (or run directory), and its env config.

    Examples:
        >>> import tempfile
        >>> from itdt_rl.training.config import RunConfig
        >>> from itdt_rl.training.trainer import Trainer
        >>> run = RunConfig.from_mapping({
        ...     "env": {"num_uavs": 1, "num_sensors": 2, "episode_length": 3},
        ...     "model": {"actor_cells": [8], "sensor_actor_cells": [8], "critic_cells": [8]},
        ...     "replay": {"capacity": 100, "batch_size": 4},
        ...     "train": {"num_envs": 2, "total_frames": 6, "updates_per_iteration": 0,
        ...               "eval_episodes": 1, "progress": False}})
        >>> run_dir = tempfile.mkdtemp()
        >>> _ = Trainer(run, run_dir).train()
        >>> policy, env_config = load_policy(run_dir)
        >>> env_config.num_sensors
        2
    """
    state = load_checkpoint(path)
    config = state["config"]
    env = ITDTConfig.from_mapping(config["env"])
    policy = build_joint_policy(env, ModelConfig.from_mapping(config.get("model") or {}))
    policy.load_state_dict(state["policy"])
    return policy, env
