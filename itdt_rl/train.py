"""Training entry point: ``python -m itdt_rl.train`` (or ``itdt-train``), a Hydra app.

Examples (shell)::

    python -m itdt_rl.train                                  # SU-HATD3 at paper scale
    python -m itdt_rl.train algo=matd3 env.num_uavs=10 seed=3
    python -m itdt_rl.train -m algo=su_hatd3,matd3 seed=0,1  # a multirun sweep
    python -m itdt_rl.train resume=outputs/su_hatd3/2026-12-14/10-00-00
"""
from __future__ import annotations

import logging
from pathlib import Path

import hydra
import yaml
from hydra.core.hydra_config import HydraConfig
from hydra.utils import to_absolute_path
from omegaconf import DictConfig, OmegaConf

from itdt_rl.registry import register
from itdt_rl.training.checkpoint import checkpoint_path
from itdt_rl.training.config import RunConfig
from itdt_rl.training.trainer import Trainer, run_config_dict
from itdt_rl.utils.cli import short_errors
from itdt_rl.utils.performance import keep_freed_memory

logger = logging.getLogger(__name__)
CONFIG_FILE = "config.yaml"

register()  # the parts' defaults, for the yaml's defaults lists (itdt_rl.registry)

# `hydra.run.dir: ${itdt_or:${resume},outputs/...}`: a resumed run keeps its own directory.
if not OmegaConf.has_resolver("itdt_or"):
    OmegaConf.register_new_resolver("itdt_or", lambda value, default: default if value is None else value)


def train(cfg: DictConfig | dict, run_dir: Path | str | None = None) -> dict:
    """Validates ``cfg``, then trains into ``run_dir`` (or resumes ``cfg.resume``).

    Every config value is checked before any work starts. A resumed run takes the config
    saved in its directory; the rows and checkpoints it already wrote are kept.

    Examples:
        >>> import tempfile
        >>> summary = train({
        ...     "env": {"num_uavs": 1, "num_sensors": 2, "episode_length": 3},
        ...     "model": {"actor_cells": [8], "sensor_actor_cells": [8], "critic_cells": [8]},
        ...     "replay": {"capacity": 100, "batch_size": 4},
        ...     "train": {"num_envs": 2, "total_frames": 6, "updates_per_iteration": 0,
        ...               "eval_episodes": 1, "progress": False}}, run_dir=tempfile.mkdtemp())
        >>> summary["frames"]
        6
        >>> train({"algo": {"updater": {"actor_lr": -1.0}}}, run_dir=tempfile.mkdtemp())
        Traceback (most recent call last):
        ...
        ValueError: algo.updater.actor_lr must be positive, got -1.0
    """
    container = OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else dict(cfg)
    resume = container.pop("resume", None)
    container.pop("hydra", None)
    if resume:
        run_dir = Path(to_absolute_path(str(resume)))
        if not checkpoint_path(run_dir).is_file():
            raise FileNotFoundError(f"resume={resume!r}: no checkpoint at {str(checkpoint_path(run_dir))!r}")
        saved = yaml.safe_load((run_dir / CONFIG_FILE).read_text())
        return Trainer(RunConfig.from_mapping(saved), run_dir, resume=True).train()
    run = RunConfig.from_mapping(container)
    if run_dir is None:
        run_dir = Path(HydraConfig.get().runtime.output_dir)
    run_dir = Path(run_dir)
    if checkpoint_path(run_dir).exists():
        raise FileExistsError(
            f"{str(run_dir)!r} already holds a run; pass resume={str(run_dir)!r} to continue it"
        )
    # The one build of the run: each part checks its values as it is built, before the
    # trainer writes anything into run_dir.
    trainer = Trainer(run, run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / CONFIG_FILE).write_text(yaml.safe_dump(run_config_dict(run), sort_keys=False))
    return trainer.train()


@hydra.main(config_path="conf", config_name="config", version_base="1.3")
@short_errors  # a bad value: its message, naming the key; HYDRA_FULL_ERROR=1: the traceback
def main(cfg: DictConfig) -> float | None:
    """The Hydra app; returns the final evaluation return (for sweepers)."""
    keep_freed_memory()  # reuse big freed buffers: the update's pair tensors are tens of MB
    summary = train(cfg)
    logger.info("done: %s", summary)
    return summary.get("eval_return")


if __name__ == "__main__":
    main()
