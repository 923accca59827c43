"""The structured networks and the per-UAV value heads, against independent computations.

Each expectation is computed here with explicit loops over sensors and UAVs (or by hand),
never by calling the vectorized code under test a second time.
"""
from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict
from torch import nn

from itdt_rl.assembly import AlgoConfig, build_algorithm
from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.envs.observation import UAVObservation
from itdt_rl.modules import ModelConfig
from itdt_rl.modules.entities import FactorizedLinear, straight_through_one_hot
from itdt_rl.modules.pooled_critic import PooledCritic
from itdt_rl.modules.set_actors import PerSensorStepActor, PerUAVScoreActor

N, R = 2, 3


def _linear(layer, x):
    return x @ layer.weight.T + (layer.bias if layer.bias is not None else 0.0)


def _mlp(mlp, x):
    """A torchrl MLP (Linear, act, ..., Linear) applied layer by layer."""
    for layer in mlp:
        x = _linear(layer, x) if isinstance(layer, torch.nn.Linear) else torch.relu(x)
    return x


def _pair(encoder, *parts):
    """A PairEncoder with one hidden layer, on one pair: relu(W [parts] + b)."""
    weight = torch.cat([p.weight for p in encoder.first.parts], -1)
    return torch.relu(torch.cat(parts) @ weight.T + encoder.first.parts[0].bias)


def _sensor_observation(seed=0):
    """An environment-built sensor observation ``[R, 5 + 4N]`` (every sensor holds the
    same UAV features, as the structured networks assume)."""
    td = ITDTEnv(ITDTConfig(num_uavs=N, num_sensors=R), batch_size=[1], seed=seed).reset()
    return td["sensor", "observation"][0]


def test_pooled_critic_matches_a_loop_over_pairs():
    torch.manual_seed(0)
    critic = PooledCritic(num_uavs=N, uav_features=4, pair_cells=[6], head_cells=[5],
                          activation_class=nn.ReLU, temperature=1.0, speed_range=(0.07, 0.15))
    obs, scores, uav_action = _sensor_observation(), torch.rand(R, N), torch.rand(N, 2 + R)
    values = critic(obs, scores, uav_action)
    chosen = scores.argmax(-1)
    flight = _continuation(critic, obs, scores, uav_action)
    for n in range(N):
        block = slice(5 + 4 * n, 9 + 4 * n)
        pooled = sum(  # parts: own, d_n,r, w_n,r, then UAV n's x, y, f
            _pair(critic.pair_encoder, obs[r, :5], obs[r, block][3:],
                  uav_action[n, 2 + r: 3 + r], obs[r, block][:3])
            for r in range(R) if chosen[r] == n
        ) / (R / N)
        pooled = pooled if torch.is_tensor(pooled) else torch.zeros(6)
        products = _linear(critic.products[0], pooled) * _linear(critic.products[1], pooled)
        uav = obs[0, 5 + 4 * n: 8 + 4 * n]
        reward = _mlp(critic.reward_head, torch.cat([pooled, products, uav]))
        assert values[0][n].item() == pytest.approx((reward + flight / N).item(), abs=1e-5)
        assert values[1][n].item() == pytest.approx(reward.item(), abs=1e-5)


def _continuation(critic, obs, scores, uav_action):
    """c = continuation(mean_n enc(pool_n, x_n, y_n, f_n, a_n[0:2], q'_n)), by hand; the
    speed range at the defaults is 70..150 m/s over l = 1000 m, i.e. 0.07..0.15 per slot."""
    chosen = scores.argmax(-1)
    codes = []
    for n in range(N):
        block = slice(5 + 4 * n, 9 + 4 * n)
        pooled = sum((_pair(critic.pair_encoder, obs[r, :5], obs[r, block][3:],
                            uav_action[n, 2 + r: 3 + r], obs[r, block][:3])
                      for r in range(R) if chosen[r] == n), torch.zeros(6)) / (R / N)
        x, y = obs[0, block][0].item(), obs[0, block][1].item()
        theta, step = math.pi * uav_action[n, 0].item(), 0.07 + (uav_action[n, 1].item() + 1) / 2 * 0.08
        moved = torch.tensor([min(max(x + step * math.cos(theta), 0), 1),
                              min(max(y + step * math.sin(theta), 0), 1)])
        codes.append(_mlp_last_active(critic.flight_encoder, torch.cat(
            [pooled, obs[0, block][:3], uav_action[n, :2], moved])))
    return _mlp(critic.continuation_head, torch.stack(codes).mean(0))


def _mlp_last_active(mlp, x):
    return torch.relu(_mlp(mlp, x))


