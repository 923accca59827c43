"""The soft actor-critic loss (HASAC, MASAC) against numbers worked out by hand.

The networks are set to known functions (see conftest): constant actors (the sensors'
logits and the UAVs' Gaussian means are their last biases), a fixed log-std, linear
critics. The loss samples with torch's RNG in a fixed order (each sensor's Gumbel uniforms
``[B, R, N]``, then the UAVs' normal noise ``[B, N, 2 + R]``), so a test draws the same
numbers from the same seed and computes the sample, its log-probability and the target
from the spec's formulas (docs/algorithms.md).
"""
from __future__ import annotations

import math

import pytest
import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.envs.utils import ExplorationType, set_exploration_type

from itdt_rl.metrics import evaluate_policy
from itdt_rl.modules import ModelConfig, SamplingPolicy, build_critics, build_joint_policy
from itdt_rl.objectives import MultiGroupSACLoss
from itdt_rl.updaters import SequentialUpdater, SimultaneousUpdater

from .conftest import (
    FLAT,
    N,
    R,
    critic_input,
    expected_uav_observation,
    replay_batch,
    set_constant_actor,
    set_linear_critics,
    tiny_config,
)

UAV_ACT = 2 + R
SENSOR_LOGITS = torch.tensor([0.4, -0.3])  # every sensor: p = softmax([0.4, -0.3])
UAV_MEAN, SIGMA = 0.2, 0.5  # every UAV action dim: u ~ N(0.2, 0.5^2), a = tanh(u)
ALPHA = {"sensor": 0.3, "uav": 0.2}


def make_sac(*, critic_cells=(1,), alpha=ALPHA, **kwargs) -> MultiGroupSACLoss:
    """A SAC loss over the tiny config's flat nets, with constant actors and set alphas."""
    cfg = tiny_config()
    model = ModelConfig(actor_cells=[8], sensor_actor_cells=[8], critic_cells=list(critic_cells),
                        **FLAT)
    loss = MultiGroupSACLoss(build_joint_policy(cfg, model), build_critics(cfg, model, 2),
                             reward_scale=0.01, **kwargs)
    set_constant_actor(loss.policy.sensor_actor, SENSOR_LOGITS)
    set_constant_actor(loss.policy.uav_actor, torch.full((UAV_ACT,), UAV_MEAN))
    with torch.no_grad():
        loss.policy.uav_actor.module[1].log_std.fill_(math.log(SIGMA))
        for g, a in alpha.items():
            loss.log_alpha[g].fill_(math.log(a))
    return loss


def hand_sample(batch_size: int, seed: int):
    """The loss's sample from ``seed``: the choice, the +-1 one-hot, the UAV action and
    every agent's log-probability, from the spec's formulas."""
    torch.manual_seed(seed)
    uniform = torch.rand(batch_size, R, N).clamp(1e-10, 1 - 1e-10)
    eps = torch.randn(batch_size, N, UAV_ACT)
    choice = (SENSOR_LOGITS - torch.log(-torch.log(uniform))).argmax(-1)  # Gumbel-max
    log_p = SENSOR_LOGITS - torch.logsumexp(SENSOR_LOGITS, 0)
    sensor_log_prob = log_p[choice]  # [B, R]
    one_hot = 2.0 * nn.functional.one_hot(choice, N).float() - 1.0
    u = UAV_MEAN + SIGMA * eps
    gaussian = -0.5 * eps**2 - math.log(SIGMA) - 0.5 * math.log(2 * math.pi)
    uav_log_prob = (gaussian - torch.log(1 - torch.tanh(u) ** 2)).sum(-1)  # [B, N]
    return choice, one_hot, torch.tanh(u), sensor_log_prob, uav_log_prob


def joint_input(state, choice, one_hot, uav_action):
    """The flat critic's input for a state and a joint action (UAV obs rebuilt by hand)."""
    td = state.clone()
    td["uav", "observation"] = expected_uav_observation(state, choice, tiny_config())
    td["sensor", "action"], td["uav", "action"] = one_hot, uav_action
    return critic_input(td)


def linear(loss, vs, cs, target_vs, target_cs):
    set_linear_critics(loss.qvalue_network_params, vs, cs)
    set_linear_critics(loss.target_qvalue_network_params, target_vs, target_cs)


def weights(seed: int, scale: float = 0.02) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    dim = R * (5 + 4 * N) + N * (3 + 7 * R) + R * N + N * UAV_ACT
    return (torch.rand(dim, generator=g) - 0.5) * 2 * scale


