"""The PPO objective and the on-policy iteration, against numbers worked out by hand.

- the clipped objective on a tiny batch: sensors with a constant (uniform) categorical, so
  the current log-probability is ``-log N`` exactly and the stored one sets each ratio;
- GAE on a hand-computed two-step example (bootstrapped, truncated, terminated);
- a short seeded on-policy run resumed from ``state_dict`` bit-exactly.
"""
from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn

from itdt_rl.envs import ITDTEnv
from itdt_rl.modules import ModelConfig, build_joint_policy
from itdt_rl.modules.probabilistic import make_probabilistic_policy
from itdt_rl.modules.values import make_local_value, make_pooled_value
from itdt_rl.objectives.ppo import MultiGroupPPOLoss
from itdt_rl.training.on_policy import OnPolicyIteration
from itdt_rl.updaters.on_policy import SequentialPPOUpdater, SimultaneousPPOUpdater
from tests.algorithms.conftest import FLAT, N, R, set_constant_actor, tiny_config

#: (ratio, advantage) of each (sample, sensor) entry of the tiny batch, M=2 samples x R=3.
ENTRIES = [[(1.5, 1.0), (0.5, 1.0), (1.1, 2.0)],
           [(0.5, -1.0), (1.5, -1.0), (1.0, 3.0)]]
#: min(r A, clip(r, 0.8, 1.2) A) of each entry, by hand.
GAINS = [[1.2, 0.5, 2.2], [-0.8, -1.5, 3.0]]


def uniform_sensor_policy(share_params: bool = True):
    """The probabilistic policy of the tiny config whose sensors choose uniformly."""
    model = ModelConfig(actor_cells=[8], sensor_actor_cells=[8], share_params=share_params, **FLAT)
    mode = build_joint_policy(tiny_config(), model)
    set_constant_actor(mode.actor("sensor"), [0.0] * N)
    return make_probabilistic_policy(mode)


def tiny_batch() -> TensorDict:
    """Two samples whose stored sensor log-probabilities give the ratios of ENTRIES."""
    env = ITDTEnv(tiny_config(), batch_size=[2], seed=0)
    policy = uniform_sensor_policy()
    with torch.no_grad():
        batch = policy(env.reset())
    ratio = torch.tensor([[r for r, _ in row] for row in ENTRIES])
    advantage = torch.tensor([[a for _, a in row] for row in ENTRIES])
    batch.set(("sensor", "log_prob"), -math.log(N) - ratio.log())  # log pi_old
    batch.set(("sensor", "advantage"), advantage.unsqueeze(-1))
    return batch


def tiny_loss(**kwargs) -> MultiGroupPPOLoss:
    policy = uniform_sensor_policy()
    return MultiGroupPPOLoss(policy, make_pooled_value(tiny_config(), pair_cells=[4]), **kwargs)


def test_clipped_objective_by_hand():
    loss, batch = tiny_loss(sensor_entropy_coeff=0.0), tiny_batch()
    value, info = loss.actor_loss(batch, "sensor")
    assert value.item() == pytest.approx(-sum(map(sum, GAINS)) / 6, abs=1e-5)  # -0.76667
    assert info["clip_fraction"] == pytest.approx(4 / 6)  # ratios 1.5, 0.5, 0.5, 1.5
    assert info["entropy"] == pytest.approx(math.log(2), abs=1e-6)


def test_entropy_bonus_and_one_agent_unit():
    loss, batch = tiny_loss(sensor_entropy_coeff=0.1), tiny_batch()
    value, _ = loss.actor_loss(batch, "sensor", agent=1)  # gains 0.5 and -1.5
    assert value.item() == pytest.approx(-(0.5 - 1.5) / 2 - 0.1 * math.log(2), abs=1e-5)


def test_weighted_objective_is_the_weighted_clipped_gain():
    loss, batch = tiny_loss(sensor_entropy_coeff=0.0), tiny_batch()
    weight = torch.tensor([2.0, 0.5])
    value, _ = loss.actor_loss(batch, "sensor", weight=weight)
    expected = -(2.0 * sum(GAINS[0]) + 0.5 * sum(GAINS[1])) / 6  # -1.441667
    assert value.item() == pytest.approx(expected, abs=1e-5)


class _GivenValue(nn.Module):
    def forward(self, v):
        return v