def test_pooled_critic_passes_the_softmax_gradient_to_the_scores():
    torch.manual_seed(1)
    critic = PooledCritic(num_uavs=N, uav_features=4, pair_cells=[6], head_cells=[5],
                          activation_class=nn.ReLU, temperature=0.5, speed_range=(0.07, 0.15))
    obs, uav_action = _sensor_observation(1), torch.rand(N, 2 + R)
    scores = torch.rand(R, N, requires_grad=True)
    critic(obs, scores, uav_action)[0].sum().backward()
    # d sum(Q) / d score_{r,m} = sum_n g_{r,n} p_{r,n} (delta_nm - p_{r,m}) / T, where
    # g_{r,n} = dQ/dp_{r,n} is found by perturbing the (one-hot) choice numerically.
    p = torch.softmax(scores.detach() / 0.5, -1)
    for r in range(R):
        g = torch.zeros(N)
        for n in range(N):
            def total(eps, r=r, n=n):
                choice = torch.nn.functional.one_hot(scores.detach().argmax(-1), N).float()
                choice[r, n] += eps
                return _total_with_choice(critic, obs, choice, uav_action)
            g[n] = (total(1e-3) - total(-1e-3)) / 2e-3
        expected = (g * p[r] - p[r] * (g * p[r]).sum()) / 0.5
        torch.testing.assert_close(scores.grad[r], expected, rtol=1e-2, atol=1e-3)


def _total_with_choice(critic, obs, choice, uav_action):
    """sum_n Q_n with a given (soft) choice matrix, from the critic's own layers."""
    own, uavs = obs[:, :5], obs[:, 5:].view(R, N, 4)
    steps = uav_action[:, 2:].T.unsqueeze(-1)
    pairs = torch.stack([torch.stack([
        _pair(critic.pair_encoder, own[r], uavs[r, n, 3:], steps[r, n], uavs[r, n, :3])
        for n in range(N)]) for r in range(R)])
    pooled = (choice.unsqueeze(-1) * pairs).sum(0) / (R / N)
    products = critic.products[0](pooled) * critic.products[1](pooled)
    reward = critic.reward_head(torch.cat([pooled, products, uavs[0, :, :3]], -1))
    return reward.sum().item()  # the continuation head's pool is detached: no gradient


def test_factorized_linear_gradients_match_the_joint_linear():
    """Broadcast parts, some added in place into the layer's buffer: the value and every
    gradient (parts and weights) are those of one linear map of the expanded concatenation."""
    torch.manual_seed(0)
    layer = FactorizedLinear([3, 2, 1, 1], 4)
    shapes = [(5, 1, 3), (1, 6, 2), (5, 6, 1), (5, 1, 1)]
    parts = [torch.randn(*s, requires_grad=True) for s in shapes]
    weight = torch.cat([p.weight for p in layer.parts], -1).detach().requires_grad_()
    bias = layer.parts[0].bias.detach().clone().requires_grad_()
    joint = torch.cat([x.expand(5, 6, x.shape[-1]) for x in parts], -1)
    target = torch.randn(5, 6, 4)
    (torch.nn.functional.linear(joint, weight, bias) * target).sum().backward()
    expected = [x.grad.clone() for x in parts] + [weight.grad, bias.grad]
    for x in parts:
        x.grad = None
    out = layer(*parts)
    torch.testing.assert_close(out, torch.nn.functional.linear(joint, weight, bias))
    (out * target).sum().backward()
    got = [x.grad for x in parts]
    got += [torch.cat([p.weight.grad for p in layer.parts], -1), layer.parts[0].bias.grad]
    for g, e in zip(got, expected):
        torch.testing.assert_close(g, e)


def test_straight_through_one_hot_is_the_decision_forward():
    scores = torch.tensor([[0.5, 0.5, -1.0], [-1.0, 0.2, 0.3]])
    assert straight_through_one_hot(scores, 0.1).tolist() == [[1, 0, 0], [0, 0, 1]]


def _env_uav_observation(seed=0):
    cfg = ITDTConfig(num_uavs=N, num_sensors=R)
    td = ITDTEnv(cfg, batch_size=[4], seed=seed).reset()
    td["sensor", "action"] = torch.rand(4, R, N)
    return cfg, UAVObservation(cfg)(td)["uav", "observation"]


