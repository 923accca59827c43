"""Exports a trained policy to share: ``python -m itdt_rl.export RUN_DIR FILE`` (``itdt-export``).

The policy file holds the policy alone: its weights and the env and model configs that
rebuild it, as ``torch.save`` of tensors and plain data (no optimizer, critic or replay
state; a few kB to a few MB)::

    {"format": "itdt_rl-policy", "version": 1,
     "env": {...}, "model": {...},                     # ITDTConfig / ModelConfig as dicts
     "policy": {name: tensor, ...},                    # the joint policy's state_dict
     "source": {"algo": ..., "seed": ..., "iteration": ..., "frames": ...}}

It loads with ``torch.load(..., weights_only=True)`` (so loading it runs no code), and
``python -m itdt_rl.evaluate policy=FILE`` scores it like its run directory.

Examples (shell)::

    python -m itdt_rl.export outputs/su_hatd3/2026-12-14/10-00-00 su_hatd3.pt
    python -m itdt_rl.evaluate policy=su_hatd3.pt episodes=16
"""
from __future__ import annotations

import argparse
import logging
from pathlib import Path

from itdt_rl.training import checkpoint as ckpt
from itdt_rl.training import policy_file

logger = logging.getLogger(__name__)


def policy_file_state(state: dict) -> dict:
    """The policy file contents of a loaded training checkpoint: weights and configs.

    Examples:
        >>> state = {"config": {"env": {"num_uavs": 1}, "model": {"actor_cells": [8]},
        ...                     "algo": {"name": "matd3"}, "seed": 0},
        ...          "policy": {}, "iteration": 3, "frames": 30}
        >>> out = policy_file_state(state)
        >>> out["format"], out["env"], out["source"]
        ('itdt_rl-policy', {'num_uavs': 1}, {'algo': 'matd3', 'seed': 0, 'iteration': 3, 'frames': 30})
    """
    config = state["config"]
    return {
        "format": ckpt.POLICY_FORMAT,
        "version": ckpt.VERSION,
        "env": dict(config["env"]),
        "model": dict(config["model"]),
        "policy": dict(state["policy"]),
        "source": {
            "algo": (config.get("algo") or {}).get("name"),
            "seed": config.get("seed"),
            "iteration": state.get("iteration"),
            "frames": state.get("frames"),
        },
    }


def export_policy(source: Path | str, out: Path | str, *, overwrite: bool = False) -> Path:
    """Writes the policy of a run directory or checkpoint ``source`` to the file ``out``.

    Everything is checked before ``out`` is written: ``source`` must be a loadable
    checkpoint whose weights fit its config, and ``out`` must not exist (unless
    ``overwrite``) nor be a directory. The file is written atomically and read back.

    Raises:
        FileNotFoundError: no checkpoint at ``source``.
        FileExistsError: ``out`` exists and ``overwrite`` is false.
        ValueError: ``source`` is not a valid checkpoint, or ``out`` is a directory.

    Examples:
        >>> import tempfile
        >>> from itdt_rl.train import train
        >>> run_dir = Path(tempfile.mkdtemp())
        >>> _ = train({
        ...     "env": {"num_uavs": 1, "num_sensors": 2, "episode_length": 3},
        ...     "model": {"actor_cells": [8], "sensor_actor_cells": [8], "critic_cells": [8]},
        ...     "replay": {"capacity": 100, "batch_size": 4},
        ...     "train": {"num_envs": 2, "total_frames": 6, "updates_per_iteration": 0,
        ...               "eval_episodes": 1, "progress": False}}, run_dir=run_dir)
        >>> path = export_policy(run_dir, run_dir / "policy.pt")
        >>> policy, env = policy_file.load_policy(path)
        >>> env.num_sensors, path.stat().st_size < ckpt.checkpoint_path(run_dir).stat().st_size
        (2, True)
        >>> export_policy(run_dir, path)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        FileExistsError: '.../policy.pt' exists; pass overwrite=True (--force) to replace it
    """
    out = Path(out)
    if out.is_dir():
        raise ValueError(f"the policy file {str(out)!r} is a directory; name a file")
    if out.exists() and not overwrite:
        raise FileExistsError(f"{str(out)!r} exists; pass overwrite=True (--force) to replace it")
    source = Path(source)
    checkpoint = ckpt.checkpoint_path(source) if source.is_dir() else source
    state = ckpt.load_checkpoint(checkpoint)
    policy_file.policy_from_state(state, checkpoint)  # the weights fit the config
    ckpt.save_atomic(policy_file_state(state), out)
    policy_file.load_policy(out)  # reads back
    logger.info("exported the policy of %s to %s (%d bytes)", source, out, out.stat().st_size)
    return out


def main(argv: list[str] | None = None) -> int:
    """The command line: ``itdt-export RUN_DIR FILE [--force]``; returns the exit status.

    Examples:
        >>> main(["no/such/run", "policy.pt"])
        Traceback (most recent call last):
        ...
        SystemExit: 2
    """
    parser = argparse.ArgumentParser(
        prog="itdt-export", description="Write the trained policy of a run to a file to share.")
    parser.add_argument("source", help="a training run directory or its checkpoints/last.pt")
    parser.add_argument("file", help="the policy file to write (e.g. policy.pt)")
    parser.add_argument("--force", action="store_true", help="replace an existing file")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        export_policy(args.source, args.file, overwrite=args.force)
    except (ValueError, OSError) as error:
        parser.error(str(error))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
