"""HAPPO's sequential update: each unit's advantages weighted by the product of the
probability ratios of the units updated before it, computed here independently (by hand
from the updated networks' outputs: a log-softmax of the scores over the temperature for
the sensors, the Gaussian's density for the UAVs)."""
from __future__ import annotations

import math

import pytest
import torch

from itdt_rl.envs import ITDTEnv
from itdt_rl.modules import ModelConfig, actor_network, build_joint_policy
from itdt_rl.modules.probabilistic import make_probabilistic_policy
from itdt_rl.modules.values import make_pooled_value
from itdt_rl.objectives.ppo import MultiGroupPPOLoss
from itdt_rl.updaters.on_policy import SequentialPPOUpdater, SimultaneousPPOUpdater
from tests.algorithms.conftest import FLAT, N, R, tiny_config


def setup(**updater_kwargs):
    """A tiny HAPPO with one network per agent, one pass of one minibatch, and a record of
    every call of the loss's actor term (group, agent, minibatch, weight)."""
    cfg = tiny_config()
    model = ModelConfig(actor_cells=[8], sensor_actor_cells=[8], share_params=False, **FLAT)
    policy = make_probabilistic_policy(build_joint_policy(cfg, model))
    loss = MultiGroupPPOLoss(policy, make_pooled_value(cfg, pair_cells=[4], head_cells=[4]))
    with torch.no_grad():
        batch = loss.estimate_advantages(ITDTEnv(cfg, batch_size=[4], seed=0).rollout(3, policy))
    calls = []
    actor_loss = loss.actor_loss

    def recorded(minibatch, group, agent=None, weight=None):
        calls.append((group, agent, minibatch, weight))
        return actor_loss(minibatch, group, agent, weight=weight)

    loss.actor_loss = recorded
    updater = SequentialPPOUpdater(loss, epochs=1, minibatches=1, actor_lr=1e-2, **updater_kwargs)
    return policy, updater, batch, calls


def sensor_log_prob(policy, td):
    """log pi(a_r | o_r) [M, R] from the sensors' bodies and temperatures, by hand."""
    body = actor_network(policy.mode.actor("sensor"), "sensor").body
    temperature = policy.sensor_actor.module[0].module.log_temperature.detach().exp()  # [R, 1]
    with torch.no_grad():
        logits = body(td["sensor", "observation"]) / temperature
    chosen = td["sensor", "action"].argmax(-1, keepdim=True)
    return torch.log_softmax(logits, -1).gather(-1, chosen).squeeze(-1)


def uav_log_prob(policy, td):
    """log N(u_n; body_n(o_n), exp(log_std_n)) [M, N], summed over the dimensions that act:
    the 2 flight dimensions and the weights of the sensors offloaded to UAV n."""
    body = actor_network(policy.mode.actor("uav"), "uav").body
    with torch.no_grad():
        loc = body(td["uav", "observation"])
        log_std = policy.log_std.clamp(-5.0, 2.0)
    u = td["uav", "pre_tanh"]
    density = -0.5 * ((u - loc) / log_std.exp()) ** 2 - log_std - 0.5 * math.log(2 * math.pi)
    offloaded = td["sensor", "action"].transpose(-1, -2)  # [M, N, R]: sensor r on UAV n
    return density[..., :2].sum(-1) + (density[..., 2:] * offloaded).sum(-1)


def test_agent_units_weighted_by_their_predecessors_ratios():
    policy, updater, batch, calls = setup(unit="agent")
    updater.update(batch)
    assert [(g, a) for g, a, _, _ in calls] == [
        *(("sensor", r) for r in range(R)), *(("uav", n) for n in range(N))]
    assert torch.equal(calls[0][3], torch.ones(12))  # the first unit: weight 1
    # after the round each agent's network is the one its own update left (one network
    # per agent, each agent's slice stepped alone), so its ratio is read off the end
    for group, agent, minibatch, weight in calls[1:]:
        sensor_ratio = (sensor_log_prob(policy, minibatch) - minibatch["sensor", "log_prob"]).exp()
        uav_ratio = (uav_log_prob(policy, minibatch) - minibatch["uav", "log_prob"]).exp()
        before = sensor_ratio[:, :agent] if group == "sensor" else sensor_ratio
        expected = before.prod(-1)
        if group == "uav":
            expected = expected * uav_ratio[:, :agent].prod(-1)
        torch.testing.assert_close(weight, expected, rtol=1e-5, atol=1e-6)
    assert not torch.allclose(calls[-1][3], torch.ones(12))  # the predecessors did move


def test_group_units_in_the_reverse_order():
    policy, updater, batch, calls = setup(order=["uav", "sensor"])
    updater.update(batch)
    (first, _, _, w_first), (second, _, minibatch, w_second) = calls
    assert (first, second) == ("uav", "sensor")
    assert torch.equal(w_first, torch.ones(12))
    uav_ratio = (uav_log_prob(policy, minibatch) - minibatch["uav", "log_prob"]).exp()
    torch.testing.assert_close(w_second, uav_ratio.prod(-1), rtol=1e-5, atol=1e-6)


def test_an_agent_update_leaves_the_other_agents_networks():
    policy, updater, batch, _ = setup(unit="agent")
    body = actor_network(policy.mode.actor("sensor"), "sensor").body
    before = {k: v.clone() for k, v in body.state_dict().items()}
    updater.units = updater.units[1:2]  # sensor[1] alone
    updater.update(batch)
    for key, value in body.state_dict().items():
        assert torch.equal(value[[0, 2]], before[key][[0, 2]]), key
        assert not torch.equal(value[1], before[key][1]), key


def test_simultaneous_round_has_no_weight():
    policy, _, batch, _ = setup()
    loss = MultiGroupPPOLoss(policy, make_pooled_value(tiny_config(), pair_cells=[4]))
    weights = []
    actor_loss = loss.actor_loss
    loss.actor_loss = lambda mb, g, a=None, weight=None: (
        weights.append(weight), actor_loss(mb, g, a, weight=weight))[1]
    SimultaneousPPOUpdater(loss, epochs=1, minibatches=2).update(batch)
    assert weights == [None] * 4  # 2 minibatches x 2 groups


def test_bad_order_is_refused():
    with pytest.raises(ValueError, match="order"):
        setup(order=["uav"])