def test_step_actor_matches_a_loop_over_slots():
    torch.manual_seed(2)
    _, obs = _env_uav_observation()
    actor = PerSensorStepActor(R, N, 7, num_cells=[6], activation_class=nn.ReLU, centroid_prior=0.0)
    out = actor(obs)
    for b in range(obs.shape[0]):
        for n in range(N):
            own = obs[b, n, :3]
            slots = obs[b, n, 3:].view(R, 7)
            encoded = [_pair(actor.encoder, own, slots[r]) for r in range(R)]
            load = sum(slots[r, 0] * encoded[r] for r in range(R)) / (R / N)
            ux, uy, speed = _mlp(actor.motion_head, torch.cat([own, load])).tolist()
            heading = math.atan2(uy, ux) / math.pi  # the direction's angle, in [-1, 1]
            assert out[b, n, :2].tolist() == pytest.approx([heading, math.tanh(speed)], abs=1e-5)
            for r in range(R):
                step = _linear(actor.step_out, _pair(actor.step_encoder, encoded[r], load))
                assert out[b, n, 2 + r].item() == pytest.approx(math.tanh(step.item()), abs=1e-5)


def test_score_actor_matches_a_loop_over_uavs():
    torch.manual_seed(3)
    actor = PerUAVScoreActor(N, 4, num_cells=[6], activation_class=nn.ReLU, distance_prior=0.0)
    obs = _sensor_observation(2)
    out = actor(obs)
    for r in range(R):
        blocks = obs[r, 5:].view(N, 4)
        for n in range(N):  # parts: own, mean block, UAV n's x, y, f, then d_n,r
            hidden = _pair(actor.encoder, obs[r, :5], blocks.mean(0), blocks[n, :3],
                           blocks[n, 3:])
            assert out[r, n].item() == pytest.approx(_linear(actor.out, hidden).item(), abs=1e-5)


def _constant_heads(loss, constants):
    """Critic i (and its target): reward heads rho_i, continuation kappa_i (so that each
    UAV's value is rho_i + kappa_i / N)."""
    for params in (loss.qvalue_network_params, loss.target_qvalue_network_params):
        for i, (rho, kappa) in enumerate(constants):
            for head, c in (("reward_head", rho), ("continuation_head", kappa)):
                params["module", head, "2", "weight"].data[i].zero_()
                params["module", head, "2", "bias"].data[i].fill_(c)


def test_per_uav_heads_regress_on_the_reward_shares():
    """y_n = s r_n + gamma Q'_n; reward head on s r_n, continuation on y_n - s r_n."""
    cfg = ITDTConfig(num_uavs=N, num_sensors=R)
    algo = build_algorithm(cfg, ModelConfig(pair_cells=[4], critic_cells=[4]),
                           AlgoConfig.from_mapping({"objective": {"gamma": 0.5,
                                                                  "reward_scale": 0.1}}))
    _constant_heads(algo.loss, [(0.5, 1.0), (1.0, 4.0)])  # Q = 0.5 + 1/2, 1 + 4/2 per head
    batch = ITDTEnv(cfg, batch_size=[4], seed=0).rollout(2).reshape(-1)
    batch["next", "uav", "reward_share"] = torch.tensor([[10.0, -20.0]]).expand(8, 2).clone()
    value, info = algo.loss.value_loss(batch)
    # s r = (1, -2); the lower target total is critic 0 (1 + 1 < 3 + 3): Q' = 1 per head,
    # y = (1 + 0.5, -2 + 0.5) = (1.5, -1.5); y - s r = (0.5, 0.5).
    # critic 0: (0.5 - 1)^2 + (0.5 + 2)^2 + (0.5 - 0.5)^2 * 2 = 0.25 + 6.25 = 6.5
    # critic 1: (1 - 1)^2 + (1 + 2)^2 + (2 - 0.5)^2 * 2 = 9 + 4.5 = 13.5
    assert value.item() == pytest.approx(20.0, rel=1e-6)
    torch.testing.assert_close(info["target_value"], torch.zeros(8))  # 1.5 - 1.5


def test_shared_reward_regresses_the_sum_of_the_heads():
    cfg = ITDTConfig(num_uavs=N, num_sensors=R)
    algo = build_algorithm(cfg, ModelConfig(pair_cells=[4], critic_cells=[4]),
                           AlgoConfig.from_mapping({"objective": {
                               "gamma": 0.5, "reward_scale": 0.1, "reward": "shared"}}))
    _constant_heads(algo.loss, [(0.5, 1.0), (1.0, 4.0)])  # sums over 2 heads: r^ 1, 2; Q 2, 6
    batch = ITDTEnv(cfg, batch_size=[4], seed=0).rollout(2).reshape(-1)
    batch["next", "reward"] = torch.full((8, 1), -10.0)
    value, _ = algo.loss.value_loss(batch)
    # s r = -1; Q' = 2 (critic 0); y = -1 + 0.5 * 2 = 0, y - s r = 1
    # critic 0: (1 + 1)^2 + (2 - 1 - 1)^2 = 4; critic 1: (2 + 1)^2 + (6 - 2 - 1)^2 = 18
    assert value.item() == pytest.approx(22.0, rel=1e-6)


