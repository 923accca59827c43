"""Each module alone, against numbers worked out by hand from the spec (docs/*.md)."""
from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.modules import (
    CentralCritic,
    ExplorationPolicy,
    ModelConfig,
    StraightThroughGumbelHead,
    build_joint_policy,
    make_central_critic,
    make_group_actor,
)
from itdt_rl.modules.critics import critic_input_dim

from .conftest import (
    ACT_DIM,
    FLAT,
    OBS_DIM,
    SENSOR_OBS,
    UAV_OBS,
    N,
    R,
    critic_input,
    expected_uav_observation,
    set_constant_actor,
    tiny_config,
)

MODEL = ModelConfig(actor_cells=[8], sensor_actor_cells=[8], critic_cells=[8], **FLAT)


def _obs_td(group: str, obs: torch.Tensor) -> TensorDict:
    return TensorDict({(group, "observation"): obs}, batch_size=obs.shape[:1])


# ----------------------------------------------------------------------------- actors
def test_actor_shape_range_and_tanh_head():
    actor = make_group_actor("uav", n_agents=2, observation_dim=4, action_dim=3, num_cells=(8,))
    obs = torch.randn(64, 2, 4) * 100.0  # large inputs drive tanh into saturation
    out = actor(_obs_td("uav", obs))["uav", "action"]
    assert out.shape == (64, 2, 3)
    assert out.abs().max() <= 1.0
    assert out.abs().max() > 0.99  # it does reach the ends of [-1, 1], and never passes them
    # a zero last layer leaves tanh(bias): tanh(0.5) = 0.46211715726000974
    set_constant_actor(actor, [0.5, -2.0, 0.0])
    out = actor(_obs_td("uav", obs))["uav", "action"]
    expected = torch.tensor([math.tanh(0.5), math.tanh(-2.0), 0.0]).expand(64, 2, 3)
    torch.testing.assert_close(out, expected)


def test_shared_params_give_identical_outputs_for_identical_observations():
    actor = make_group_actor("sensor", n_agents=3, observation_dim=5, action_dim=2,
                             num_cells=(8,), share_params=True)
    mlp = actor.module[0]
    assert mlp.params["0", "weight"].shape == (8, 5)  # one network: no agent dimension
    obs = torch.rand(4, 1, 5).expand(4, 3, 5).clone()
    out = actor(_obs_td("sensor", obs))["sensor", "action"]
    # rows of one batched matmul: BLAS may sum each row in another order (float rounding)
    torch.testing.assert_close(out[:, 1], out[:, 0], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(out[:, 2], out[:, 0], rtol=1e-5, atol=1e-6)
    obs[:, 2] += 1.0  # the same network on another observation gives another action
    out2 = actor(_obs_td("sensor", obs))["sensor", "action"]
    torch.testing.assert_close(out2[:, 0], out[:, 0], rtol=1e-5, atol=1e-6)
    assert not torch.allclose(out2[:, 2], out[:, 2])


def test_per_agent_params_give_different_nets():
    actor = make_group_actor("sensor", n_agents=3, observation_dim=5, action_dim=2,
                             num_cells=(8,), share_params=False)
    mlp = actor.module[0]
    assert mlp.params["0", "weight"].shape == (3, 8, 5)  # one network per agent
    obs = torch.rand(4, 1, 5).expand(4, 3, 5).clone()
    out = actor(_obs_td("sensor", obs))["sensor", "action"]
    for i, j in ((0, 1), (0, 2), (1, 2)):
        assert not torch.allclose(out[:, i], out[:, j])
    with torch.no_grad():  # agent 1's own parameters move agent 1's action only
        mlp.params["2", "bias"][1] += 0.3
    out2 = actor(_obs_td("sensor", obs))["sensor", "action"]
    torch.testing.assert_close(out2[:, 0], out[:, 0], rtol=1e-5, atol=1e-6)  # another batched matmul
    torch.testing.assert_close(out2[:, 2], out[:, 2], rtol=1e-5, atol=1e-6)
    assert not torch.allclose(out2[:, 1], out[:, 1])


# ----------------------------------------------------------------------------- Gumbel head
def test_gumbel_head_outputs_one_hot_in_plus_minus_one():
    head = StraightThroughGumbelHead(temperature=0.5)
    scores = torch.randn(500, 4) * 3.0
    for mode in (head.train(), head.eval()):
        out = mode(scores)
        assert ((out == 1.0) | (out == -1.0)).all()
        assert torch.equal((out == 1.0).sum(-1), torch.ones(500, dtype=torch.long))
    # without sampling the choice is the argmax of the scores
    assert torch.equal(head.eval()(scores).argmax(-1), scores.argmax(-1))
    out = head.eval()(torch.tensor([[0.1, 0.7, -0.2]]))
    assert torch.equal(out, torch.tensor([[-1.0, 1.0, -1.0]]))


def test_gumbel_head_passes_the_softmax_gradient():
    """Backward is d/ds of 2 softmax(s/T) - 1: (2/T) p_j (w_j - sum_i w_i p_i) for sum(w * out)."""
    temperature, s, w = 0.5, [0.1, 0.7, -0.2], [1.0, -2.0, 0.5]
    e = [math.exp(x / temperature) for x in s]
    p = [x / sum(e) for x in e]
    wp = sum(wi * pi for wi, pi in zip(w, p))
    expected = torch.tensor([2.0 / temperature * pj * (wj - wp) for pj, wj in zip(p, w)])
    scores = torch.tensor(s, requires_grad=True)
    out = StraightThroughGumbelHead(temperature).eval()(scores)
    (out * torch.tensor(w)).sum().backward()
    torch.testing.assert_close(scores.grad, expected)
    # inside an actor the gradient reaches the network's parameters
    actor = make_group_actor("sensor", n_agents=3, observation_dim=5, action_dim=2,
                             num_cells=(8,), head="gumbel")
    out = actor(_obs_td("sensor", torch.rand(6, 3, 5)))["sensor", "action"]
    assert ((out == 1.0) | (out == -1.0)).all()
    (out * torch.randn_like(out)).sum().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in actor.parameters())


