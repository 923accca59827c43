"""The TD3/DDPG losses on hand-made batches, against targets and values worked out by hand.

The critics are set to known functions (constants, or linear ``v . x + c``) and the target
actors to constants ``tanh(b)``, so every target, prediction and loss below is computed
from the spec's formulas: ``y = reward_scale * r + gamma * (1 - terminated) * min_k Q'_k``,
loss = sum over critics of the mean squared error, actor loss = ``-mean Q_1(o, a)``.
"""
from __future__ import annotations

import math

import pytest
import torch

from itdt_rl.modules import ModelConfig, build_critics, build_joint_policy
from itdt_rl.objectives import MultiGroupTD3Loss

from .conftest import (
    ACT_DIM,
    OBS_DIM,
    SENSOR_OBS,
    N,
    R,
    action_only,
    critic_input,
    expected_uav_observation,
    make_loss,
    replay_batch,
    set_constant_actor,
    set_linear_critics,
    tiny_config,
)

REWARD = [10.0, -20.0, 30.0, 0.0, 5.0, -5.0, 100.0, 1.0]
TERMINATED = [False, True, False, False, False, True, False, False]
TRUNCATED = [False, False, True, False, False, False, False, True]  # 2 and 7 bootstrap


def hand_batch():
    """8 env transitions with the rewards and flags above (terminated is made up: the
    environment itself only truncates)."""
    batch = replay_batch(envs=4, steps=2)
    batch["next", "reward"] = torch.tensor(REWARD).unsqueeze(-1)
    batch["next", "terminated"] = torch.tensor(TERMINATED).unsqueeze(-1)
    batch["next", "truncated"] = torch.tensor(TRUNCATED).unsqueeze(-1)
    batch["next", "done"] = batch["next", "terminated"] | batch["next", "truncated"]
    return batch


def set_constant_target_actors(loss, sensor_bias, uav_bias) -> None:
    """Target actors whose actions are tanh(bias), whatever they observe."""
    for group, bias in (("sensor_actor", sensor_bias), ("uav_actor", uav_bias)):
        params = loss.target_actor_network_params[group, "module", "0", "params"]
        key = max(params.keys(), key=int)
        with torch.no_grad():
            params[key, "weight"].zero_()
            params[key, "bias"].copy_(torch.tensor(bias))


def expected_loss(preds, targets) -> float:
    """sum_k mean_i (Q_k,i - y_i)^2, in Python floats."""
    total = 0.0
    for pred in preds:
        total += sum((p - y) ** 2 for p, y in zip(pred, targets)) / len(targets)
    return total


# ----------------------------------------------------------------------------- critic term
def test_td3_value_loss_with_constant_critics():
    loss = make_loss("td3", gamma=0.9, reward_scale=0.1)
    set_linear_critics(loss.qvalue_network_params, torch.zeros(2, OBS_DIM + ACT_DIM), [1.0, 2.0])
    set_linear_critics(loss.target_qvalue_network_params, torch.zeros(2, OBS_DIM + ACT_DIM),
                       [3.0, 5.0])
    value, info = loss.value_loss(hand_batch())
    # min(Q1', Q2') = 3; y = 0.1 r + 0.9 * (1 - terminated) * 3
    y = [0.1 * r + (0.0 if t else 0.9 * 3.0) for r, t in zip(REWARD, TERMINATED)]
    assert y[1] == pytest.approx(-2.0) and y[2] == pytest.approx(5.7)  # terminated / truncated
    torch.testing.assert_close(info["target_value"], torch.tensor(y))
    torch.testing.assert_close(info["pred_value"], torch.tensor([[1.0] * 8, [2.0] * 8]))
    assert value.item() == pytest.approx(expected_loss([[1.0] * 8, [2.0] * 8], y), rel=1e-5)


def _q_target_by_hand(batch, v_obs_sensor, v_actions, c, sensor_action, uav_action):
    """Q'(o', a') = v_obs . flatten(sensor obs') + v_a . [a_s, a_u] + c, per transition."""
    obs = batch["next", "sensor", "observation"].flatten(-2)
    act = torch.cat([sensor_action.flatten(), uav_action.flatten()])
    return [float((v_obs_sensor * obs[i]).sum() + (v_actions * act).sum()) + c
            for i in range(obs.shape[0])]