# ----------------------------------------------------------------------------- critic
def test_value_loss_is_the_soft_td_error_against_the_hand_target():
    loss = make_sac()
    vs, cs, tvs, tcs = [weights(1), weights(2)], [0.5, -0.2], [weights(3), weights(4)], [0.1, 0.3]
    linear(loss, vs, cs, tvs, tcs)
    batch = replay_batch(envs=4, steps=2)
    batch["next", "terminated"][0] = True  # one terminal transition: no bootstrap there
    torch.manual_seed(11)
    value, info = loss.value_loss(batch)

    choice, one_hot, uav_action, s_logp, u_logp = hand_sample(8, 11)
    x_next = joint_input(batch["next"], choice, one_hot, uav_action)
    q_next = torch.stack([x_next @ v + c for v, c in zip(tvs, tcs)]).min(0).values
    entropy = ALPHA["sensor"] * s_logp.sum(-1) + ALPHA["uav"] * u_logp.sum(-1)
    alive = 1.0 - batch["next", "terminated"].float().squeeze(-1)
    y = 0.01 * batch["next", "reward"].squeeze(-1) + 0.99 * alive * (q_next - entropy)
    x = critic_input(batch)
    expected = sum(((x @ v + c - y) ** 2).mean() for v, c in zip(vs, cs))
    torch.testing.assert_close(info["target_value"], y, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(value, expected, rtol=1e-5, atol=1e-5)
    assert y[0] == pytest.approx(0.01 * float(batch["next", "reward"][0, 0]))  # terminal


class ConstantHeads(nn.Module):
    """A critic of N constant value heads (one parameter per head)."""

    def __init__(self) -> None:
        super().__init__()
        self.value = nn.Parameter(torch.zeros(N))

    def forward(self, sensor_action: torch.Tensor) -> torch.Tensor:
        return self.value.expand(*sensor_action.shape[:-2], N)


def test_per_uav_heads_split_the_entropy_term():
    """Head n: y_n = r_n + gamma (Q'_n - alpha_uav log pi_uav,n - alpha_sensor log pi_sensor / N)."""
    cfg = tiny_config()
    policy = build_joint_policy(cfg, ModelConfig([8], [8], [8], **FLAT))
    critics = [TensorDictModule(ConstantHeads(), [("sensor", "action")], ["state_action_value"])
               for _ in range(2)]
    loss = MultiGroupSACLoss(policy, critics, reward_scale=0.01)
    loss.set_keys(reward=("uav", "reward_share"))
    set_constant_actor(loss.policy.sensor_actor, SENSOR_LOGITS)
    set_constant_actor(loss.policy.uav_actor, torch.full((UAV_ACT,), UAV_MEAN))
    values, targets = torch.tensor([[0.5, -0.1], [0.2, 0.4]]), torch.tensor([[1.0, 0.0], [0.3, 0.2]])
    with torch.no_grad():
        loss.policy.uav_actor.module[1].log_std.fill_(math.log(SIGMA))
        for g, a in ALPHA.items():
            loss.log_alpha[g].fill_(math.log(a))
        loss.qvalue_network_params["module", "value"].copy_(values)
        loss.target_qvalue_network_params["module", "value"].copy_(targets)
    batch = replay_batch(envs=4, steps=2)
    torch.manual_seed(5)
    value, info = loss.value_loss(batch)

    _, _, _, s_logp, u_logp = hand_sample(8, 5)
    q_next = targets[1]  # the critic whose total is lowest: 0.5 < 1.0
    soft = q_next - ALPHA["uav"] * u_logp - ALPHA["sensor"] * s_logp.sum(-1, keepdim=True) / N
    y = 0.01 * batch["next", "uav", "reward_share"] + 0.99 * soft  # [B, N]
    expected = sum(((v - y) ** 2).sum(-1).mean() for v in values)
    torch.testing.assert_close(info["target_value"], y.sum(-1), rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(value, expected, rtol=1e-5, atol=1e-5)


# ----------------------------------------------------------------------------- actor
@pytest.mark.parametrize("unit", ["sensor", "uav", "both"])
def test_actor_loss_is_alpha_log_pi_of_the_live_agents_minus_the_min_q(unit):
    loss = make_sac()
    vs, cs = [weights(1), weights(2)], [0.5, -0.2]
    linear(loss, vs, cs, vs, cs)
    batch = replay_batch(envs=4, steps=2)
    live = None if unit == "both" else {
        "sensor": torch.full((R,), unit == "sensor"), "uav": torch.full((N,), unit == "uav")}
    torch.manual_seed(3)
    actor, _info = loss.actor_loss(batch, live=live)

    choice, one_hot, uav_action, s_logp, u_logp = hand_sample(8, 3)
    x = joint_input(batch, choice, one_hot, uav_action)
    q = torch.stack([x @ v + c for v, c in zip(vs, cs)]).min(0).values
    entropy = (ALPHA["sensor"] * s_logp.sum(-1) * (unit != "uav")
               + ALPHA["uav"] * u_logp.sum(-1) * (unit != "sensor"))
    torch.testing.assert_close(actor, (entropy - q).mean(), rtol=1e-5, atol=1e-5)
    actor.backward()
    moved = {g: any(p.grad is not None and p.grad.abs().sum() > 0
                    for p in loss.policy.actor(g).parameters()) for g in ("sensor", "uav")}
    assert moved == {"sensor": unit != "uav", "uav": unit != "sensor"}
    assert all(p.grad is None for p in loss.qvalue_network_params.values(True, True))


def test_buffer_teammates_are_the_replayed_actions():
    loss = make_sac()
    batch = replay_batch(envs=4, steps=2)
    seen = {}
    forward = loss.policy.forward

    def record(td, **kwargs):
        out = forward(td, **kwargs)
        seen["sensor"] = out["sensor", "action"].detach().clone()
        return out

    loss.policy.forward = record
    live = {"sensor": torch.zeros(R, dtype=torch.bool), "uav": torch.ones(N, dtype=torch.bool)}
    loss.actor_loss(batch, live=live, from_buffer={g: ~m for g, m in live.items()})
    assert torch.equal(seen["sensor"], batch["sensor", "action"])


# ----------------------------------------------------------------------------- temperature
def test_alpha_loss_and_its_step_toward_the_target_entropy():
    loss = make_sac(sensor_entropy_fraction=0.5, uav_entropy_per_dim=-1.0)
    targets = {"sensor": 0.5 * R * math.log(N), "uav": -1.0 * N * UAV_ACT}
    assert loss.target_entropy == pytest.approx(targets)
    batch = replay_batch(envs=4, steps=2)
    torch.manual_seed(9)
    value, info = loss.alpha_loss(batch)
    _, _, _, s_logp, u_logp = hand_sample(8, 9)
    log_pi = {"sensor": s_logp.sum(-1).mean(), "uav": u_logp.sum(-1).mean()}
    expected = -sum(math.log(ALPHA[g]) * (log_pi[g] + targets[g]) for g in ALPHA)
    torch.testing.assert_close(value, expected, rtol=1e-5, atol=1e-5)
    assert info["entropy_uav"] == pytest.approx(-float(log_pi["uav"]), rel=1e-5)
    value.backward()
    for g in ALPHA:  # d loss / d log alpha_g = -(mean log pi_g + H_g)
        grad = -(log_pi[g] + targets[g])
        assert loss.log_alpha[g].grad == pytest.approx(float(grad), rel=1e-5)


@pytest.mark.parametrize("cls", [SequentialUpdater, SimultaneousUpdater])
def test_updater_steps_the_temperatures_after_each_actor_round(cls):
    loss = make_sac(critic_cells=(8,), alpha_lr=0.01)
    updater = cls(loss, tiny_config(), policy_delay=2)
    batch = replay_batch(envs=4, steps=2)
    before = {g: float(p) for g, p in loss.log_alpha.items()}
    metrics = updater.update(batch)  # a critic update only
    assert "loss_alpha" not in metrics and before == {g: float(p) for g, p in loss.log_alpha.items()}
    metrics = updater.update(batch)  # critic, actors, temperatures
    assert {"loss_alpha", "alpha_sensor", "alpha_uav", "entropy_sensor"} <= set(metrics)
    # both groups are more random than their targets: Adam's first step lowers log alpha by lr
    for g, p in loss.log_alpha.items():
        assert float(p) == pytest.approx(before[g] - 0.01, abs=1e-6)
    state = updater.state_dict()
    assert "alpha_optimizer" in state
    fresh = cls(make_sac(critic_cells=(8,)), tiny_config(), policy_delay=2)
    fresh.load_state_dict(state)
    assert fresh.alpha_optimizer.state_dict()["state"].keys() == state["alpha_optimizer"]["state"].keys()


# ----------------------------------------------------------------------------- HASAC order
def test_sequential_uav_unit_samples_from_the_freshly_updated_sensor_policy(monkeypatch):
    cfg = tiny_config()
    model = ModelConfig([8], [8], [16], **FLAT)
    loss = MultiGroupSACLoss(build_joint_policy(cfg, model), build_critics(cfg, model, 2),
                             reward_scale=0.01)
    updater = SequentialUpdater(loss, cfg, policy_delay=1, actor_lr=0.05)
    batch = replay_batch(envs=8, steps=2)
    body = loss.policy.sensor_actor.module[0]
    calls, current = [], {}
    body.register_forward_hook(lambda m, i, o: current.get("unit") and calls.append(
        (current["unit"], o.detach().clone())))
    actor_loss = loss.actor_loss

    def recorded(td, *, live=None, from_buffer=None):
        current["unit"] = next(g for g, m in live.items() if m.all())
        try:
            return actor_loss(td, live=live, from_buffer=from_buffer)
        finally:
            current.clear()

    monkeypatch.setattr(loss, "actor_loss", recorded)
    with torch.no_grad():
        before = body(batch["sensor", "observation"])
    updater.update(batch)
    with torch.no_grad():
        after = body(batch["sensor", "observation"])
    assert [unit for unit, _ in calls] == ["sensor", "uav"]
    assert (after - before).abs().max() > 1e-3  # the sensor step moved the logits
    torch.testing.assert_close(calls[0][1], before)
    torch.testing.assert_close(calls[1][1], after)  # fresh: the updated sensor policy


# ----------------------------------------------------------------------------- modes
def test_deterministic_evaluation_takes_the_mode_which_the_saved_policy_is():
    cfg = tiny_config(episode_length=4)
    mode = build_joint_policy(cfg, ModelConfig([8], [8], [8]))
    loss = MultiGroupSACLoss(mode, build_critics(cfg, ModelConfig([8], [8], [8]), 2))
    td = replay_batch(envs=4, steps=1).select(*mode.in_keys)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        stochastic = loss.policy(td.clone())
        logits = loss.policy.sensor_actor.module[0](td["sensor", "observation"])
        deterministic = mode(td.clone())
    expected = 2.0 * nn.functional.one_hot(logits.argmax(-1), N).float() - 1.0
    assert torch.equal(stochastic["sensor", "action"], expected)
    assert torch.equal(deterministic["sensor", "action"].argmax(-1), logits.argmax(-1))
    # tanh of the mean: the deterministic actor's action (a bounded body's: up to its clamp)
    torch.testing.assert_close(deterministic["uav", "action"], stochastic["uav", "action"],
                               rtol=0, atol=2e-4)
    scored = [evaluate_policy(p, cfg, episodes=2, seed=1)[0] for p in (mode, loss.policy)]
    assert scored[0] == pytest.approx(scored[1], rel=1e-3)
    with torch.no_grad():  # outside evaluation it samples
        samples = [loss.policy(td.clone())["uav", "action"] for _ in range(2)]
    assert not torch.equal(samples[0], samples[1])


def test_sampling_policy_warms_up_with_one_hot_choices_then_samples():
    cfg = tiny_config()
    loss = MultiGroupSACLoss(build_joint_policy(cfg), build_critics(cfg, ModelConfig(), 2))
    explore = SamplingPolicy(loss.policy, warmup_frames=4)
    td = replay_batch(envs=4, steps=1).select(*loss.policy.in_keys)
    out = explore(td.clone())
    assert set(out["sensor", "action"].unique().tolist()) == {-1.0, 1.0}
    assert ("sensor", "log_prob") not in out.keys(True)
    explore.step(4)
    out = explore(td.clone())
    assert (out["sensor", "action"] == 1).sum(-1).eq(1).all()  # the policy's one-hot sample
    with pytest.raises(ValueError, match="needs a stochastic policy"):
        SamplingPolicy(build_joint_policy(cfg))


def test_categorical_log_prob_has_the_entropy_gradient():
    """log pi of the straight-through sample is log p_k forward and differentiable."""
    from itdt_rl.modules import CategoricalOffloading

    logits = torch.tensor([[0.5, -0.5, 0.1]], requires_grad=True)
    torch.manual_seed(0)
    action, log_prob = CategoricalOffloading()(logits)
    k = int(action.argmax(-1))
    assert log_prob.item() == pytest.approx(float(torch.log_softmax(logits, -1)[0, k]))
    log_prob.sum().backward()
    assert logits.grad.abs().sum() > 0


# ----------------------------------------------------------------------------- end to end
@pytest.mark.parametrize("name,updater", [("hasac", SequentialUpdater),
                                          ("masac", SimultaneousUpdater)])
def test_hasac_and_masac_compose_from_yaml_and_train_two_iterations(name, updater, tmp_path):
    from hydra import compose, initialize_config_dir

    from itdt_rl.train import train
    from itdt_rl.training.policy_file import load_policy
    from itdt_rl.training.logs import read_scalars

    from .conftest import TINY_OVERRIDES
    from .test_configs import CONF

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=[f"algo={name}", *TINY_OVERRIDES,
                                           "train.keep_replay=true"])  # to resume it below
    assert cfg.algo.objective._target_ == "itdt_rl.objectives.MultiGroupSACLoss"
    assert cfg.algo.updater.policy_delay == 1
    assert cfg.algo.updater._target_ == {"hasac": "itdt_rl.updaters.SequentialUpdater",
                                         "masac": "itdt_rl.updaters.SimultaneousUpdater"}[name]
    summary = train(cfg, run_dir=tmp_path)
    assert (summary["algo"], summary["iterations"], summary["frames"], summary["updates"]) == (
        name, 2, 20, 4)
    scalars = read_scalars(tmp_path)
    for metric in ("loss_critic", "loss_actor", "loss_alpha", "alpha_sensor", "entropy_uav",
                   "eval_return", "sigma"):
        assert scalars[metric][0] == [1, 2], metric  # actors and temperatures every update
    # the saved policy is the deterministic mode policy: it loads from the model config alone
    policy, env_config = load_policy(tmp_path)
    with torch.no_grad():
        ran = policy(replay_batch(env_config, envs=2, steps=1).select(*policy.in_keys))
    assert ran["uav", "action"].shape == (2, N, UAV_ACT)
    resumed = train({"resume": str(tmp_path)})  # config.yaml re-reads and matches the checkpoint
    assert resumed["iterations"] == 2


#: HASAC on the small problem of test_training.py (N=2, R=6, T=10): 2,000 frames, 25
#: updates an iteration after 200 warm-up frames. The pooled critic's straight-through
#: offloading gradient needs a temperature of 1 for one-hot actions (at 0.1 it saturates).
LEARN_HASAC = {
    "seed": 0,
    "env": {"num_uavs": 2, "num_sensors": 6, "episode_length": 10},
    "model": {"actor_cells": [32, 32], "sensor_actor_cells": [32, 32], "critic_cells": [64, 64],
              "offloading_temperature": 1.0},
    "algo": {
        "name": "hasac",
        "objective": {"kind": "sac", "gamma": 0.5, "reward_scale": 0.01, "alpha_init": 0.02},
        "updater": {"actor_lr": 5e-4, "critic_lr": 3e-3, "policy_delay": 1},
        "exploration": {"_target_": "itdt_rl.modules.SamplingPolicy", "warmup_frames": 200},
    },
    "replay": {"capacity": 100_000, "batch_size": 64},
    "train": {"num_envs": 10, "total_frames": 2000, "updates_per_iteration": 25,
              "eval_every": 1000, "eval_episodes": 16, "checkpoint_every": 1000, "threads": 1,
              "progress": False},
}


def test_short_hasac_run_clearly_beats_its_untrained_policy(tmp_path):
    from itdt_rl.training.config import RunConfig
    from itdt_rl.training.trainer import Trainer

    run = RunConfig.from_mapping(LEARN_HASAC)
    trainer = Trainer(run, tmp_path)
    untrained, _ = evaluate_policy(trainer.algo.policy, run.env, episodes=16,
                                   seed=run.train.eval_seed)
    summary = trainer.train()
    print(f"untrained eval return {untrained['return']:.1f}, trained {summary['eval_return']:.1f}")
    assert summary["frames"] == 2000 and summary["updates"] == 19 * 25
    # about 375 untrained and 2,350 trained on these seeded episodes
    assert summary["eval_return"] > untrained["return"] + 1000.0
    assert summary["eval_fidelity"] > untrained["fidelity"] + 20.0