def test_gumbel_head_gradient_is_per_row_in_a_batch():
    """[batch, sensors, UAVs] scores (the softmax runs over the last dimension of a
    strided view): each row's gradient is its own row's softmax formula."""
    temperature = 1.0
    rows = [[0.1, 0.7, -0.2], [2.0, 2.0, -1.0], [-0.5, 0.0, 0.5], [3.0, -3.0, 0.0]]
    w = [[1.0, -2.0, 0.5], [0.0, 1.0, 1.0], [1.0, 1.0, -1.0], [-1.0, 0.5, 2.0]]
    expected = []
    for s, wr in zip(rows, w):
        e = [math.exp(x / temperature) for x in s]
        p = [x / sum(e) for x in e]
        wp = sum(wi * pi for wi, pi in zip(wr, p))
        expected.append([2.0 / temperature * pj * (wj - wp) for pj, wj in zip(p, wr)])
    scores = torch.tensor(rows).view(2, 2, 3).requires_grad_()
    out = StraightThroughGumbelHead(temperature).eval()(scores)
    assert out.tolist() == [[[-1, 1, -1], [1, -1, -1]], [[-1, -1, 1], [1, -1, -1]]]
    (out * torch.tensor(w).view(2, 2, 3)).sum().backward()
    torch.testing.assert_close(scores.grad, torch.tensor(expected).view(2, 2, 3))


def test_gumbel_head_samples_choices_with_softmax_probabilities():
    """Gumbel-max: P(choice = i) = softmax(s)_i (whatever the temperature of the backward)."""
    s = [0.0, 1.0, -1.0]
    e = [math.exp(x) for x in s]
    probs = torch.tensor([x / sum(e) for x in e])  # 0.2447, 0.6652, 0.0900
    head = StraightThroughGumbelHead(temperature=0.3).train()
    out = head(torch.tensor(s).expand(40_000, 3))
    freq = (out == 1.0).float().mean(0)
    torch.testing.assert_close(freq, probs, atol=0.01, rtol=0)