def gae_loss(**kwargs) -> MultiGroupPPOLoss:
    """A loss whose value is the entry ``"v"`` written into the batch by hand."""
    value = TensorDictModule(_GivenValue(), in_keys=["v"], out_keys=["state_value"])
    return MultiGroupPPOLoss(uniform_sensor_policy(), value, reward_scale=1.0,
                             normalize_advantage=False, reward="shared", **kwargs)


def two_steps(done: bool = False, terminated: bool = False) -> TensorDict:
    """r = (1, 2); V(s0) = 0.5, V(s1) = 1.0; the next states' values 0.7 (after step 0:
    differs from s1 only across an episode's end) and 2.0 (after step 1)."""
    flag = torch.tensor([[[done], [False]]])
    return TensorDict({
        "v": torch.tensor([[[0.5], [1.0]]]),
        "sensor": TensorDict(batch_size=[1, 2, R]),
        "uav": TensorDict(batch_size=[1, 2, N]),
        "next": {"v": torch.tensor([[[0.7 if done else 1.0], [2.0]]]),
                 "reward": torch.tensor([[[1.0], [2.0]]]),
                 "done": flag, "terminated": flag & terminated},
    }, batch_size=[1, 2])


@pytest.mark.parametrize("done,terminated,expected", [
    # d1 = 2 + 0.9 * 2 - 1 = 2.8; d0 = 1 + 0.9 * 1 - 0.5 = 1.4; A0 = 1.4 + 0.9 * 0.8 * 2.8
    (False, False, [3.416, 2.8]),
    # truncated after step 0: A0 = d0 = 1 + 0.9 * 0.7 - 0.5, no recursion across the end
    (True, False, [1.13, 2.8]),
    # terminated after step 0: no bootstrap, A0 = 1 - 0.5
    (True, True, [0.5, 2.8]),
])
def test_gae_two_steps_by_hand(done, terminated, expected):
    batch = gae_loss(gamma=0.9, lmbda=0.8).estimate_advantages(two_steps(done, terminated))
    assert batch["advantage"].flatten().tolist() == pytest.approx(expected, abs=1e-5)
    values = [0.5, 1.0]
    assert batch["value_target"].flatten().tolist() == pytest.approx(
        [a + v for a, v in zip(expected, values)], abs=1e-5)
    # the team advantage, broadcast to every agent of each group
    assert batch["uav", "advantage"].shape == (1, 2, N, 1)
    assert batch["uav", "advantage"][0, :, 1, 0].tolist() == pytest.approx(expected, abs=1e-5)


def test_reward_scale_scales_the_targets():
    value = TensorDictModule(_GivenValue(), in_keys=["v"], out_keys=["state_value"])
    loss = MultiGroupPPOLoss(uniform_sensor_policy(), value, gamma=0.9, lmbda=0.8,
                             reward_scale=0.5, normalize_advantage=False, reward="shared")
    batch = loss.estimate_advantages(two_steps())
    # d1 = 1 + 1.8 - 1 = 1.8; d0 = 0.5 + 0.9 - 0.5 = 0.9; A0 = 0.9 + 0.72 * 1.8
    assert batch["advantage"].flatten().tolist() == pytest.approx([2.196, 1.8], abs=1e-5)


def test_local_values_read_the_next_uav_observation():
    """IPPO's UAV value needs the next state's UAV observation, which the environment
    does not output: the loss builds it from the sensors' policy there."""
    cfg = tiny_config()
    policy = uniform_sensor_policy()
    loss = MultiGroupPPOLoss(policy, {g: make_local_value(cfg, g, num_cells=[4])
                                      for g in ("sensor", "uav")}, reward="shared")
    with torch.no_grad():
        batch = loss.estimate_advantages(ITDTEnv(cfg, batch_size=[3], seed=0).rollout(2, policy))
    assert batch["next", "uav", "observation"].shape == (3, 2, N, cfg.uav_obs_dim)
    assert batch["sensor", "advantage"].shape == (3, 2, R, 1)
    assert batch["uav", "value_target"].shape == (3, 2, N, 1)
    std = batch["uav", "advantage"].std()
    assert std.item() == pytest.approx(1.0, abs=1e-5)  # standardized


