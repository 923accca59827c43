"""Per-UAV credit of the PPO objective (``reward="per_uav"``), against numbers worked out
by hand: GAE per UAV on each UAV's reward shares, and the advantage each group receives.
"""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn

from itdt_rl.envs import ITDTEnv
from itdt_rl.modules.values import PER_UAV_VALUE, make_local_value, make_pooled_value
from itdt_rl.objectives.ppo import MultiGroupPPOLoss
from tests.algorithms.conftest import N, R, tiny_config
from tests.algorithms.test_ppo import tiny_loss, uniform_sensor_policy

assert (N, R) == (2, 3), "the hand-computed numbers are for two UAVs and three sensors"

#: Two steps; each UAV's reward shares, its values V_n(s_t) and V_n(s_{t+1}) (columns: UAV 0, UAV 1).
SHARES = [[1.0, 3.0], [2.0, 0.0]]
VALUES = [[0.5, 1.0], [1.0, 2.0]]
NEXT_VALUES = [[1.0, 2.0], [2.0, 1.0]]
#: gamma 0.9, lambda 0.8, no episode end. UAV 0: d1 = 2 + 0.9 * 2 - 1 = 2.8,
#: d0 = 1 + 0.9 * 1 - 0.5 = 1.4, A0 = 1.4 + 0.72 * 2.8 = 3.416. UAV 1: d1 = 0 + 0.9 * 1 - 2
#: = -1.1, d0 = 3 + 0.9 * 2 - 1 = 3.8, A0 = 3.8 - 0.72 * 1.1 = 3.008.
ADVANTAGES = [[3.416, 3.008], [2.8, -1.1]]
#: The sensors' choices at each step (the UAV each offloaded to).
CHOICES = [[1, 0, 1], [0, 0, 1]]


class _GivenPerUAVValue(nn.Module):
    """The per-UAV values written into the batch by hand, and their sum."""

    def forward(self, v):
        return v.sum(-2), v


def per_uav_loss(sensor_advantage: str = "team") -> MultiGroupPPOLoss:
    value = TensorDictModule(_GivenPerUAVValue(), in_keys=["v"],
                             out_keys=["state_value", PER_UAV_VALUE])
    return MultiGroupPPOLoss(uniform_sensor_policy(), value, gamma=0.9, lmbda=0.8,
                             reward_scale=1.0, normalize_advantage=False, reward="per_uav",
                             sensor_advantage=sensor_advantage)


def two_steps_two_uavs() -> TensorDict:
    no_end = torch.zeros(1, 2, 1, dtype=torch.bool)
    choice = torch.nn.functional.one_hot(torch.tensor([CHOICES]), N).float()
    return TensorDict({
        "v": torch.tensor([VALUES]).unsqueeze(-1),
        "sensor": TensorDict({"action": choice}, batch_size=[1, 2, R]),
        "uav": TensorDict(batch_size=[1, 2, N]),
        "next": {"v": torch.tensor([NEXT_VALUES]).unsqueeze(-1),
                 "reward": torch.tensor([SHARES]).sum(-1, keepdim=True),
                 "uav": TensorDict({"reward_share": torch.tensor([SHARES])}, batch_size=[1, 2, N]),
                 "done": no_end, "terminated": no_end},
    }, batch_size=[1, 2])


def test_gae_per_uav_on_two_steps_by_hand():
    batch = per_uav_loss().estimate_advantages(two_steps_two_uavs())
    uav = batch["uav", "advantage"].squeeze(-1)[0]  # [T, N]
    assert uav.tolist() == [pytest.approx(row, abs=1e-5) for row in ADVANTAGES]
    targets = [[a + v for a, v in zip(*rows)] for rows in zip(ADVANTAGES, VALUES)]
    assert batch["uav", "value_target"].squeeze(-1)[0].tolist() == [
        pytest.approx(row, abs=1e-5) for row in targets]


def test_the_sensors_get_the_teams_advantage():
    batch = per_uav_loss("team").estimate_advantages(two_steps_two_uavs())
    team = [3.416 + 3.008, 2.8 - 1.1]  # 6.424, 1.7: every sensor of a step
    assert batch["sensor", "advantage"].squeeze(-1)[0].tolist() == [
        pytest.approx([t] * R, abs=1e-5) for t in team]


def test_the_sensors_get_their_offloaded_uavs_advantage():
    batch = per_uav_loss("offloaded").estimate_advantages(two_steps_two_uavs())
    expected = [[3.008, 3.416, 3.008], [2.8, 2.8, -1.1]]  # ADVANTAGES[t][CHOICES[t][r]]
    assert batch["sensor", "advantage"].squeeze(-1)[0].tolist() == [
        pytest.approx(row, abs=1e-5) for row in expected]
    # the UAVs' own advantages do not depend on the sensors' choice of credit
    assert batch["uav", "advantage"].squeeze(-1)[0].tolist() == [
        pytest.approx(row, abs=1e-5) for row in ADVANTAGES]


