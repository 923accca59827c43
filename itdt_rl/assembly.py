"""Algorithm assembly: an objective, an updater and an exploration part, built around the
networks.

SU-HATD3, HADDPG, MATD3 and MADDPG differ only in the two parts that the paper compares
(critic count with smoothing, and sequential or simultaneous actor updates); HASAC and
MASAC swap the objective for the soft actor-critic one. Each algorithm is a yaml in
``itdt_rl/conf/algo/`` choosing an ``objective``, an ``updater`` and an ``exploration``; this
module reads such a config and builds the parts. Every part, the library's (by its short
name, e.g. ``kind: td3``) as a user's, is named by ``_target_`` and read by
:func:`itdt_rl.config.target_config`: a new algorithm is a new yaml over the same parts.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import nn

from itdt_rl.config import PARTS, REWARD_KEYS, TargetConfig, build_part, is_target, target_config
from itdt_rl.envs.config import ITDTConfig
from itdt_rl.modules.actors import actor_network
from itdt_rl.modules.builders import ModelConfig, build_critics, build_joint_policy
from itdt_rl.modules.policy import JointPolicy
from itdt_rl.utils.config import from_mapping, to_container

__all__ = ["REWARD_KEYS", "AlgoConfig", "Algorithm", "build_algorithm", "part_config"]

#: The sections of an algorithm and the kind of part each holds.
SECTIONS = {"objective": "objective", "updater": "updater", "exploration": "exploration"}


def part_config(mapping: Mapping[str, Any] | TargetConfig | None, name: str) -> TargetConfig:
    """``algo.<name>``: a library part by ``kind`` (or the section's default part when
    the mapping names none) or any part by ``_target_``, with its arguments.

    ``algo.objective`` also holds the reserved keys ``num_critics`` (how many critics are
    built and passed; default: the loss's ``num_qvalue_nets`` default, else 2) and
    ``reward`` (``per_uav`` or ``shared``; default ``per_uav``).

    Examples:
        >>> part_config({"kind": "sac", "gamma": 0.9}, "objective").gamma
        0.9
        >>> part_config({"kind": "ddpg"}, "objective").num_critics
        1
        >>> part_config({"kind": "sac", "policy_noise": 0.2}, "objective")
        Traceback (most recent call last):
        ...
        ValueError: algo.objective.policy_noise is not an argument of itdt_rl.objectives.MultiGroupSACLoss, got 0.2 (its arguments: ['num_qvalue_nets', 'alpha_init', 'alpha_lr', 'sensor_entropy_fraction', 'uav_entropy_per_dim', 'gumbel_temperature', 'log_std_init', 'gamma', 'reward_scale'])
    """
    if isinstance(mapping, TargetConfig):
        return mapping
    return target_config(to_container(mapping) or {}, f"algo.{name}", PARTS[SECTIONS[name]])


@dataclass
class AlgoConfig:
    """An algorithm: a name, an objective, an updater and an exploration part.

    Each part is the library's (by ``kind``) or any class or factory named by
    ``_target_`` (see :mod:`itdt_rl.config.parts`).

    Examples:
        >>> algo = AlgoConfig.from_mapping({"name": "x", "updater": {"kind": "simultaneous"}})
        >>> algo.objective.target, algo.updater.teammates
        ('itdt_rl.objectives.MultiGroupTD3Loss', 'buffer')
        >>> AlgoConfig.from_mapping({"name": "x", "objective": {"kind": "ppo"}})
        Traceback (most recent call last):
        ...
        ValueError: algo.objective.kind must be one of ['ddpg', 'sac', 'td3'], got 'ppo'
    """

    name: str = "su_hatd3"
    objective: Any = field(default_factory=lambda: part_config(None, "objective"))
    updater: Any = field(default_factory=lambda: part_config(None, "updater"))
    exploration: Any = field(default_factory=lambda: part_config(None, "exploration"))

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> AlgoConfig:
        """Builds the config from a (Hydra) mapping; unknown keys are an error."""
        values = dict(to_container(mapping) or {})
        for name in SECTIONS:
            values[name] = part_config(values.get(name), name)
        return from_mapping(cls, values, "algo")


@dataclass
class Algorithm:
    """The built parts of an algorithm, ready to train.

    Args:
        policy: the deterministic joint policy that is evaluated, saved and exported (for
            a stochastic objective: its mode, whose parameters the loss's policy shares).
        exploration: the policy that collects.
        loss: the objective.
        updater: the update schedule.

    Examples:
        >>> algo = build_algorithm(ITDTConfig(num_uavs=1, num_sensors=2),
        ...                        ModelConfig([8], [8]), AlgoConfig())
        >>> algo.exploration.policy is algo.policy is algo.loss.policy
        True
    """

    policy: JointPolicy
    exploration: Any
    loss: Any
    updater: Any

    def networks(self) -> list[nn.Module]:
        """The networks an update runs forward: each group's actor body, then the critic
        (one module: the loss holds every critic's weights, online and target, as
        parameter sets of it).

        Examples:
            >>> algo = build_algorithm(ITDTConfig(num_uavs=1, num_sensors=2),
            ...                        ModelConfig([8], [8]), AlgoConfig())
            >>> [type(n).__name__ for n in algo.networks()]
            ['PerUAVScoreActor', 'PerSensorStepActor', 'PooledCritic']
        """
        bodies = [actor_network(getattr(self.policy, f"{g}_actor"), g).body
                  for g in ("sensor", "uav")]
        return [*bodies, self.loss.qvalue_network.module]


def build_algorithm(env: ITDTConfig, model: ModelConfig, algo: AlgoConfig) -> Algorithm:
    """Builds policy, critics, loss, updater and exploration from their configs.

    In this order: the joint policy (``model``), ``num_critics`` critics (``model.critic``),
    the objective ``(policy, critics)``, the updater ``(loss)``, the exploration
    ``(loss.policy)``: the policy that the objective trains (for SAC, the stochastic
    policy around the joint policy's means).

    Examples:
        >>> algo = build_algorithm(ITDTConfig(num_uavs=2, num_sensors=3),
        ...                        ModelConfig([16], [16]), AlgoConfig())
        >>> type(algo.loss).__name__, type(algo.updater).__name__
        ('MultiGroupTD3Loss', 'SequentialUpdater')
        >>> sac = AlgoConfig.from_mapping({"objective": {"kind": "sac"},
        ...                                "exploration": {"kind": "sample", "warmup_frames": 0}})
        >>> algo = build_algorithm(ITDTConfig(num_uavs=2, num_sensors=3), ModelConfig([16], [16]), sac)
        >>> type(algo.loss).__name__, type(algo.exploration).__name__
        ('MultiGroupSACLoss', 'SamplingPolicy')
    """
    o = algo.objective
    if o.reward == "per_uav" and not is_target(model.critic) and model.critic != "pooled":
        raise ValueError(
            "algo.objective.reward=per_uav needs one value head per UAV (model.critic=pooled), "
            f"got model.critic={model.critic!r}; use algo.objective.reward=shared"
        )
    policy = build_joint_policy(env, model)
    loss = build_part(o, policy, build_critics(env, model, o.num_critics))
    loss.set_keys(reward=REWARD_KEYS[o.reward])
    updater = build_part(algo.updater, loss)
    exploration = build_part(algo.exploration, loss.policy)
    return Algorithm(policy, exploration, loss, updater)


def check_algorithm(env: ITDTConfig, model: ModelConfig, algo: AlgoConfig) -> None:
    """Builds the algorithm once and drops it, the RNG left as it was: each part checks
    its own values when it is built (its class is where they are defined), so this is
    how a run checks them before it writes anything.

    Examples:
        >>> bad = AlgoConfig.from_mapping({"updater": {"tau": 0}})
        >>> check_algorithm(ITDTConfig(num_uavs=1, num_sensors=2), ModelConfig([8], [8]), bad)
        Traceback (most recent call last):
        ...
        ValueError: algo.updater.tau must be in (0, 1], got 0
    """
    with torch.random.fork_rng(devices=[]):
        build_algorithm(env, model, algo)
