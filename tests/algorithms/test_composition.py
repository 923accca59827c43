"""Parts by ``_target_``: the paper's algorithms build exactly what their classes build, a
user's own parts plug in from yaml, and every bad part fails before any work with a
ValueError naming its key."""
from __future__ import annotations

import textwrap
from dataclasses import asdict

import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from itdt_rl.assembly import AlgoConfig, build_algorithm, short_name
from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.modules import ExplorationPolicy, ModelConfig, build_critics, build_joint_policy
from itdt_rl.objectives import LOSSES
from itdt_rl.replay import build_replay, replay_config
from itdt_rl.train import train
from itdt_rl.training.config import RunConfig
from itdt_rl.updaters import UPDATERS

from .conftest import TINY_OVERRIDES
from .test_configs import CONF

PAPER = ["su_hatd3", "haddpg", "matd3", "maddpg"]


def composed(*overrides: str, searchpath: str | None = None):
    extra = [f"hydra.searchpath=[file://{searchpath}]"] if searchpath else []
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=[*extra, *overrides])


# ----------------------------------------------------------------------------- the paper
def by_hand(env, model, algo):
    """The paper's parts built straight from their classes, in the order that
    build_algorithm builds them (policy, critics, loss, updater, exploration)."""
    o, u, e = algo.objective, algo.updater, algo.exploration
    policy = build_joint_policy(env, model)
    loss = LOSSES[short_name(o, "objective")](
        policy, build_critics(env, model, o.num_critics), num_critics=o.num_critics,
        policy_noise=o.policy_noise, noise_clip=o.noise_clip, gamma=o.gamma,
        reward_scale=o.reward_scale)
    loss.set_keys(reward={"per_uav": ("uav", "reward_share"), "shared": "reward"}[o.reward])
    updater = UPDATERS[short_name(u, "updater")](loss, env, actor_lr=u.actor_lr, critic_lr=u.critic_lr,
                               policy_delay=u.policy_delay, tau=u.tau, unit=u.unit, order=u.order,
                               shuffle=u.shuffle, teammates=u.teammates,
                               max_grad_norm=u.max_grad_norm, sensor_actor_lr=u.sensor_actor_lr)
    explore = ExplorationPolicy(policy, sigma_init=e.sigma_init, sigma_end=e.sigma_end,
                                annealing_frames=e.annealing_frames, warmup_frames=e.warmup_frames)
    return loss, updater, explore


@pytest.mark.parametrize("critic", ["pooled", "mlp"])
@pytest.mark.parametrize("name", PAPER)
def test_paper_algorithms_build_exactly_what_their_classes_build(name, critic):
    env = ITDTConfig(num_uavs=2, num_sensors=3)
    flat = {} if critic == "pooled" else {"sensor_actor": "mlp", "uav_actor": "mlp"}
    model = ModelConfig([8], [8], [8], pair_cells=[8], critic=critic, **flat)
    overrides = [] if critic == "pooled" else ["algo.objective.reward=shared"]
    algo = AlgoConfig.from_mapping(composed(f"algo={name}", *overrides).algo)
    batch = ITDTEnv(env, batch_size=[4], seed=1).rollout(2).reshape(-1)
    results = []
    for build in (lambda: build_algorithm(env, model, algo), lambda: by_hand(env, model, algo)):
        torch.manual_seed(0)
        built = build()
        loss, updater, explore = (built.loss, built.updater, built.exploration) if hasattr(
            built, "loss") else built
        torch.manual_seed(5)
        value, _ = loss.value_loss(batch)
        actor, _ = loss.actor_loss(batch)
        metrics = updater.update(batch)
        torch.manual_seed(6)
        action = explore(ITDTEnv(env, batch_size=[2], seed=2).reset())["uav", "action"]
        results.append((loss.state_dict(), value.item(), actor.item(), metrics, action))
    (state, *numbers), (state_by_hand, *numbers_by_hand) = results
    assert state.keys() == state_by_hand.keys()
    assert all(torch.equal(state[k], state_by_hand[k]) for k in state)
    assert numbers[:3] == numbers_by_hand[:3] and torch.equal(numbers[3], numbers_by_hand[3])