def test_td3_target_uses_target_actors_and_the_min_of_the_target_critics():
    loss = make_loss("td3", policy_noise=0.0, gamma=0.8, reward_scale=0.5)
    batch = hand_batch()
    sensor_bias, uav_bias = [1.0, -1.0], [0.2, -0.4, 0.6, -0.8, 1.0]
    set_constant_target_actors(loss, sensor_bias, uav_bias)
    a_s = torch.tensor([math.tanh(b) for b in sensor_bias]).expand(R, N)
    a_u = torch.tensor([math.tanh(b) for b in uav_bias]).expand(N, 2 + R)
    # Q1' depends on the next sensor observations, Q2' does not: the min switches
    v_obs = torch.full((R * SENSOR_OBS,), 0.1)
    v1_a = torch.linspace(-0.2, 0.2, ACT_DIM)
    v2_a = torch.linspace(0.3, -0.1, ACT_DIM)
    q1 = _q_target_by_hand(batch, v_obs, v1_a, 0.0, a_s, a_u)
    c2 = sorted(q1)[3] + 0.05  # between the 4th and 5th of Q1'
    q2 = _q_target_by_hand(batch, torch.zeros_like(v_obs), v2_a, c2, a_s, a_u)
    q_min = [min(a, b) for a, b in zip(q1, q2)]
    assert 0 < sum(a < b for a, b in zip(q1, q2)) < 8  # both critics are the min somewhere
    v1 = torch.cat([v_obs, torch.zeros(OBS_DIM - R * SENSOR_OBS), v1_a])
    v2 = torch.cat([torch.zeros(OBS_DIM), v2_a])
    set_linear_critics(loss.target_qvalue_network_params, torch.stack([v1, v2]), [0.0, c2])
    set_linear_critics(loss.qvalue_network_params, torch.zeros(2, OBS_DIM + ACT_DIM), [0.0, -1.0])
    value, info = loss.value_loss(batch)
    y = [0.5 * r + (0.0 if t else 0.8 * q) for r, t, q in zip(REWARD, TERMINATED, q_min)]
    torch.testing.assert_close(info["target_value"], torch.tensor(y), rtol=1e-5, atol=1e-5)
    assert value.item() == pytest.approx(expected_loss([[0.0] * 8, [-1.0] * 8], y), rel=1e-5)


def test_ddpg_has_one_critic_and_no_smoothing():
    loss = make_loss("ddpg", gamma=0.9, reward_scale=0.1)
    assert loss.num_qvalue_nets == 1 and loss.policy_noise == 0.0
    assert loss.qvalue_network_params.batch_size == torch.Size([1])
    batch = hand_batch()
    # target actions right at the bounds' edge: any smoothing noise would show in Q'
    sensor_bias, uav_bias = [0.3, -0.3], [0.0, 0.5, -0.5, 0.9, -0.9]
    set_constant_target_actors(loss, sensor_bias, uav_bias)
    a_s = torch.tensor([math.tanh(b) for b in sensor_bias]).expand(R, N)
    a_u = torch.tensor([math.tanh(b) for b in uav_bias]).expand(N, 2 + R)
    v = torch.linspace(0.4, -0.4, ACT_DIM)
    q = float((v * torch.cat([a_s.flatten(), a_u.flatten()])).sum()) + 2.0
    set_linear_critics(loss.target_qvalue_network_params, action_only(v[:R * N].view(R, N),
                       v[R * N:].view(N, 2 + R)).unsqueeze(0), [2.0])
    set_linear_critics(loss.qvalue_network_params, torch.zeros(1, OBS_DIM + ACT_DIM), [1.5])
    y = [0.1 * r + (0.0 if t else 0.9 * q) for r, t in zip(REWARD, TERMINATED)]
    for seed in (0, 1):  # no noise anywhere: the same target whatever the RNG
        torch.manual_seed(seed)
        value, info = loss.value_loss(batch)
        torch.testing.assert_close(info["target_value"], torch.tensor(y), rtol=1e-6, atol=1e-5)
        assert info["pred_value"].shape == (1, 8)
        assert value.item() == pytest.approx(expected_loss([[1.5] * 8], y), rel=1e-5)


