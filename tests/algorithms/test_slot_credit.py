"""The UAVs' weights credited on their slot's share (``weights_advantage="slot"``): the
advantage against a baseline of the UAV's own observation, its regression, the refusals
and the assembly, against numbers worked out by hand from the batch's entries.
"""
from __future__ import annotations

import pytest
import torch
from tensordict.nn import TensorDictModule
from torch import nn

from itdt_rl.assembly import AlgoConfig, build_algorithm
from itdt_rl.envs import ITDTEnv
from itdt_rl.modules import ModelConfig
from itdt_rl.modules.builders import build_joint_policy
from itdt_rl.modules.probabilistic import make_probabilistic_policy
from itdt_rl.modules.values import OWN_TASKS_VALUE, make_own_tasks_value, make_pooled_value
from itdt_rl.objectives.ppo import MultiGroupPPOLoss
from tests.algorithms.conftest import FLAT, tiny_config

#: The scale of the reward GAE and the baseline see.
SCALE = 0.01


class _TenTimesX(nn.Module):
    """A baseline known by hand: ``b_n = 10 x_n``, x_n the UAV's normalized abscissa (the
    first entry of its observation)."""

    def forward(self, observation):
        return 10.0 * observation[..., :1]


def _policy():
    cfg = tiny_config()
    model = ModelConfig(actor_cells=[8], sensor_actor_cells=[8], **FLAT)
    return make_probabilistic_policy(build_joint_policy(cfg, model), log_std_init=-1.0)


def _loss(baseline, **kwargs) -> MultiGroupPPOLoss:
    return MultiGroupPPOLoss(_policy(), make_pooled_value(tiny_config(), pair_cells=[4],
                                                          head_cells=[4]),
                             uav_advantage="split", weights_advantage="slot",
                             weights_baseline=baseline, reward_scale=SCALE, **kwargs)


def _given_baseline() -> TensorDictModule:
    return TensorDictModule(_TenTimesX(), in_keys=[("uav", "observation")],
                            out_keys=[OWN_TASKS_VALUE])


def _batch(loss: MultiGroupPPOLoss):
    with torch.no_grad():
        rollout = ITDTEnv(tiny_config(), batch_size=[4], seed=0).rollout(3, loss.policy)
        return loss.estimate_advantages(rollout)


def test_the_weights_advantage_is_the_slots_share_minus_the_baseline():
    torch.manual_seed(0)
    loss = _loss(_given_baseline(), normalize_advantage=False)
    batch = _batch(loss)
    share = batch["next", "uav", "reward_share"]                      # [B, T, N]
    x = batch["uav", "observation"][..., 0]                            # [B, T, N]
    expected = SCALE * share - 10.0 * x
    assert torch.allclose(batch["uav", "slot_advantage"].squeeze(-1), expected, atol=1e-6)
    assert torch.allclose(batch["uav", "own_tasks_target"].squeeze(-1), SCALE * share,
                          atol=1e-7)
    # the flight keeps the team's GAE, the sum of the UAVs' own
    own = batch["uav", "advantage"]
    assert torch.allclose(batch["uav", "team_advantage"],
                          own.sum(-2, keepdim=True).expand_as(own), atol=1e-6)


def test_the_slot_advantage_is_standardized_over_the_batch():
    torch.manual_seed(0)
    batch = _batch(_loss(_given_baseline()))
    raw = SCALE * batch["next", "uav", "reward_share"] - 10.0 * batch["uav", "observation"][..., 0]
    expected = (raw - raw.mean()) / raw.std()
    assert torch.allclose(batch["uav", "slot_advantage"].squeeze(-1), expected, atol=1e-5)


def test_the_weights_part_is_clipped_on_the_slot_advantage():
    # with the policy unchanged every ratio is 1, so the weights' term is -mean(A_slot)
    # and the flight's -mean(A_team): the objective is their sum, averaged over the UAVs
    torch.manual_seed(0)
    loss = _loss(_given_baseline(), normalize_advantage=False)
    batch = _batch(loss).reshape(-1)
    objective, _ = loss.actor_loss(batch, "uav")
    expected = -(batch["uav", "slot_advantage"] + batch["uav", "team_advantage"]).mean()
    assert float(objective) == pytest.approx(float(expected), rel=1e-5, abs=1e-7)


def test_the_baseline_is_regressed_on_the_scaled_share():
    torch.manual_seed(0)
    baseline = make_own_tasks_value(tiny_config(), pair_cells=[4], head_cells=[4])
    loss = _loss(baseline)
    batch = _batch(loss).reshape(-1)
    total, info = loss.value_loss(batch)
    with torch.no_grad():
        heads = loss.value_losses["central"].critic_network(batch.clone(False))["uav", "state_value"]
        b = baseline(batch.clone(False))[OWN_TASKS_VALUE]
    central = (heads - batch["uav", "value_target"]).square().mean()
    own = (b - SCALE * batch["next", "uav", "reward_share"].unsqueeze(-1)).square().mean()
    assert total.item() == pytest.approx((central + own).item(), rel=1e-5)
    assert sorted(info) == ["explained_variance", "explained_variance_own_tasks"]
    # and the value optimizer reaches it
    ids = {id(p) for p in loss.value_parameters()}
    assert all(id(p) in ids for p in baseline.parameters())


@pytest.mark.parametrize("kwargs,match", [
    ({"weights_advantage": "share"}, r"weights_advantage must be one of \['gae', 'slot'\], got 'share'"),
    ({"weights_advantage": "slot"}, r"needs uav_advantage='split', got 'own'"),
    ({"weights_advantage": "slot", "uav_advantage": "split"}, "needs a weights_baseline"),
    ({"weights_advantage": "gae", "uav_advantage": "split", "baseline": True},
     "used by weights_advantage='slot' only, got 'gae'"),
    ({"weights_advantage": "slot", "uav_advantage": "split", "baseline": "wrong"},
     r"weights_baseline must write \('uav', 'own_tasks_value'\)"),
])
def test_bad_weights_credit_is_refused(kwargs, match):
    kwargs = dict(kwargs)
    which = kwargs.pop("baseline", None)
    baseline = None
    if which is True:
        baseline = _given_baseline()
    elif which == "wrong":
        baseline = TensorDictModule(_TenTimesX(), in_keys=[("uav", "observation")],
                                    out_keys=[("uav", "state_value")])
    with pytest.raises(ValueError, match=match):
        MultiGroupPPOLoss(_policy(), make_pooled_value(tiny_config(), pair_cells=[4]),
                          weights_baseline=baseline, **kwargs)


def test_the_assembly_builds_the_baseline_from_the_config():
    config = AlgoConfig.from_mapping({
        "objective": {"kind": "ppo", "uav_advantage": "split", "weights_advantage": "slot"},
        "updater": {"kind": "simultaneous_ppo"}, "exploration": {"kind": "on_policy"}})
    algo = build_algorithm(tiny_config(), ModelConfig([8], [8], pair_cells=[4]), config)
    baseline = algo.loss.value_losses["own_tasks"].critic_network
    assert baseline.out_keys == [OWN_TASKS_VALUE]
    assert baseline.module.encoder.out_features == 4   # model.pair_cells sizes it
    plain = build_algorithm(tiny_config(), ModelConfig([8], [8]), AlgoConfig.from_mapping({
        "objective": {"kind": "ppo"}, "updater": {"kind": "simultaneous_ppo"},
        "exploration": {"kind": "on_policy"}}))
    assert "own_tasks" not in plain.loss.value_losses