@pytest.mark.parametrize("kwargs,match", [
    ({"sensor_entropy_coeff": -0.1}, "sensor_entropy_coeff"),
    ({"clip_epsilon": 1.5}, "clip_epsilon"),
    ({"loss_critic_type": "huber"}, "loss_critic_type"),
    ({"gamma": 1.5}, "gamma"),
    ({"reward_scale": 0.0}, "reward_scale"),
    ({"uav_density": "some"}, "uav_density"),
])
def test_bad_loss_arguments_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        tiny_loss(**kwargs)


def test_a_value_for_one_group_only_is_refused():
    with pytest.raises(ValueError, match="value_network"):
        MultiGroupPPOLoss(uniform_sensor_policy(), {"uav": make_local_value(tiny_config(), "uav")})


def make_iteration(updater_class=SimultaneousPPOUpdater, seed: int = 0, **kwargs):
    """A tiny on-policy iteration (B=2, T=3, episodes of 5 slots: they span iterations)."""
    torch.manual_seed(seed)
    cfg = tiny_config()
    env = ITDTEnv(cfg, batch_size=[2], seed=seed)
    policy = make_probabilistic_policy(build_joint_policy(cfg, ModelConfig([8], [8])))
    loss = MultiGroupPPOLoss(policy, make_pooled_value(cfg, pair_cells=[4], head_cells=[4]))
    updater = updater_class(loss, epochs=2, minibatches=2, **kwargs)
    return OnPolicyIteration(env, policy, loss, updater, steps=3)


@pytest.mark.parametrize("updater_class,kwargs", [
    (SimultaneousPPOUpdater, {}),
    (SequentialPPOUpdater, {"unit": "agent", "shuffle": True}),
])
def test_resume_is_bit_exact(updater_class, kwargs):
    first = make_iteration(updater_class, **kwargs)
    first()
    state = first.state_dict()
    expected = [first(), first()]
    resumed = make_iteration(updater_class, seed=1, **kwargs)  # other weights, other RNG
    resumed.load_state_dict(state)
    got = [resumed(), resumed()]
    for a, b in zip(expected, got):
        assert {k: v for k, v in a.items() if k != "frames_per_second"} == {
            k: v for k, v in b.items() if k != "frames_per_second"}
    for (name, a), b in zip(first.policy.state_dict().items(), resumed.policy.state_dict().values()):
        assert torch.equal(a, b), name
    assert resumed.frames == first.frames == 3 * 2 * 3  # 3 iterations of B=2 x T=3


def test_iteration_continues_the_episodes():
    iteration = make_iteration()
    slots = []
    for _ in range(3):
        batch = iteration.collect()
        slots.append(batch["slot"][0].flatten())
    assert torch.cat(slots).tolist() == [0, 1, 2, 3, 4, 0, 1, 2, 3]  # episodes of 5 slots


def test_bad_iteration_arguments_are_refused():
    iteration = make_iteration()
    with pytest.raises(ValueError, match="steps"):
        OnPolicyIteration(iteration.env, iteration.policy, iteration.loss, iteration.updater,
                          steps=0)
    with pytest.raises(ValueError, match="minibatches"):
        SimultaneousPPOUpdater(iteration.loss, minibatches=0)


def test_a_deterministic_policy_is_wrapped_with_the_initial_log_std():
    mode = build_joint_policy(tiny_config(), ModelConfig([8], [8]))
    loss = MultiGroupPPOLoss(mode, make_pooled_value(tiny_config(), pair_cells=[4]),
                             log_std_init=-2.0)
    assert loss.policy.mode is mode  # the probabilistic policy around it: its mode
    assert torch.equal(loss.policy.log_std.detach(), torch.full_like(loss.policy.log_std, -2.0))


def test_the_temperature_keeps_the_mode_and_flattens_the_categorical():
    # scores (8, 0): at T = 1, p(UAV 0) = 1 / (1 + e^-8) = 0.99966; at T = 4 the logits are
    # (2, 0) and p(UAV 0) = 1 / (1 + e^-2) = 0.88080; the argmax is UAV 0 at both
    mode = build_joint_policy(tiny_config(), ModelConfig([8], [8], **FLAT))
    set_constant_actor(mode.actor("sensor"), [8.0, 0.0])
    state = ITDTEnv(tiny_config(), batch_size=[1], seed=0).reset()
    for temperature, expected in ((1.0, 0.99966), (4.0, 0.88080)):
        policy = make_probabilistic_policy(mode, sensor_temperature=temperature)
        dist = policy.actor("sensor").get_dist(state.clone())
        assert dist.probs[0, :, 0].tolist() == pytest.approx([expected] * R, abs=1e-5)
        assert policy.temperature == pytest.approx(temperature)
        assert dist.mode.argmax(-1).tolist() == [[0] * R]


