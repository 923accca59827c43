"""Suite-wide settings.

The parts' defaults are registered in Hydra's ConfigStore, for the tests that compose
``itdt_rl/conf/`` themselves (the apps register them on import: ``itdt_rl.registry``).

``ITDT_TEST_THREADS=N`` runs the suite with torch at ``N`` intra-op threads (each run of
the trainer still sets its own ``train.threads``). A float comparison that holds at one
thread count only (a bitwise equality of values that BLAS summed in another order) then
fails here instead of on a user's machine::

    ITDT_TEST_THREADS=1 python -m pytest -n 2 --dist loadfile -q
    ITDT_TEST_THREADS=2 python -m pytest -n 2 --dist loadfile -q
"""
from __future__ import annotations

import os

import pytest
import torch

from itdt_rl.registry import register

register()


def pytest_configure(config) -> None:
    threads = os.environ.get("ITDT_TEST_THREADS")
    if threads:
        torch.set_num_threads(int(threads))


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