# ----------------------------------------------------------------------------- user parts
MY_PARTS = '''
import torch
from tensordict.nn import TensorDictModule
from torch import nn

from itdt_rl.modules import ExplorationPolicy
from itdt_rl.modules.critics import CRITIC_IN_KEYS, CentralCritic, critic_input_dim
from itdt_rl.objectives import MultiGroupTD3Loss
from itdt_rl.replay import compact_replay
from itdt_rl.updaters import SequentialUpdater


def wide_critic(env_config, *, width=8):
    """A critic the library does not have: one hidden layer of tanh units."""
    return TensorDictModule(CentralCritic(critic_input_dim(env_config), [width], "tanh"),
                            in_keys=list(CRITIC_IN_KEYS), out_keys=["state_action_value"])


class LinearBody(nn.Module):
    def __init__(self, env_config, group, *, scale=1.0):
        super().__init__()
        obs = env_config.sensor_obs_dim if group == "sensor" else env_config.uav_obs_dim
        act = env_config.sensor_action_dim if group == "sensor" else env_config.uav_action_dim
        self.linear, self.scale = nn.Linear(obs, act), scale

    def forward(self, obs):
        return self.scale * self.linear(obs)


class ScaledTD3(MultiGroupTD3Loss):
    def __init__(self, policy, critics, *, factor=2.0, **kwargs):
        super().__init__(policy, critics, **kwargs)
        self.factor = factor

    def value_loss(self, batch):
        loss, info = super().value_loss(batch)
        return self.factor * loss, info


class CountingUpdater(SequentialUpdater):
    pass


class ConstantNoise(ExplorationPolicy):
    def __init__(self, policy, *, sigma=0.1, warmup_frames=0):
        super().__init__(policy, sigma_init=sigma, sigma_end=sigma, warmup_frames=warmup_frames)


def small_replay(env_config, *, capacity=100, batch_size=4):
    return compact_replay(env_config, capacity=capacity, batch_size=batch_size)


def not_a_critic(env_config):
    return nn.Linear(2, 2)


def needs_depth(env_config, *, depth):
    return wide_critic(env_config)


def not_a_loss(policy, critics, *, num_critics=2, reward_key="reward"):
    return policy


class WrongShape(nn.Module):
    def __init__(self, env_config, group):
        super().__init__()
        self.linear = nn.Linear(env_config.sensor_obs_dim, 7)

    def forward(self, obs):
        return self.linear(obs)
'''

USER_ALGO = """
defaults:
  - exploration: constant
  - _self_
name: user_algo
objective:
  _target_: my_test_parts.ScaledTD3
  factor: 3.0
  num_critics: 2
  reward: shared
  gamma: 0.9
updater:
  _target_: my_test_parts.CountingUpdater
  policy_delay: 1
"""


@pytest.fixture
def user_conf(tmp_path, monkeypatch):
    """my_test_parts.py on the python path and a config dir with the user's yamls."""
    (tmp_path / "my_test_parts.py").write_text(textwrap.dedent(MY_PARTS))
    monkeypatch.syspath_prepend(str(tmp_path))
    conf = tmp_path / "conf"
    (conf / "algo" / "exploration").mkdir(parents=True)
    (conf / "algo" / "exploration" / "constant.yaml").write_text(
        "_target_: my_test_parts.ConstantNoise\nsigma: 0.2\nwarmup_frames: 10\n")
    # no objective or updater in the defaults list: theirs are the user's parts whole (a
    # default's keys, e.g. td3's policy_noise, would be merged into them)
    (conf / "algo" / "user_algo.yaml").write_text(USER_ALGO)
    return conf


def user_cfg(conf):
    cfg = composed("algo=user_algo", *TINY_OVERRIDES, searchpath=str(conf))
    container = OmegaConf.to_container(cfg, resolve=True)
    container["model"]["critic"] = {"_target_": "my_test_parts.wide_critic", "width": 4}
    container["model"]["uav_actor"] = {"_target_": "my_test_parts.LinearBody", "scale": 0.5}
    container["model"]["sensor_actor"] = "mlp"
    return container