def test_the_sensor_objective_averages_its_agents_gradient_by_hand():
    # scores (2, 0) for every sensor, T = 1: pi = (0.88080, 0.11920). With lambda = log T,
    # the logits are z = s e^-lambda, so d log pi(a) / d lambda = -z_a + sum_k pi_k z_k =
    # -z_a + 1.76159: -0.23841 for UAV 0, +1.76159 for UAV 1. At ratio 1 (the stored
    # log-probabilities are the current ones) nothing is clipped, and the objective
    # -mean_r A_r r_r has d / d lambda = -(1/R) sum_r A_r d log pi(a_r) / d lambda; with
    # actions (0, 1, 0) and advantages (1, 2, -1): -(-0.23841 + 3.52318 + 0.23841) / 3
    mode = build_joint_policy(tiny_config(), ModelConfig([8], [8], **FLAT))
    set_constant_actor(mode.actor("sensor"), [2.0, 0.0])
    loss = MultiGroupPPOLoss(mode, make_pooled_value(tiny_config(), pair_cells=[4]),
                             sensor_entropy_coeff=0.0)
    batch = ITDTEnv(tiny_config(), batch_size=[1], seed=0).reset()
    actions = torch.tensor([[[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]]])
    pi = torch.tensor([math.exp(2) / (1 + math.exp(2)), 1 / (1 + math.exp(2))])
    batch.set(("sensor", "action"), actions)
    batch.set(("sensor", "log_prob"), (actions * pi.log()).sum(-1))
    batch.set(("sensor", "advantage"), torch.tensor([[[1.0], [2.0], [-1.0]]]))
    objective, info = loss.actor_loss(batch, "sensor")
    objective.backward()
    log_temperature = loss.policy.sensor_actor.module[0].module.log_temperature
    assert log_temperature.grad.item() == pytest.approx(-3.52318 / 3, abs=1e-4)  # -1.17439
    assert objective.item() == pytest.approx(-(1 + 2 - 1) / 3, abs=1e-5)
    assert info["clip_fraction"] == 0.0


@pytest.mark.parametrize("density", ["acting", "all"])
def test_the_uav_density_counts_the_flight_and_its_own_sensors_weights(density):
    # log_std 0: every dimension's log N(loc + 1; loc, 1) = -1/2 - log(2 pi)/2 = -1.4189385
    # and its entropy (1 + log(2 pi))/2 = 1.4189385. Sensors 0..R-1 offload to UAV r % N:
    # UAV n acts with its 2 flight dims and the weights of the k_n sensors r = n mod N
    mode = build_joint_policy(tiny_config(), ModelConfig([8], [8]))
    policy = make_probabilistic_policy(mode, log_std_init=0.0, uav_density=density)
    batch = policy(ITDTEnv(tiny_config(), batch_size=[2], seed=0).reset())
    choice = torch.eye(N)[torch.arange(R) % N].expand(2, R, N)
    batch.set(("sensor", "action"), choice.clone())
    dist = policy.actor("uav").get_dist(batch.clone())
    u = dist.mean.detach() + 1.0
    own = torch.tensor([float(sum(r % N == n for r in range(R))) for n in range(N)])
    dims = 2.0 + own if density == "acting" else torch.full((N,), 2.0 + R)
    torch.testing.assert_close(dist.log_prob(u), (-1.4189385 * dims).expand(2, N))
    torch.testing.assert_close(dist.entropy(), (1.4189385 * dims).expand(2, N))
    # moving UAV 0's weight of sensor 1 (offloaded to UAV 1 % N) changes its density only
    # when every dimension counts
    moved = u.clone()
    moved[:, 0, 2 + 1] += 3.0  # (1 + 3)^2 / 2 - 1 / 2 = 7.5 lower
    change = (dist.log_prob(moved) - dist.log_prob(u))[:, 0]
    expected = 0.0 if density == "acting" and N > 1 else -7.5
    torch.testing.assert_close(change, torch.full((2,), expected))