def test_gumbel_head_rejects_bad_temperature():
    with pytest.raises(ValueError, match="temperature"):
        StraightThroughGumbelHead(temperature=0.0)


# ----------------------------------------------------------------------------- critic
@pytest.mark.parametrize(
    "num_uavs,num_sensors,distance_features,expected",
    [
        # R*os + N*ou + R*N + N*(2+R), os = 5 + 4N, ou = 3 + 7R (with distances)
        (2, 3, True, 3 * 13 + 2 * 24 + 3 * 2 + 2 * 5),  # 103
        # without distances: os = 5 + 3N = 11, ou = 3 + 6R = 21
        (2, 3, False, 3 * 11 + 2 * 21 + 3 * 2 + 2 * 5),  # 91
        # the paper's N=5, R=40: 40*25 + 5*283 + 40*5 + 5*42
        (5, 40, True, 2825),
    ],
)
def test_critic_input_length_formula(num_uavs, num_sensors, distance_features, expected):
    cfg = ITDTConfig(num_uavs=num_uavs, num_sensors=num_sensors,
                     distance_features=distance_features)
    assert critic_input_dim(cfg) == expected
    critic = make_central_critic(cfg, num_cells=(4,))
    assert critic.module.mlp[0].in_features == expected
    td = ITDTEnv(cfg, batch_size=[2], seed=0).reset()
    td["sensor", "action"] = torch.rand(2, num_sensors, num_uavs) * 2 - 1
    td["uav", "action"] = torch.rand(2, num_uavs, 2 + num_sensors) * 2 - 1
    td["uav", "observation"] = torch.rand(2, num_uavs, cfg.uav_obs_dim)
    assert critic(td)["state_action_value"].shape == (2, 1)


def test_central_critic_joins_observations_then_actions_agent_by_agent():
    """A critic set to a linear function v . x + c reads x in the documented order."""
    cfg = tiny_config()
    assert critic_input_dim(cfg) == OBS_DIM + ACT_DIM
    critic = CentralCritic(OBS_DIM + ACT_DIM, num_cells=(1,), activation="relu")
    v = torch.linspace(-0.05, 0.05, OBS_DIM + ACT_DIM)
    with torch.no_grad():
        critic.mlp[0].weight.copy_(v.unsqueeze(0))
        critic.mlp[0].bias.fill_(10.0)
        critic.mlp[2].weight.fill_(1.0)
        critic.mlp[2].bias.fill_(-7.0)  # c = 3
    td = TensorDict({
        ("sensor", "observation"): torch.rand(5, R, SENSOR_OBS),
        ("uav", "observation"): torch.rand(5, N, UAV_OBS),
        ("sensor", "action"): torch.rand(5, R, N) * 2 - 1,
        ("uav", "action"): torch.rand(5, N, 2 + R) * 2 - 1,
    }, [5])
    out = critic(td["sensor", "observation"], td["uav", "observation"], td["sensor", "action"],
                 td["uav", "action"])
    x = critic_input(td)
    expected = torch.tensor([[sum(float(v[i] * x[b, i]) for i in range(x.shape[1])) + 3.0]
                             for b in range(5)])
    torch.testing.assert_close(out, expected)


