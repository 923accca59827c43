"""The sensors' difference credit (``sensor_advantage="difference"``): each sensor's
advantage is the slot's reward as it was minus its expectation over that sensor's choice,
checked against rewards given by hand and a uniform collecting policy, with the
refusals and the assembly.
"""
from __future__ import annotations

import pytest
import torch

from itdt_rl.assembly import AlgoConfig, build_algorithm
from itdt_rl.envs import ITDTEnv
from itdt_rl.envs.counterfactual import SlotModel
from itdt_rl.modules import ModelConfig
from itdt_rl.modules.builders import build_joint_policy
from itdt_rl.modules.probabilistic import make_probabilistic_policy
from itdt_rl.modules.values import make_pooled_value
from itdt_rl.objectives.ppo import MultiGroupPPOLoss
from tests.algorithms.conftest import FLAT, tiny_config

SCALE = 0.01


def _given_rewards(batch):
    """Counterfactual rewards known by hand: ``U(r, m) = 10 m + r`` whatever the batch."""
    b, t = batch.batch_size
    cfg = tiny_config()
    m = torch.arange(cfg.num_uavs, dtype=torch.float32)
    r = torch.arange(cfg.num_sensors, dtype=torch.float32).unsqueeze(-1)
    return (10.0 * m + r).expand(b, t, cfg.num_sensors, cfg.num_uavs)


def _loss(slot_model=_given_rewards, sensor_advantage="difference", **kwargs
          ) -> MultiGroupPPOLoss:
    cfg = tiny_config()
    model = ModelConfig(actor_cells=[8], sensor_actor_cells=[8], **FLAT)
    # a temperature of 1e6 makes the collecting sensors' categorical uniform to 1e-5
    policy = make_probabilistic_policy(build_joint_policy(cfg, model), sensor_temperature=1e6)
    return MultiGroupPPOLoss(policy, make_pooled_value(cfg, pair_cells=[4], head_cells=[4]),
                             sensor_advantage=sensor_advantage, slot_model=slot_model,
                             reward_scale=SCALE, **kwargs)


def _batch(loss):
    with torch.no_grad():
        rollout = ITDTEnv(tiny_config(), batch_size=[4], seed=0).rollout(3, loss.policy)
        return loss.estimate_advantages(rollout)


def test_the_advantage_is_the_reward_as_it_was_minus_its_expectation():
    torch.manual_seed(0)
    batch = _batch(_loss(normalize_advantage=False))
    n = tiny_config().num_uavs
    chosen = batch["sensor", "action"].argmax(-1).float()   # the one-hot sample
    # U(chosen) - mean_m U(m) = 10 (chosen - (N - 1) / 2): the sensor's own index cancels
    expected = SCALE * 10.0 * (chosen - (n - 1) / 2)
    assert torch.allclose(batch["sensor", "advantage"].squeeze(-1), expected, atol=1e-5)
    assert set(chosen.unique().tolist()) == set(range(n))   # every branch sampled


def test_the_advantage_is_standardized_and_moves_the_sensors_alone():
    torch.manual_seed(0)
    loss = _loss(normalize_advantage=False)
    torch.manual_seed(0)
    plain = _batch(loss)
    torch.manual_seed(0)
    loss = _loss()
    torch.manual_seed(0)
    batch = _batch(loss)
    raw = plain["sensor", "advantage"]
    assert torch.allclose(batch["sensor", "advantage"], (raw - raw.mean()) / raw.std(),
                          atol=1e-5)
    # the UAVs keep the advantages they have under the offloaded credit
    torch.manual_seed(0)
    offloaded = _loss(slot_model=None, sensor_advantage="offloaded")
    torch.manual_seed(0)
    other = _batch(offloaded)
    assert torch.equal(other["uav", "advantage"], batch["uav", "advantage"])
    assert not torch.allclose(other["sensor", "advantage"], batch["sensor", "advantage"])
    # at ratio 1 (no update) and no entropy, the sensors' objective is -mean(A)
    loss = _loss(normalize_advantage=False, sensor_entropy_coeff=0.0)
    torch.manual_seed(0)
    flat = _batch(loss).reshape(-1)
    objective, _ = loss.actor_loss(flat, "sensor")
    assert float(objective) == pytest.approx(-float(flat["sensor", "advantage"].mean()),
                                             rel=1e-5, abs=1e-7)


def test_the_environments_slot_model_credits_the_better_uav():
    # with the real slot model, a sensor's advantage is positive exactly where its choice
    # did better than its expectation: the sign of U(chosen) - mean U under a uniform policy
    torch.manual_seed(0)
    loss = _loss(SlotModel(tiny_config()), normalize_advantage=False)
    batch = _batch(loss)
    rewards = SlotModel(tiny_config())(batch)
    chosen = batch["sensor", "action"].argmax(-1, keepdim=True)
    expected = SCALE * (rewards.gather(-1, chosen) - rewards.mean(-1, keepdim=True))
    assert torch.allclose(batch["sensor", "advantage"], expected, atol=1e-4)
    assert torch.allclose(rewards.gather(-1, chosen)[..., 0, :], batch["next", "reward"],
                          rtol=1e-5, atol=1e-3)


@pytest.mark.parametrize("kwargs,match", [
    ({"sensor_advantage": "marginal"}, r"sensor_advantage must be one of \['team', "
     r"'offloaded', 'pair', 'difference'\], got 'marginal'"),
    ({"sensor_advantage": "difference", "slot_model": None}, "needs a slot_model"),
    ({"sensor_advantage": "difference", "slot_model": 3}, "needs a slot_model .* got 3"),
    ({"sensor_advantage": "offloaded", "slot_model": _given_rewards},
     "used by sensor_advantage='difference' only, got 'offloaded'"),
])
def test_bad_sensor_credit_is_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MultiGroupPPOLoss(make_probabilistic_policy(build_joint_policy(
            tiny_config(), ModelConfig([8], [8], **FLAT))),
            make_pooled_value(tiny_config(), pair_cells=[4]), **kwargs)


def test_the_assembly_passes_the_environments_slot_model():
    config = AlgoConfig.from_mapping({
        "objective": {"kind": "ppo", "sensor_advantage": "difference"},
        "updater": {"kind": "simultaneous_ppo"}, "exploration": {"kind": "on_policy"}})
    env = tiny_config()
    algo = build_algorithm(env, ModelConfig([8], [8], pair_cells=[4]), config)
    assert isinstance(algo.loss.slot_model, SlotModel)
    assert algo.loss.slot_model.config == env