def test_per_uav_reward_needs_the_pooled_critic():
    with pytest.raises(ValueError, match="model.critic=pooled"):
        build_algorithm(ITDTConfig(num_uavs=N, num_sensors=R),
                        ModelConfig(critic="mlp"), AlgoConfig())


@pytest.mark.parametrize("bad, match", [
    ({"critic": "gnn"}, "model.critic must be one of"),
    ({"uav_actor": "flat"}, "model.uav_actor must be one of"),
    ({"offloading_temperature": 0.0}, "model.offloading_temperature must be positive"),
    ({"share_params": False}, "needs the flat actors"),
])
def test_bad_model_config_names_the_key(bad, match):
    with pytest.raises(ValueError, match=match):
        ModelConfig(**bad)


def test_structured_defaults_run_a_sequential_update():
    cfg = ITDTConfig(num_uavs=N, num_sensors=R)
    algo = build_algorithm(cfg, ModelConfig(pair_cells=[8], critic_cells=[8]),
                           AlgoConfig.from_mapping({"updater": {"policy_delay": 1}}))
    batch = ITDTEnv(cfg, batch_size=[4], seed=0).rollout(2).reshape(-1)
    before = {g: [p.clone() for p in algo.policy.actor(g).parameters()] for g in ("sensor", "uav")}
    metrics = algo.updater.update(batch)
    assert set(metrics) >= {"loss_critic", "loss_actor"}
    for group, params in before.items():
        moved = any(not torch.equal(a, b) for a, b in zip(params, algo.policy.actor(group).parameters()))
        assert moved, group
    assert isinstance(batch, TensorDict)


def test_distance_prior_scores_the_nearest_uav_highest():
    actor = PerUAVScoreActor(N, 4, num_cells=[6], activation_class=nn.ReLU, distance_prior=4.0)
    with torch.no_grad():
        actor.out.weight.zero_()
        actor.out.bias.fill_(0.3)
    obs = _sensor_observation(3)
    d = obs[:, 5:].view(R, N, 4)[..., 3]  # d_n,r / d_max
    torch.testing.assert_close(actor(obs), 0.3 - 4.0 * d)  # the learned part is 0.3 here
    assert torch.equal(actor(obs).argmax(-1), d.argmin(-1))


def test_centroid_prior_heads_for_the_centroid_of_the_uavs_own_sensors():
    cfg = ITDTConfig(num_uavs=N, num_sensors=R)
    td = ITDTEnv(cfg, batch_size=[1], seed=0).reset()
    td["uav", "position"] = torch.tensor([[[100.0, 100.0], [900.0, 900.0]]])
    td["sensor", "position"] = torch.tensor([[[300.0, 100.0], [300.0, 500.0], [0.0, 0.0]]])
    td["sensor", "action"] = torch.tensor([[[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]])  # 0, 0, 1
    obs = UAVObservation(cfg)(td)["uav", "observation"]
    actor = PerSensorStepActor(R, N, 7, num_cells=[6], activation_class=nn.ReLU,
                               centroid_prior=5.0)
    with torch.no_grad():
        actor.motion_head[-1].weight.zero_()
        actor.motion_head[-1].bias.zero_()
    heading = actor(obs)[0, :, 0]
    # UAV 0: centroid (300, 300) - (100, 100) points at 45 degrees: 0.25 pi;
    # UAV 1: its sensor at (0, 0) from (900, 900): -135 degrees, -0.75 pi
    torch.testing.assert_close(heading, torch.tensor([0.25, -0.75]))


def test_pooled_critic_passes_a_one_hot_gradient_straight_through():
    """A +-1 one-hot offloading (the Gumbel head's output) enters as (a + 1) / 2: the
    gradient of sum(Q) to a_{r,n} is half the marginal value of p_{r,n}."""
    torch.manual_seed(4)
    critic = PooledCritic(num_uavs=N, uav_features=4, pair_cells=[6], head_cells=[5],
                          activation_class=nn.ReLU, temperature=1.0, speed_range=(0.07, 0.15))
    obs, uav_action = _sensor_observation(2), torch.rand(N, 2 + R)
    one_hot = torch.tensor([[1.0, -1.0], [-1.0, 1.0], [1.0, -1.0]], requires_grad=True)
    critic(obs, one_hot, uav_action)[0].sum().backward()
    for r in range(R):
        for n in range(N):
            def total(eps, r=r, n=n):
                choice = (one_hot.detach() + 1.0) / 2.0
                choice[r, n] += eps
                return _total_with_choice(critic, obs, choice, uav_action)
            marginal = (total(1e-3) - total(-1e-3)) / 2e-3
            assert one_hot.grad[r, n].item() == pytest.approx(marginal / 2, abs=2e-3)
