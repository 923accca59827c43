"""Shared fixtures of the experiment scripts' tests."""
from __future__ import annotations

import pytest


@pytest.fixture
def tiny_run(tmp_path):
    """A run directory of a tiny untrained SU-HATD3 (N=2, R=3, T=3): a policy to script."""
    from itdt_rl.training.config import RunConfig
    from itdt_rl.training.trainer import Trainer
    run = RunConfig.from_mapping({
        "env": {"num_uavs": 2, "num_sensors": 3, "episode_length": 3},
        "model": {"actor_cells": [8], "sensor_actor_cells": [8], "critic_cells": [8]},
        "replay": {"capacity": 100, "batch_size": 4},
        "train": {"num_envs": 2, "total_frames": 6, "updates_per_iteration": 0,
                  "eval_episodes": 1, "progress": False}})
    Trainer(run, tmp_path / "run").train()
    return tmp_path / "run"