@pytest.mark.parametrize("policy_noise,noise_clip", [(1.0, 0.3), (0.2, 0.5)])
def test_td3_smoothing_noise_stays_within_its_clip(monkeypatch, policy_noise, noise_clip):
    loss = make_loss("td3", policy_noise=policy_noise, noise_clip=noise_clip, gamma=0.9,
                     reward_scale=1.0)
    batch = replay_batch(envs=32, steps=4)  # 128 transitions
    # sensors near the upper bound (tanh 2.5 = 0.987), UAV actions spread over [-1, 1]
    sensor_bias, uav_bias = [2.5, -0.1], [0.0, 0.3, -0.3, 1.5, -2.5]
    set_constant_target_actors(loss, sensor_bias, uav_bias)
    clean = {"sensor": torch.tensor([math.tanh(b) for b in sensor_bias]).expand(128, R, N),
             "uav": torch.tensor([math.tanh(b) for b in uav_bias]).expand(128, N, 2 + R)}
    seen = {}
    smooth = loss._smooth

    def record(group, action):
        out = smooth(group, action)
        seen[group] = (action.clone(), out.clone())
        return out

    monkeypatch.setattr(loss, "_smooth", record)
    v_s, v_u = torch.randn(R, N) * 0.1, torch.randn(N, 2 + R) * 0.1
    set_linear_critics(loss.target_qvalue_network_params,
                       torch.stack([action_only(v_s, v_u), action_only(-v_s, -v_u)]), [1.0, 1.0])
    _, info = loss.value_loss(batch)
    assert sorted(seen) == ["sensor", "uav"]  # every group's target action is smoothed
    for group, (before, after) in seen.items():
        torch.testing.assert_close(before, clean[group])  # from the target actors
        diff = after - before
        assert after.min() >= -1.0 and after.max() <= 1.0
        inside = (after.abs() < 1.0)  # not clipped to [-1, 1]: the difference is the noise
        assert diff.abs().max() <= noise_clip + 1e-6
        assert diff[inside].abs().max() == pytest.approx(noise_clip, abs=1e-6)  # the clip acts
        assert diff.std() > 0.05  # it is noise, not a constant shift
    noise = seen["uav"][1][..., 0] - seen["uav"][0][..., 0]  # around 0: never at a bound
    expected_std = policy_noise if policy_noise * 2.5 <= noise_clip else None
    if expected_std is not None:  # N(0, 0.2) clipped at 2.5 sigma: std within 3% of 0.2
        assert noise.std().item() == pytest.approx(expected_std, rel=0.1)
    assert (seen["sensor"][1] == 1.0).any()  # 0.987 + noise is clipped at 1
    # the target used the smoothed actions: y = r + 0.9 * min(Q1', Q2')
    a = torch.cat([seen["sensor"][1].flatten(-2), seen["uav"][1].flatten(-2)], dim=-1)
    q1 = a @ torch.cat([v_s.flatten(), v_u.flatten()]) + 1.0
    q2 = a @ -torch.cat([v_s.flatten(), v_u.flatten()]) + 1.0
    y = batch["next", "reward"].squeeze(-1) + 0.9 * torch.minimum(q1, q2)
    torch.testing.assert_close(info["target_value"], y, rtol=1e-5, atol=1e-4)


# ----------------------------------------------------------------------------- actor term
def _actor_setup():
    """Per-agent constant online actors and linear critics over the whole input."""
    loss = make_loss("td3", share_params=False)
    sensor_bias = torch.tensor([[-1.0, 1.0], [0.5, -0.5], [-0.2, 0.2]])  # -> UAV 1, 0, 1
    uav_bias = torch.tensor([[0.1, 0.2, 0.3, 0.4, 0.5], [-0.5, -0.4, -0.3, -0.2, -0.1]])
    set_constant_actor(loss.policy.sensor_actor, sensor_bias)
    set_constant_actor(loss.policy.uav_actor, uav_bias)
    gen = torch.Generator().manual_seed(5)
    v = (torch.rand(2, OBS_DIM + ACT_DIM, generator=gen) - 0.5) * 0.04  # |v . x| < 2.1
    set_linear_critics(loss.qvalue_network_params, v, [0.7, -3.0])
    return loss, sensor_bias.tanh(), uav_bias.tanh(), v


def test_actor_loss_is_minus_mean_q1_of_the_composed_joint_action():
    loss, a_s, a_u, v = _actor_setup()
    batch = hand_batch()
    stored = batch.clone()
    # stale stored UAV observations and actions must not be used: all of it is recomputed
    batch["uav", "observation"] = torch.full_like(batch["uav", "observation"], 0.5)
    batch["sensor", "action"] = torch.zeros_like(batch["sensor", "action"])
    actor, info = loss.actor_loss(batch)
    composed = stored.clone()
    composed["sensor", "action"] = a_s.expand(8, R, N)
    composed["uav", "observation"] = expected_uav_observation(
        stored, torch.tensor([1, 0, 1]).expand(8, R), tiny_config())
    composed["uav", "action"] = a_u.expand(8, N, 2 + R)
    q1 = critic_input(composed) @ v[0] + 0.7  # only Q1, never Q2 (whose c is -3)
    torch.testing.assert_close(info["state_action_value_actor"], q1, rtol=1e-5, atol=1e-5)
    assert actor.item() == pytest.approx(-q1.mean().item(), rel=1e-5)


