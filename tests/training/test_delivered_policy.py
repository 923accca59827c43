"""What a run evaluates and saves: the actors' Polyak average (target actors) or the
last iterate, per train.eval_policy; SAC (no target actors) always delivers its actors."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from itdt_rl.training.checkpoint import load_checkpoint
from itdt_rl.training.config import RunConfig
from itdt_rl.training.trainer import Trainer

TINY = {
    "env": {"num_uavs": 2, "num_sensors": 3, "episode_length": 5},
    "model": {"actor_cells": [8], "sensor_actor_cells": [8], "critic_cells": [8],
              "pair_cells": [8]},
    "algo": {"exploration": {"warmup_frames": 10}, "updater": {"policy_delay": 1}},
    "replay": {"capacity": 100, "batch_size": 8},
    "train": {"num_envs": 2, "total_frames": 30, "updates_per_iteration": 4,
              "eval_episodes": 1, "progress": False, "threads": 1, "deliver": "last"},
}


@pytest.mark.parametrize("mode", ["target", "online"])
def test_the_checkpoint_holds_the_delivered_policy(mode, tmp_path):
    torch.manual_seed(0)
    run = RunConfig.from_mapping({**TINY, "train": {**TINY["train"], "eval_policy": mode}})
    trainer = Trainer(run, tmp_path)
    trainer.train()
    saved = load_checkpoint(tmp_path)["policy"]
    loss = trainer.algo.loss
    online = TensorDict.from_module(trainer.algo.policy).flatten_keys(".")
    target = loss.target_actor_network_params.flatten_keys(".")
    expected = target if mode == "target" else online
    other = online if mode == "target" else target
    assert all(torch.equal(saved[k], expected[k]) for k in expected.keys(True, True))
    # after 6 actor updates with tau = 0.005 the two differ, so the check means something
    assert any(not torch.equal(saved[k], other[k]) for k in other.keys(True, True))