def test_user_parts_plug_in_from_yaml_and_train(user_conf, tmp_path):
    container = user_cfg(user_conf)
    assert container["algo"]["exploration"] == {
        "_target_": "my_test_parts.ConstantNoise", "sigma": 0.2, "warmup_frames": 10}
    run = RunConfig.from_mapping(container)
    saved = asdict(run.algo)  # the yaml, and the factories' defaults of the keys it leaves out
    for part in ("objective", "updater", "exploration"):
        assert {k: saved[part][k] for k in container["algo"][part]} == container["algo"][part]
    assert saved["updater"]["tau"] == 0.005  # the factory's default, filled in
    assert asdict(run.model)["critic"] == container["model"]["critic"]
    algo = build_algorithm(run.env, run.model, run.algo)
    assert type(algo.loss).__name__ == "ScaledTD3" and algo.loss.factor == 3.0
    assert algo.loss.gamma == 0.9 and algo.loss.tensor_keys.reward == "reward"
    assert type(algo.updater).__name__ == "CountingUpdater" and algo.updater.policy_delay == 1
    assert type(algo.exploration).__name__ == "ConstantNoise" and algo.exploration.sigma == 0.2
    assert algo.exploration.policy is algo.loss.policy is algo.policy
    assert type(algo.policy.uav_actor.module[0]).__name__ == "LinearBody"
    assert algo.loss.qvalue_network.module.mlp[1].__class__ is torch.nn.Tanh
    container["train"] = {**container.get("train", {}), "keep_replay": True}  # to resume it below
    summary = train(container, run_dir=tmp_path / "run")
    assert (summary["iterations"], summary["updates"]) == (2, 4)
    resumed = train({"resume": str(tmp_path / "run")})  # config.yaml re-reads the targets
    assert resumed["iterations"] == 2


def test_a_user_part_can_be_chosen_on_the_command_line(user_conf):
    algo = composed("algo=su_hatd3", "algo/exploration=constant", searchpath=str(user_conf)).algo
    assert AlgoConfig.from_mapping(algo).exploration._target_ == "my_test_parts.ConstantNoise"


def test_a_user_replay_part(user_conf):
    cfg = replay_config({"_target_": "my_test_parts.small_replay", "batch_size": 3})
    env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
    buffer = build_replay(cfg, env.config)
    buffer.extend(env.rollout(2).reshape(-1))
    assert buffer.sample()["uav", "observation"].shape == (3, 2, 24)


# ----------------------------------------------------------------------------- bad parts
READ_ERRORS = [  # (where, its new value, the key named, what the error shows)
    (("algo", "updater", "order"), "sideways", "algo.updater.order", "got 'sideways'"),
    (("algo", "objective"), {"_target_": "my_missing_parts.Loss"}, "algo.objective._target_",
     "does not import, got 'my_missing_parts.Loss'"),
    (("algo", "objective"), {"_target_": "my_test_parts.ScaledTD3", "factr": 2.0},
     "algo.objective.factr", "not an argument of my_test_parts.ScaledTD3, got 2.0"),
    (("algo", "objective"), {"_target_": "torch.nn.Linear"}, "algo.objective._target_",
     "must name an nn.Module objective with value_loss and actor_loss, got 'torch.nn.Linear'"),
    (("algo", "objective"), {"_target_": "my_test_parts.ScaledTD3", "num_critics": 0},
     "algo.objective.num_critics", "got 0"),
    (("algo", "objective"), {"_target_": "my_test_parts.ScaledTD3", "reward": "mine"},
     "algo.objective.reward", "got 'mine'"),
    (("algo", "updater"), {"_target_": "builtins.list"}, "algo.updater._target_",
     "got 'builtins.list'"),
    (("algo", "updater"), {"_target_": "my_test_parts.CountingUpdater", "delay": 2},
     "algo.updater.delay", "not an argument of my_test_parts.CountingUpdater, got 2"),
    (("algo", "exploration"), {"_target_": "torch.nn.Linear"}, "algo.exploration._target_",
     "must name an nn.Module policy with step, frames, sigma and warmup_frames"),
    (("algo", "exploration"), {"_target_": "my_test_parts.ConstantNoise", "policy": 1},
     "algo.exploration.policy", "passed by the library"),
    (("model", "critic"), {"_target_": "builtins.dict"}, "model.critic._target_",
     "got 'builtins.dict'"),
    (("model", "critic"), {"_target_": "my_test_parts.wide_critic", "depth": 3},
     "model.critic.depth", "not an argument"),
    (("model", "critic"), {"_target_": "my_test_parts.needs_depth"}, "model.critic.depth",
     "is required"),
    (("model", "sensor_actor"), {"_target_": "my_test_parts.wide_critic"},
     "model.sensor_actor._target_", "must take the positional arguments (env_config, group)"),
]