def test_actor_loss_with_teammates_from_the_buffer():
    """UAVs live, sensors replayed: Q1 of (stored sensor scores, UAV obs rebuilt from them,
    fresh UAV actions)."""
    loss, _, a_u, v = _actor_setup()
    batch = hand_batch()
    stored = batch.clone()
    batch["uav", "observation"] = torch.full_like(batch["uav", "observation"], 0.5)
    live = {"sensor": torch.zeros(R, dtype=torch.bool), "uav": torch.ones(N, dtype=torch.bool)}
    from_buffer = {"sensor": torch.ones(R, dtype=torch.bool), "uav": torch.zeros(N, dtype=torch.bool)}
    actor, _ = loss.actor_loss(batch, live=live, from_buffer=from_buffer)
    composed = stored.clone()
    composed["uav", "observation"] = expected_uav_observation(
        stored, stored["sensor", "action"].argmax(-1), tiny_config())
    composed["uav", "action"] = a_u.expand(8, N, 2 + R)
    q1 = critic_input(composed) @ v[0] + 0.7
    assert actor.item() == pytest.approx(-q1.mean().item(), rel=1e-5)


def _grads(module):
    return {name: p.grad for name, p in module.named_parameters()}


@pytest.mark.parametrize(
    "live,grad_sensor,grad_uav",
    [
        # live group: all of its agents' parameter slices get gradient, the other group none
        ({"sensor": [True] * R, "uav": [False] * N}, [True] * R, [False] * N),
        ({"sensor": [False] * R, "uav": [True] * N}, [False] * R, [True] * N),
        # a live agent: only its own slice of the per-agent parameters
        ({"sensor": [False] * R, "uav": [False, True]}, [False] * R, [False, True]),
        ({"sensor": [False, False, True], "uav": [False] * N}, [False, False, True], [False] * N),
    ],
)
def test_live_masks_route_gradient_to_live_agents_only(live, grad_sensor, grad_uav):
    loss = make_loss("td3", share_params=False, critic_cells=(8,))
    live = {g: torch.tensor(m) for g, m in live.items()}
    actor, _ = loss.actor_loss(hand_batch(), live=live)
    actor.backward()
    for group, expected in (("sensor", grad_sensor), ("uav", grad_uav)):
        for name, grad in _grads(loss.policy.actor(group)).items():
            per_agent = (torch.zeros(len(expected)) if grad is None
                         else grad.flatten(1).abs().sum(-1))
            assert [bool(x > 0) for x in per_agent] == expected, (group, name)
    # the actor term never moves a critic (online or target)
    for params in (loss.qvalue_network_params, loss.target_qvalue_network_params):
        assert all(p.grad is None for p in params.values(True, True))


def test_live_agent_with_shared_params_and_untouched_critics():
    loss = make_loss("td3", share_params=True, critic_cells=(8,))
    live = {"sensor": torch.tensor([False, True, False]), "uav": torch.zeros(N, dtype=torch.bool)}
    actor, _ = loss.actor_loss(hand_batch(), live=live)
    actor.backward()
    assert all(g is not None and g.abs().sum() > 0 for g in _grads(loss.policy.sensor_actor).values())
    assert all(g is None or not g.any() for g in _grads(loss.policy.uav_actor).values())
    assert all(p.grad is None for p in loss.qvalue_network_params.values(True, True))


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"gamma": 1.5}, "gamma"),
        ({"reward_scale": 0.0}, "reward_scale"),
        ({"policy_noise": -0.1}, "policy_noise"),
        ({"num_critics": 0}, "num_critics"),
    ],
)
def test_loss_rejects_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_loss("td3", **kwargs)


def test_loss_rejects_a_wrong_number_of_critics():
    cfg, model = tiny_config(), ModelConfig(actor_cells=[4], sensor_actor_cells=[4], critic_cells=[4])
    with pytest.raises(ValueError, match="got 1 critics for num_critics=2"):
        MultiGroupTD3Loss(build_joint_policy(cfg, model), build_critics(cfg, model, 1))