# ----------------------------------------------------------------------------- joint policy
def test_joint_policy_rebuilds_the_uav_observation_from_its_sensor_actions():
    cfg = tiny_config()
    policy = build_joint_policy(cfg, MODEL)
    state = ITDTEnv(cfg, batch_size=[3], seed=1).reset()
    # every sensor scores UAV 0 above UAV 1
    set_constant_actor(policy.sensor_actor, [2.0, -2.0])
    td = policy(state.clone())
    # torch's vectorized float32 tanh against math.tanh: equal up to rounding
    torch.testing.assert_close(td["sensor", "action"],
                               torch.tensor([math.tanh(2.0), math.tanh(-2.0)]).expand(3, R, N),
                               rtol=1e-6, atol=1e-7)
    flags = td["uav", "observation"][..., 3::7]  # alpha_{n,r} at 3 + 7r
    assert torch.equal(flags[:, 0], torch.ones(3, R)) and torch.equal(flags[:, 1], torch.zeros(3, R))
    torch.testing.assert_close(td["uav", "observation"],
                               expected_uav_observation(state, torch.zeros(3, R), cfg))
    uav_before = td["uav", "action"]
    torch.testing.assert_close(uav_before, policy.uav_actor(td.clone())["uav", "action"])
    # change the sensor scores: every flag moves to UAV 1, and the UAV actors see it, even
    # on a tensordict that still holds the UAV observation of the old sensor actions
    set_constant_actor(policy.sensor_actor, [-2.0, 2.0])
    td = policy(td)
    flags = td["uav", "observation"][..., 3::7]
    assert torch.equal(flags[:, 0], torch.zeros(3, R)) and torch.equal(flags[:, 1], torch.ones(3, R))
    torch.testing.assert_close(td["uav", "observation"],
                               expected_uav_observation(state, torch.ones(3, R), cfg))
    assert not torch.allclose(td["uav", "action"], uav_before)


def test_joint_policy_perturbs_sensor_actions_before_building_the_uav_observation():
    cfg = tiny_config()
    policy = build_joint_policy(cfg, MODEL)
    set_constant_actor(policy.sensor_actor, [2.0, -2.0])  # chooses UAV 0
    seen = []

    def flip(group, action):
        seen.append(group)
        return -action if group == "sensor" else action

    td = policy(ITDTEnv(cfg, batch_size=[2], seed=0).reset(), perturb=flip)
    assert seen == ["sensor", "uav"]
    flags = td["uav", "observation"][..., 3::7]
    assert torch.equal(flags[:, 1], torch.ones(2, R))  # the perturbed choice: UAV 1


def test_joint_policy_takes_masked_actions_from_the_buffer():
    cfg = tiny_config()
    policy = build_joint_policy(cfg, MODEL)
    set_constant_actor(policy.sensor_actor, [2.0, -2.0])  # the policy: every sensor -> UAV 0
    state = ITDTEnv(cfg, batch_size=[2], seed=0).reset()
    buffer = state.clone()
    buffer["sensor", "action"] = torch.tensor([[-1.0, 1.0], [1.0, -1.0], [-1.0, 1.0]]).expand(2, R, N)
    buffer["uav", "action"] = torch.full((2, N, 2 + R), 0.25)
    from_buffer = {"sensor": torch.tensor([True, False, True]), "uav": torch.tensor([True, False])}
    td = policy(state.clone(), from_buffer=from_buffer, buffer=buffer)
    # sensors 0 and 2 replayed (-> UAV 1), sensor 1 from the policy (-> UAV 0)
    assert torch.equal(td["sensor", "action"][:, [0, 2]], buffer["sensor", "action"][:, [0, 2]])
    torch.testing.assert_close(td["sensor", "action"][:, 1],
                               torch.tensor([math.tanh(2.0), math.tanh(-2.0)]).expand(2, N))
    choice = torch.tensor([1, 0, 1]).expand(2, R)
    torch.testing.assert_close(td["uav", "observation"], expected_uav_observation(state, choice, cfg))
    assert torch.equal(td["uav", "action"][:, 0], buffer["uav", "action"][:, 0])
    assert not torch.allclose(td["uav", "action"][:, 1], buffer["uav", "action"][:, 1])


# ----------------------------------------------------------------------------- exploration
def _explore(policy, **kwargs) -> ExplorationPolicy:
    defaults = {"sigma_init": 0.5, "sigma_end": 0.1, "annealing_frames": 200, "warmup_frames": 100}
    return ExplorationPolicy(policy, **{**defaults, **kwargs})