def test_the_sensors_get_the_pair_of_their_offloaded_and_their_mode_uavs_advantage():
    # the sensors' scores favour UAV 1 whatever they observe: the mode is UAV 1
    from itdt_rl.modules import ModelConfig, build_joint_policy
    from itdt_rl.modules.probabilistic import make_probabilistic_policy
    from tests.algorithms.conftest import FLAT, SENSOR_OBS, set_constant_actor

    mode = build_joint_policy(tiny_config(), ModelConfig(actor_cells=[8], sensor_actor_cells=[8],
                                                         **FLAT))
    set_constant_actor(mode.actor("sensor"), [0.0, 1.0])
    value = TensorDictModule(_GivenPerUAVValue(), in_keys=["v"],
                             out_keys=["state_value", PER_UAV_VALUE])
    loss = MultiGroupPPOLoss(make_probabilistic_policy(mode), value, gamma=0.9, lmbda=0.8,
                             reward_scale=1.0, normalize_advantage=False, reward="per_uav",
                             sensor_advantage="pair")
    batch = two_steps_two_uavs()
    batch["sensor", "observation"] = torch.zeros(1, 2, R, SENSOR_OBS)
    batch = loss.estimate_advantages(batch)
    # a sample at the mode (UAV 1) gets A_1; one at UAV 0 gets A_0 + A_1 (ADVANTAGES[t])
    expected = [[3.008, 3.416 + 3.008, 3.008], [2.8 - 1.1, 2.8 - 1.1, -1.1]]
    assert batch["sensor", "advantage"].squeeze(-1)[0].tolist() == [
        pytest.approx(row, abs=1e-5) for row in expected]


def test_the_pooled_values_per_uav_heads_are_regressed():
    """With the library's pooled value, the value loss is the mean squared error of the
    per-UAV heads against the per-UAV targets."""
    torch.manual_seed(0)
    policy = uniform_sensor_policy()
    loss = MultiGroupPPOLoss(policy, make_pooled_value(tiny_config(), pair_cells=[4]),
                             reward="per_uav")
    with torch.no_grad():
        batch = loss.estimate_advantages(ITDTEnv(tiny_config(), batch_size=[3], seed=0)
                                         .rollout(2, policy)).reshape(-1)
    value, _ = loss.value_loss(batch)
    with torch.no_grad():
        heads = loss.value_losses["central"].critic_network(batch.clone(False))["uav", "state_value"]
    expected = (heads - batch["uav", "value_target"]).square().mean()
    assert value.item() == pytest.approx(expected.item(), rel=1e-5)


@pytest.mark.parametrize("kwargs,match", [
    ({"reward": "per_sensor"}, "reward"),
    ({"reward": "per_uav", "sensor_advantage": "nearest"}, "sensor_advantage"),
])
def test_bad_credit_arguments_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        tiny_loss(**kwargs)


def test_per_uav_credit_needs_per_uav_heads():
    local = {g: make_local_value(tiny_config(), g, num_cells=[4]) for g in ("sensor", "uav")}
    with pytest.raises(ValueError, match="one head per UAV"):
        MultiGroupPPOLoss(uniform_sensor_policy(), local, reward="per_uav")


def _split_loss_and_batch(flight_coeff: float = 1.0):
    from itdt_rl.modules.builders import ModelConfig, build_joint_policy
    from itdt_rl.modules.probabilistic import make_probabilistic_policy
    from tests.algorithms.conftest import FLAT

    torch.manual_seed(0)
    cfg = tiny_config()
    policy = make_probabilistic_policy(build_joint_policy(
        cfg, ModelConfig(actor_cells=[8], sensor_actor_cells=[8], **FLAT)), log_std_init=-1.0)
    loss = MultiGroupPPOLoss(policy, make_pooled_value(cfg, pair_cells=[4], head_cells=[4]),
                             uav_advantage="split", normalize_advantage=False,
                             flight_coeff=flight_coeff)
    with torch.no_grad():
        batch = loss.estimate_advantages(ITDTEnv(cfg, batch_size=[4], seed=0).rollout(3, policy))
    return loss, batch.reshape(-1)


def _log_normal(x, loc, scale):
    return -(x - loc) ** 2 / (2 * scale ** 2) - scale.log() - 0.5 * torch.log(torch.tensor(2 * torch.pi))


