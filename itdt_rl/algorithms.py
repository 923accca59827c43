"""Algorithms as compositions: an objective, an updater and an exploration schedule.

SU-HATD3, HADDPG, MATD3 and MADDPG differ only in the two parts that the paper compares
(critic count with smoothing, and sequential or simultaneous actor updates); each is a
yaml in ``conf/algo/`` choosing an ``objective`` and an ``updater``. A new algorithm is a
new yaml over the same parts.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.modules.builders import ModelConfig, build_critics, build_joint_policy
from itdt_rl.modules.policy import ExplorationPolicy, JointPolicy
from itdt_rl.objectives import LOSSES, MultiGroupActorCriticLoss
from itdt_rl.updaters import UPDATERS, ActorCriticUpdater
from itdt_rl.utils.config import from_mapping, to_container


#: What the critics regress on: the shared reward, or each UAV's share of it.
REWARD_KEYS = {"shared": "reward", "per_uav": ("uav", "reward_share")}


def _check(config, section: str, *, positive_int=(), positive=(), non_negative=(), unit=()):
    """Raises a ValueError naming ``section.key`` and the value of the first bad field."""
    for name in positive_int:
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise ValueError(f"{section}.{name} must be a positive integer, got {value!r}")
    for names, ok, what in ((positive, lambda v: v > 0, "positive"),
                            (non_negative, lambda v: v >= 0, "non-negative"),
                            (unit, lambda v: 0 <= v <= 1, "in [0, 1]")):
        for name in names:
            value = getattr(config, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                math.isfinite(value) and ok(value)
            ):
                raise ValueError(f"{section}.{name} must be {what}, got {value!r}")


@dataclass
class ObjectiveConfig:
    """The loss (``conf/algo/objective/{td3,ddpg}.yaml``).

    Args:
        kind: ``"td3"`` or ``"ddpg"``.
        num_critics: critics (TD3: 2, DDPG: 1).
        policy_noise: target smoothing noise std (TD3: 0.2; DDPG: 0).
        noise_clip: target smoothing noise clip (TD3: 0.5).
        gamma: discount factor (the paper's 0.99).
        reward_scale: constant factor on the reward.
        reward: what the critics learn: ``"per_uav"`` (each UAV's value head on that
            UAV's share of the reward; needs ``model.critic=pooled``) or ``"shared"`` (the
            one shared reward).

    Examples:
        >>> ObjectiveConfig(kind="ddpg", num_critics=1, policy_noise=0.0).num_critics
        1
    """

    kind: str = "td3"
    num_critics: int = 2
    policy_noise: float = 0.2
    noise_clip: float = 0.5
    gamma: float = 0.99
    reward_scale: float = 0.01
    reward: str = "per_uav"

    def __post_init__(self) -> None:
        if self.kind not in LOSSES:
            raise ValueError(f"algo.objective.kind must be one of {sorted(LOSSES)}, got {self.kind!r}")
        if self.reward not in REWARD_KEYS:
            raise ValueError(
                f"algo.objective.reward must be one of {sorted(REWARD_KEYS)}, got {self.reward!r}"
            )
        _check(self, "algo.objective", positive_int=("num_critics",), positive=("reward_scale",),
               non_negative=("policy_noise", "noise_clip"), unit=("gamma",))


@dataclass
class UpdaterConfig:
    """The update schedule (``conf/algo/updater/{sequential,simultaneous}.yaml``).

    Args:
        kind: ``"sequential"`` or ``"simultaneous"``.
        unit: ``"group"`` or ``"agent"``.
        order: group order of a round.
        shuffle: shuffle the units at every round.
        teammates: ``"policy"`` or ``"buffer"``.
        policy_delay: actor round every this many critic updates.
        tau: soft target update rate (the paper's 0.005).
        actor_lr: actors' Adam learning rate.
        critic_lr: critics' Adam learning rate.
        max_grad_norm: gradient norm clip (``None``: none).

    Examples:
        >>> UpdaterConfig(kind="simultaneous", teammates="buffer").policy_delay
        2
        >>> UpdaterConfig(unit="team")
        Traceback (most recent call last):
        ...
        ValueError: algo.updater.unit must be 'group' or 'agent', got 'team'
    """

    kind: str = "sequential"
    unit: str = "group"
    order: list[str] = field(default_factory=lambda: ["sensor", "uav"])
    shuffle: bool = False
    teammates: str = "policy"
    policy_delay: int = 2
    tau: float = 0.005
    actor_lr: float = 1e-4
    critic_lr: float = 1e-3
    max_grad_norm: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in UPDATERS:
            raise ValueError(
                f"algo.updater.kind must be one of {sorted(UPDATERS)}, got {self.kind!r}"
            )
        if self.unit not in ("group", "agent"):
            raise ValueError(f"algo.updater.unit must be 'group' or 'agent', got {self.unit!r}")
        if self.teammates not in ("policy", "buffer"):
            raise ValueError(
                f"algo.updater.teammates must be 'policy' or 'buffer', got {self.teammates!r}"
            )
        if not isinstance(self.shuffle, bool):  # "no" would be truthy: shuffled rounds
            raise ValueError(f"algo.updater.shuffle must be a boolean, got {self.shuffle!r}")
        self.order = list(self.order)
        if sorted(self.order) != ["sensor", "uav"]:
            raise ValueError(f"algo.updater.order must name sensor and uav once, got {self.order!r}")
        _check(self, "algo.updater", positive_int=("policy_delay",),
               positive=("actor_lr", "critic_lr"), unit=("tau",))
        if self.tau == 0:
            raise ValueError(f"algo.updater.tau must be in (0, 1], got {self.tau!r}")
        if self.max_grad_norm is not None:
            _check(self, "algo.updater", positive=("max_grad_norm",))


@dataclass
class ExplorationConfig:
    """Gaussian exploration with a linearly decaying scale, after uniform warm-up.

    Args:
        sigma_init: initial noise std.
        sigma_end: final noise std.
        annealing_frames: frames over which the std decays (after warm-up).
        warmup_frames: frames of uniform random actions before learning starts.

    Examples:
        >>> ExplorationConfig(warmup_frames=0).sigma_init
        0.3
    """

    sigma_init: float = 0.3
    sigma_end: float = 0.05
    annealing_frames: int = 500_000
    warmup_frames: int = 20_000

    def __post_init__(self) -> None:
        _check(self, "algo.exploration", positive_int=("annealing_frames",),
               non_negative=("sigma_init", "sigma_end", "warmup_frames"))
        if self.sigma_end > self.sigma_init:
            raise ValueError(
                f"algo.exploration.sigma_end must not exceed sigma_init, got {self.sigma_end!r} "
                f"> {self.sigma_init!r}"
            )


@dataclass
class AlgoConfig:
    """An algorithm: a name, an objective, an updater and an exploration schedule.

    Examples:
        >>> algo = AlgoConfig.from_mapping({"name": "x", "updater": {"kind": "simultaneous"}})
        >>> algo.objective.kind, algo.updater.kind
        ('td3', 'simultaneous')
        >>> AlgoConfig.from_mapping({"name": "x", "objective": {"kind": "ppo"}})
        Traceback (most recent call last):
        ...
        ValueError: algo.objective.kind must be one of ['ddpg', 'td3'], got 'ppo'
    """

    name: str = "su_hatd3"
    objective: ObjectiveConfig = field(default_factory=ObjectiveConfig)
    updater: UpdaterConfig = field(default_factory=UpdaterConfig)
    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> AlgoConfig:
        """Builds the config from a (Hydra) mapping; unknown keys are an error."""
        values = dict(to_container(mapping) or {})
        parts = {
            "objective": ObjectiveConfig,
            "updater": UpdaterConfig,
            "exploration": ExplorationConfig,
        }
        for key, part in parts.items():
            values[key] = from_mapping(part, values.get(key), f"algo.{key}")
        return from_mapping(cls, values, "algo")


@dataclass
class Algorithm:
    """The built parts of an algorithm, ready to train.

    Examples:
        >>> algo = build_algorithm(ITDTConfig(num_uavs=1, num_sensors=2),
        ...                        ModelConfig([8], [8]), AlgoConfig())
        >>> algo.exploration.policy is algo.policy is algo.loss.policy
        True
    """

    policy: JointPolicy
    exploration: ExplorationPolicy
    loss: MultiGroupActorCriticLoss
    updater: ActorCriticUpdater


def build_algorithm(env: ITDTConfig, model: ModelConfig, algo: AlgoConfig) -> Algorithm:
    """Builds policy, exploration, loss and updater from their configs.

    Examples:
        >>> algo = build_algorithm(ITDTConfig(num_uavs=2, num_sensors=3),
        ...                        ModelConfig([16], [16]), AlgoConfig())
        >>> type(algo.loss).__name__, type(algo.updater).__name__
        ('MultiGroupTD3Loss', 'SequentialUpdater')
    """
    o = algo.objective
    if o.reward == "per_uav" and model.critic != "pooled":
        raise ValueError(
            "algo.objective.reward=per_uav needs one value head per UAV (model.critic=pooled), "
            f"got model.critic={model.critic!r}; use algo.objective.reward=shared"
        )
    policy = build_joint_policy(env, model)
    loss = LOSSES[o.kind](
        policy,
        build_critics(env, model, o.num_critics),
        num_qvalue_nets=o.num_critics,
        policy_noise=o.policy_noise,
        noise_clip=o.noise_clip,
        gamma=o.gamma,
        reward_scale=o.reward_scale,
    )
    loss.set_keys(reward=REWARD_KEYS[o.reward])
    u = algo.updater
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
    )
    e = algo.exploration
    exploration = ExplorationPolicy(
        policy,
        sigma_init=e.sigma_init,
        sigma_end=e.sigma_end,
        annealing_frames=e.annealing_frames,
        warmup_frames=e.warmup_frames,
    )
    return Algorithm(policy, exploration, loss, updater)
