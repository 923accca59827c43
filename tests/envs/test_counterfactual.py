"""The slot's counterfactual rewards (one sensor moved, the rest held) against a slot worked
out by hand, and against the environment's own reward at the sensors' actual choices."""
from __future__ import annotations

import pytest
import torch

from itdt_rl.envs import ITDTConfig, ITDTEnv, offloading_decision
from itdt_rl.envs.counterfactual import SlotModel, counterfactual_rewards
from itdt_rl.envs.observation import STATE_KEYS


def _hand_slot():
    """Two UAVs at 100 and 200 steps/s, three sensors with nothing to send (the delay is the
    computing time alone), S^max 400/500/600, F^max 100. UAV 0's weights ask for S^max, UAV
    1's (action 0, w = 0.5) for half: task delays 4/5/6 s on UAV 0, 1/1.25/1.5 s on UAV 1,
    fidelity 100 on UAV 0 and 50 on UAV 1; n(r) = (0, 0, 1)."""
    cfg = ITDTConfig(num_uavs=2, num_sensors=3)
    uav_action = torch.tensor([[[0.0, 0.0, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0, 0.0]]])
    return cfg, dict(
        uav_index=torch.tensor([[0, 0, 1]]), uav_action=uav_action,
        sensor_position=torch.full((1, 3, 2), 500.0),
        uav_position=torch.tensor([[[0.0, 0.0], [1000.0, 1000.0]]]),
        frequency=torch.tensor([[100.0, 200.0]]), data_size=torch.zeros(1, 3),
        s_max=torch.tensor([[400.0, 500.0, 600.0]]), f_max=torch.full((1, 3), 100.0))


def test_every_alternative_matches_the_slot_worked_out_by_hand():
    cfg, slot = _hand_slot()
    out = counterfactual_rewards(config=cfg, **slot)[0]
    # as it was: UAV 0 holds sensors 0, 1 (makespan 4 + 5 = 9 s: 2 x (100 - 45) = 110),
    # UAV 1 sensor 2 (1.5 s: 50 - 7.5 = 42.5): 152.5
    # sensor 0 on UAV 1: UAV 0 {1} 100 - 25 = 75; UAV 1 {0, 2} 2.5 s: 2 x (50 - 12.5) = 75
    # sensor 1 on UAV 1: UAV 0 {0} 100 - 20 = 80; UAV 1 {1, 2} 2.75 s: 2 x 36.25 = 72.5
    # sensor 2 on UAV 0: 15 s > the 10 s deadline, 3 x (100 - 75 - 5) = 60; UAV 1 empty
    expected = torch.tensor([[152.5, 150.0], [152.5, 152.5], [60.0, 152.5]])
    assert torch.allclose(out, expected, atol=1e-4)


def test_chunks_do_not_change_the_result():
    env = ITDTEnv(ITDTConfig(num_uavs=3, num_sensors=5), batch_size=[6], seed=0)
    td = env.rollout(2)
    model = SlotModel(env.config)
    whole = model(td)
    index = offloading_decision(td["sensor", "action"])
    state = {name: td[key] for name, key in STATE_KEYS.items()}
    pieces = counterfactual_rewards(index, td["uav", "action"], config=env.config, chunk=5,
                                    **state)
    assert whole.shape == (6, 2, 5, 3)
    assert torch.allclose(whole, pieces)


def test_the_actual_choice_is_the_environments_reward():
    env = ITDTEnv(ITDTConfig(num_uavs=3, num_sensors=5), batch_size=[4], seed=1)
    td = env.rollout(3)
    rewards = SlotModel(env.config)(td)
    chosen = offloading_decision(td["sensor", "action"]).unsqueeze(-1)
    actual = rewards.gather(-1, chosen).squeeze(-1)                 # [B, T, R]
    expected = td["next", "reward"].expand_as(actual)
    assert torch.allclose(actual, expected, rtol=1e-5, atol=1e-3)


def test_bad_arguments_are_refused():
    cfg, slot = _hand_slot()
    with pytest.raises(ValueError, match="chunk must be a positive number of samples, got 0"):
        counterfactual_rewards(config=cfg, chunk=0, **slot)
    with pytest.raises(ValueError, match="SlotModel needs an ITDTConfig, got dict"):
        SlotModel({"num_uavs": 2})
