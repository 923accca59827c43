"""Algorithms as compositions: an objective, an updater and an exploration schedule.

SU-HATD3, HADDPG, MATD3 and MADDPG differ only in the two parts that the paper compares
(critic count with smoothing, and sequential or simultaneous actor updates); HASAC and
MASAC swap the objective for the soft actor-critic one. Each is a yaml in ``conf/algo/``
choosing an ``objective``, an ``updater`` and an ``exploration``. A new algorithm is a new
yaml over the same parts, and any part may be the user's own, named by ``_target_``
(:mod:`itdt_rl.composition`).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from itdt_rl.composition import PARTS, TargetConfig, build_part, is_target, target_config
from itdt_rl.envs.config import ITDTConfig
from itdt_rl.modules.builders import ModelConfig, build_critics, build_joint_policy
from itdt_rl.modules.policy import ExplorationPolicy, JointPolicy
from itdt_rl.objectives import LOSSES, MultiGroupSACLoss
from itdt_rl.part_configs import (
    OBJECTIVES,
    REWARD_KEYS,
    ExplorationConfig,
    ObjectiveConfig,
    SACObjectiveConfig,
    UpdaterConfig,
)
from itdt_rl.updaters import UPDATERS
from itdt_rl.utils.config import from_mapping, to_container

__all__ = [
    "OBJECTIVES",
    "REWARD_KEYS",
    "AlgoConfig",
    "Algorithm",
    "ExplorationConfig",
    "ObjectiveConfig",
    "SACObjectiveConfig",
    "UpdaterConfig",
    "build_algorithm",
    "exploration_config",
    "objective_config",
    "updater_config",
]


def objective_config(mapping: Mapping[str, Any] | None) -> Any:
    """``algo.objective``: a library kind (``td3``, ``ddpg``, ``sac``) or a ``_target_``.

    A ``_target_`` objective is called as ``factory(policy, critics, **args)``; its
    reserved keys ``num_critics`` (default 2: how many critics are built and passed) and
    ``reward`` (``per_uav`` or ``shared``; default: the loss's own reward key) are read by
    :func:`build_algorithm` and not passed on.

    Examples:
        >>> objective_config({"kind": "sac", "gamma": 0.9}).gamma
        0.9
        >>> objective_config({"kind": "sac", "policy_noise": 0.2})
        Traceback (most recent call last):
        ...
        ValueError: unknown algo.objective config key 'policy_noise' for algo.objective.kind, got 'sac' (known: ['kind', 'num_critics', 'gamma', 'reward_scale', 'reward', 'alpha_init', 'alpha_lr', 'sensor_entropy_fraction', 'uav_entropy_per_dim', 'gumbel_temperature', 'log_std_init'])
    """
    values = dict(to_container(mapping) or {})
    if is_target(values):
        config = target_config(values, "algo.objective", PARTS["objective"])
        n = config.num_critics
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"algo.objective.num_critics must be a positive integer, got {n!r}")
        if config.reward is not None and config.reward not in REWARD_KEYS:
            raise ValueError(f"algo.objective.reward must be one of {sorted(REWARD_KEYS)}, "
                             f"got {config.reward!r}")
        return config
    kind = values.get("kind", "td3")
    if kind not in OBJECTIVES:
        raise ValueError(f"algo.objective.kind must be one of {sorted(OBJECTIVES)}, got {kind!r}")
    known = [f.name for f in fields(OBJECTIVES[kind])]
    for key in values:
        if key not in known:
            raise ValueError(f"unknown algo.objective config key {key!r} for algo.objective.kind, "
                             f"got {kind!r} (known: {known})")
    return OBJECTIVES[kind](**values)


def updater_config(mapping: Mapping[str, Any] | None) -> UpdaterConfig | TargetConfig:
    """``algo.updater``: :class:`UpdaterConfig`, or a ``_target_`` called as
    ``factory(loss, **args)``.

    Examples:
        >>> updater_config({"_target_": "itdt_rl.updaters.SimultaneousUpdater",
        ...                 "policy_delay": 1}).arguments()
        {'policy_delay': 1}
    """
    values = to_container(mapping) or {}
    if is_target(values):
        return target_config(values, "algo.updater", PARTS["updater"])
    return from_mapping(UpdaterConfig, values, "algo.updater")


def exploration_config(mapping: Mapping[str, Any] | None) -> ExplorationConfig | TargetConfig:
    """``algo.exploration``: :class:`ExplorationConfig` (Gaussian), or a ``_target_``
    called as ``factory(policy, **args)`` with the policy that the objective trains.

    Examples:
        >>> exploration_config({"_target_": "itdt_rl.modules.SamplingPolicy",
        ...                     "warmup_frames": 100}).warmup_frames
        100
    """
    values = to_container(mapping) or {}
    if is_target(values):
        return target_config(values, "algo.exploration", PARTS["exploration"])
    return from_mapping(ExplorationConfig, values, "algo.exploration")


@dataclass
class AlgoConfig:
    """An algorithm: a name, an objective, an updater and an exploration schedule.

    Each part is the library's (by ``kind``) or any class or factory named by
    ``_target_`` (see :mod:`itdt_rl.composition`).

    Examples:
        >>> algo = AlgoConfig.from_mapping({"name": "x", "updater": {"kind": "simultaneous"}})
        >>> algo.objective.kind, algo.updater.kind
        ('td3', 'simultaneous')
        >>> AlgoConfig.from_mapping({"name": "x", "objective": {"kind": "ppo"}})
        Traceback (most recent call last):
        ...
        ValueError: algo.objective.kind must be one of ['ddpg', 'sac', 'td3'], got 'ppo'
    """

    name: str = "su_hatd3"
    objective: Any = field(default_factory=ObjectiveConfig)
    updater: Any = field(default_factory=UpdaterConfig)
    exploration: Any = field(default_factory=ExplorationConfig)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> AlgoConfig:
        """Builds the config from a (Hydra) mapping; unknown keys are an error."""
        values = dict(to_container(mapping) or {})
        values["objective"] = objective_config(values.get("objective"))
        values["updater"] = updater_config(values.get("updater"))
        values["exploration"] = exploration_config(values.get("exploration"))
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


def _loss(o: Any, policy: JointPolicy, critics: list) -> Any:
    if isinstance(o, TargetConfig):
        return build_part(o, policy, critics)
    if o.kind == "sac":
        return MultiGroupSACLoss(
            policy, critics, num_qvalue_nets=o.num_critics, gamma=o.gamma,
            reward_scale=o.reward_scale, alpha_init=o.alpha_init, alpha_lr=o.alpha_lr,
            sensor_entropy_fraction=o.sensor_entropy_fraction,
            uav_entropy_per_dim=o.uav_entropy_per_dim,
            gumbel_temperature=o.gumbel_temperature, log_std_init=o.log_std_init,
        )
    return LOSSES[o.kind](
        policy,
        critics,
        num_qvalue_nets=o.num_critics,
        policy_noise=o.policy_noise,
        noise_clip=o.noise_clip,
        gamma=o.gamma,
        reward_scale=o.reward_scale,
    )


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
        >>> sac = AlgoConfig.from_mapping({"objective": {"kind": "sac"}, "exploration": {
        ...     "_target_": "itdt_rl.modules.SamplingPolicy", "warmup_frames": 0}})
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
    loss = _loss(o, policy, build_critics(env, model, o.num_critics))
    if o.reward is not None:
        loss.set_keys(reward=REWARD_KEYS[o.reward])
    u = algo.updater
    if isinstance(u, TargetConfig):
        updater = build_part(u, loss)
    else:
        updater = UPDATERS[u.kind](
            loss,
            actor_lr=u.actor_lr,
            critic_lr=u.critic_lr,
            policy_delay=u.policy_delay,
            tau=u.tau,
            unit=u.unit,
            order=u.order,
            shuffle=u.shuffle,
            teammates=u.teammates,
            max_grad_norm=u.max_grad_norm,
            sensor_actor_lr=u.sensor_actor_lr,
        )
    e = algo.exploration
    if isinstance(e, TargetConfig):
        exploration = build_part(e, loss.policy)
    else:
        exploration = ExplorationPolicy(
            loss.policy,
            sigma_init=e.sigma_init,
            sigma_end=e.sigma_end,
            annealing_frames=e.annealing_frames,
            warmup_frames=e.warmup_frames,
        )
    return Algorithm(policy, exploration, loss, updater)