def test_exploration_is_uniform_during_warmup_whatever_the_policy():
    cfg = tiny_config()
    state = ITDTEnv(cfg, batch_size=[256], seed=0).reset()
    explore = _explore(build_joint_policy(cfg, MODEL))
    assert explore.warming_up
    torch.manual_seed(7)
    td = explore(state.clone())
    # the actions are the uniform draws themselves: sensors first, then UAVs
    torch.manual_seed(7)
    u_sensor = torch.rand(256, R, N) * 2 - 1
    u_uav = torch.rand(256, N, 2 + R) * 2 - 1
    assert torch.equal(td["sensor", "action"], u_sensor)
    assert torch.equal(td["uav", "action"], u_uav)
    # a differently initialized policy explores identically under the same seed
    torch.manual_seed(7)
    other = _explore(build_joint_policy(cfg, ModelConfig(**FLAT, actor_cells=[4], sensor_actor_cells=[4],
                                                          critic_cells=[4])))
    torch.manual_seed(7)
    assert torch.equal(other(state.clone())["uav", "action"], u_uav)
    # U(-1, 1): mean 0, variance 1/3
    a = td["uav", "action"]
    assert a.min() >= -1 and a.max() <= 1
    assert abs(a.mean().item()) < 0.03 and abs(a.var().item() - 1 / 3) < 0.02
    explore.step(99)
    assert explore.warming_up
    explore.step(1)
    assert not explore.warming_up


@pytest.mark.parametrize(
    "frames,sigma",
    [
        (0, 0.5),  # warm-up: the schedule has not started
        (100, 0.5),  # end of warm-up
        (150, 0.4),  # 0.5 + (50/200) * (0.1 - 0.5)
        (200, 0.3),  # half-way
        (250, 0.2),
        (300, 0.1),  # end of annealing
        (10_000, 0.1),  # stays at sigma_end
    ],
)
def test_exploration_sigma_schedule(frames, sigma):
    explore = _explore(build_joint_policy(tiny_config(), MODEL))
    explore.step(frames)
    assert explore.sigma == pytest.approx(sigma, abs=1e-12)
    assert int(explore.state_dict()["frames"]) == frames  # saved with the policy


def test_exploration_adds_gaussian_noise_then_clips():
    cfg = tiny_config()
    policy = build_joint_policy(cfg, MODEL)
    state = ITDTEnv(cfg, batch_size=[64], seed=0).reset()
    explore = _explore(policy)
    explore.step(200)  # sigma = 0.3
    torch.manual_seed(3)
    td = explore(state.clone())
    torch.manual_seed(3)
    n_sensor, n_uav = torch.randn(64, R, N), torch.randn(64, N, 2 + R)
    with torch.no_grad():
        det = policy.sensor_actor(state.clone())["sensor", "action"]
        expected_sensor = (det + 0.3 * n_sensor).clamp(-1, 1)
        torch.testing.assert_close(td["sensor", "action"], expected_sensor)
        # the UAVs observe the noisy offloading, then get their own noise
        rebuilt = state.clone().set(("sensor", "action"), expected_sensor)
        policy.uav_observation(rebuilt)
        torch.testing.assert_close(td["uav", "observation"], rebuilt["uav", "observation"])
        det_uav = policy.uav_actor(rebuilt)["uav", "action"]
        torch.testing.assert_close(td["uav", "action"], (det_uav + 0.3 * n_uav).clamp(-1, 1))
    # a large sigma: every action still in [-1, 1], most of them on the bounds
    wide = _explore(policy, sigma_init=5.0, sigma_end=5.0, warmup_frames=0)
    a = wide(state.clone())["uav", "action"]
    assert a.min() >= -1 and a.max() <= 1
    assert (a.abs() == 1).float().mean() > 0.7  # P(|a + N(0, 25)| > 1) >= 0.84 for |a| < 1


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"sigma_init": 0.1, "sigma_end": 0.2}, "sigma_end"),
        ({"annealing_frames": 0}, "annealing_frames"),
        ({"warmup_frames": -1}, "warmup_frames"),
    ],
)
def test_exploration_rejects_bad_schedules(kwargs, match):
    with pytest.raises(ValueError, match=match):
        _explore(build_joint_policy(tiny_config(), MODEL), **kwargs)
