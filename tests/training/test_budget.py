"""``train.max_minutes`` is a wall-clock budget: checkpoint writing counts toward it."""
from __future__ import annotations

from itdt_rl.training import trainer as trainer_module
from itdt_rl.training.config import RunConfig
from itdt_rl.training.trainer import Trainer

#: Up to 20 iterations of 10 frames (2 envs, T=5), a checkpoint after every one.
BUDGETED = {
    "seed": 1,
    "env": {"num_uavs": 2, "num_sensors": 3, "episode_length": 5},
    "model": {"actor_cells": [8], "sensor_actor_cells": [8], "critic_cells": [8]},
    "algo": {"name": "su_hatd3", "exploration": {"warmup_frames": 10}},
    "replay": {"capacity": 100, "batch_size": 8},
    "train": {"num_envs": 2, "total_frames": 200, "updates_per_iteration": 1,
              "eval_every": 1000, "eval_episodes": 2, "checkpoint_every": 1, "threads": 1,
              "progress": False, "max_minutes": 1.0},
}


class Clock:
    """A clock on which everything takes 1 ms per reading, except that writing a
    checkpoint takes 100 s."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        self.now += 1e-3
        return self.now


def test_checkpoint_time_counts_toward_the_budget(tmp_path, monkeypatch):
    clock = Clock()
    monkeypatch.setattr(trainer_module.time, "perf_counter", clock)
    save = Trainer.save_checkpoint

    def slow_save(self, **kwargs):
        clock.now += 100.0
        return save(self, **kwargs)

    monkeypatch.setattr(Trainer, "save_checkpoint", slow_save)
    summary = Trainer(RunConfig.from_mapping(BUDGETED), tmp_path).train()
    # iteration 1 takes milliseconds on this clock, so it is not out of time; its
    # checkpoint takes 100 s > the 60 s budget, so iteration 2 is the last (and it is
    # checkpointed too): two checkpoints, 200 s
    assert summary["iterations"] == 2
    assert 200.0 < summary["wall_seconds"] < 201.0