@pytest.mark.parametrize("where,value,key,shown", READ_ERRORS,
                         ids=[".".join(e[0]) + f"={e[1]}"[:40] for e in READ_ERRORS])
def test_a_bad_part_fails_on_reading_naming_its_key(where, value, key, shown, user_conf,
                                                     tmp_path):
    container = OmegaConf.to_container(composed(*TINY_OVERRIDES), resolve=True)
    node = container
    for name in where[:-1]:
        node = node[name]
    node[where[-1]] = value
    run_dir = tmp_path / "run"
    with pytest.raises(ValueError) as error:
        train(container, run_dir=run_dir)
    message = str(error.value)
    assert key in message and shown in message, message
    assert not run_dir.exists()  # nothing written


BUILD_ERRORS = [  # a factory function's result is checked when it is built
    ({"critic": {"_target_": "my_test_parts.not_a_critic"}}, {},
     ("model.critic._target_ must build a TensorDictModule writing 'state_action_value', "
     "got Linear from 'my_test_parts.not_a_critic'")),
    ({"sensor_actor": {"_target_": "my_test_parts.WrongShape"}}, {},
     "model.sensor_actor._target_ must map [*B, 3, 13] to [*B, 3, 2], got [1, 3, 7]"),
    ({}, {"objective": {"_target_": "my_test_parts.not_a_loss"}},
     ("algo.objective._target_ must build an nn.Module objective with value_loss and actor_loss, got "
     "JointPolicy from 'my_test_parts.not_a_loss'")),
    ({}, {"exploration": {"_target_": "itdt_rl.modules.SamplingPolicy", "warmup_frames": 0}},
     ("algo.exploration (itdt_rl.modules.SamplingPolicy): SamplingPolicy needs a stochastic "
     "policy")),
]


@pytest.mark.parametrize("model,algo,shown", BUILD_ERRORS, ids=[e[2][:40] for e in BUILD_ERRORS])
def test_a_bad_part_fails_on_building_naming_its_key(model, algo, shown, user_conf):
    env = ITDTConfig(num_uavs=2, num_sensors=3)
    model = ModelConfig.from_mapping({"actor_cells": [4], "critic_cells": [4],
                                      "sensor_actor_cells": [4], **model})
    algo = AlgoConfig.from_mapping({"objective": {"reward": "shared"}, **algo})
    with pytest.raises(ValueError) as error:
        build_algorithm(env, model, algo)
    assert shown in str(error.value), str(error.value)


# ----------------------------------------------------------------------------- SAC parts
def test_a_factory_of_the_wrong_kind_fails_before_the_run_directory_is_written(user_conf,
                                                                              tmp_path):
    run_dir = tmp_path / "run"
    config = {"env": {"num_uavs": 2, "num_sensors": 3, "episode_length": 5},
              "model": {"critic": {"_target_": "my_test_parts.not_a_critic"}},
              "algo": {"objective": {"reward": "shared"}},
              "train": {"num_envs": 2, "total_frames": 10, "progress": False}}
    with pytest.raises(ValueError, match="model.critic._target_ must build"):
        train(config, run_dir=run_dir)
    assert not run_dir.exists()  # no config.yaml, no logs, no checkpoint


def test_an_interrupted_hasac_run_resumes_exactly(tmp_path, monkeypatch):
    """Temperatures, log-stds and their optimizer state are checkpointed with the rest."""
    from itdt_rl.training.checkpoint import load_checkpoint

    from .test_training import RESUME, assert_same, interrupted_run

    cfg = {**RESUME, "algo": {"name": "hasac", "objective": {"kind": "sac"},
                              "updater": {"policy_delay": 1},
                              "exploration": {"_target_": "itdt_rl.modules.SamplingPolicy",
                                              "warmup_frames": 10}}}
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    train(cfg, run_dir=whole)
    interrupted_run(monkeypatch, cfg, parts)
    train({"resume": str(parts)})
    final = [load_checkpoint(d) for d in (whole, parts)]
    for state in final:
        state.pop("elapsed")
    assert "log_alpha.uav" in final[0]["loss"] and "alpha_optimizer" in final[0]["updater"]
    assert_same(final[0], final[1])