@pytest.mark.parametrize("flight_coeff", [1.0, 0.5, 0.0])
def test_split_credit_clips_the_flight_on_the_team_and_the_weights_on_their_own(flight_coeff):
    loss, batch = _split_loss_and_batch(flight_coeff)
    own = batch.get(("uav", "advantage"))                               # [M, N, 1], raw GAE
    team = batch.get(("uav", "team_advantage"))
    assert torch.allclose(team, own.sum(-2, keepdim=True).expand_as(own))
    actor = loss.policy.actor("uav")
    x = batch.get(("uav", "pre_tanh"))                                  # [M, N, 2 + R]
    with torch.no_grad():
        before = actor.get_dist(batch.clone(False)).base_dist
        loc0, scale0 = before.loc, before.scale
        for p in actor.parameters():                                    # move the policy
            p.add_(0.2 * torch.randn_like(p))
        after = actor.get_dist(batch.clone(False)).base_dist
        loc1, scale1 = after.loc, after.scale
    # the masks by hand: the flight is dimensions 0-1; weight r acts for the UAV r chose
    chosen = batch.get(("sensor", "action")).argmax(-1)                 # [M, R]
    flight = torch.zeros_like(x)
    flight[..., :2] = 1.0
    weights = torch.zeros_like(x)
    for m in range(x.shape[0]):
        for r in range(R):
            weights[m, chosen[m, r], 2 + r] = 1.0
    step = _log_normal(x, loc1, scale1) - _log_normal(x, loc0, scale0)
    expected = 0.0
    for mask, advantage, coeff in ((flight, team, flight_coeff), (weights, own, 1.0)):
        ratio = (step * mask).sum(-1, keepdim=True).exp()
        clipped = ratio.clamp(0.8, 1.2)
        expected = expected - coeff * torch.minimum(ratio * advantage, clipped * advantage)
    objective, info = loss.actor_loss(batch, "uav")
    assert float(objective) == pytest.approx(float(expected.mean()), rel=1e-4, abs=1e-6)
    assert 0.0 < info["clip_fraction"] <= 1.0


def test_a_zero_flight_coeff_gives_the_flights_own_parameters_no_gradient():
    loss, batch = _split_loss_and_batch(0.0)
    with torch.no_grad():
        for p in loss.policy.actor("uav").parameters():
            p.add_(0.2 * torch.randn_like(p))
    objective, info = loss.actor_loss(batch, "uav")
    objective.backward()
    log_std = next(p for n, p in loss.policy.actor("uav").named_parameters() if "log_std" in n)
    assert log_std.grad[:2].abs().max() == 0.0      # the flight's two dimensions
    assert log_std.grad[2:].abs().max() > 0.0       # the weights'
    assert info["kl_approx"] != 0.0                 # the flight's KL still counted


def test_a_flight_coeff_needs_the_split_and_no_sign():
    loss, _ = _split_loss_and_batch()
    with pytest.raises(ValueError, match="flight_coeff must be a non-negative number, got -1"):
        MultiGroupPPOLoss(loss.policy, make_pooled_value(tiny_config()), uav_advantage="split",
                          flight_coeff=-1)
    with pytest.raises(ValueError, match="needs uav_advantage='split', got 'own'"):
        MultiGroupPPOLoss(loss.policy, make_pooled_value(tiny_config()), flight_coeff=0.0)


def test_split_credit_needs_per_uav_credit_and_the_acting_density():
    loss, _ = _split_loss_and_batch()
    with pytest.raises(ValueError, match="uav_advantage='split' needs reward='per_uav' and "
                                         "uav_density='acting', got reward='shared'"):
        MultiGroupPPOLoss(loss.policy, make_pooled_value(tiny_config()), reward="shared",
                          uav_advantage="split")
    with pytest.raises(ValueError, match="uav_advantage must be one of \\['own', 'split'\\], "
                                         "got 'both'"):
        MultiGroupPPOLoss(loss.policy, make_pooled_value(tiny_config()), uav_advantage="both")


def test_split_credit_weighs_both_terms_by_happos_weight():
    # a positive weight w scales both clipped terms: min(r w A, clip(r) w A) = w min(r A, clip(r) A)
    loss, batch = _split_loss_and_batch()
    with torch.no_grad():
        for p in loss.policy.actor("uav").parameters():
            p.add_(0.2 * torch.randn_like(p))
    plain, _ = loss.actor_loss(batch, "uav")
    weighted, _ = loss.actor_loss(batch, "uav", weight=torch.full((batch.shape[0],), 2.5))
    assert float(weighted) == pytest.approx(2.5 * float(plain), rel=1e-5)
