"""The configs of the library's own parts of an algorithm (``conf/algo/*/``).

:mod:`itdt_rl.algorithms` reads them (or a ``_target_`` part in their place) and builds
the parts; they are re-exported there.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from itdt_rl.objectives import LOSSES
from itdt_rl.updaters import UPDATERS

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
class SACObjectiveConfig:
    """The soft actor-critic loss (``conf/algo/objective/sac.yaml``), HASAC's and MASAC's.

    Args:
        kind: ``"sac"``.
        num_critics: critics (twin: 2); the target takes their minimum.
        gamma: discount factor.
        reward_scale: constant factor on the reward.
        reward: ``"per_uav"`` (needs ``model.critic=pooled``) or ``"shared"``.
        alpha_init: every group's initial entropy temperature.
        alpha_lr: the temperatures' Adam learning rate.
        sensor_entropy_fraction: the sensors' target entropy, as a fraction of log N
            per sensor.
        uav_entropy_per_dim: the UAVs' target entropy per action dimension (-1: minus
            the dimension of the action, SAC's default).
        gumbel_temperature: the softmax temperature of the sensors' straight-through
            Gumbel-softmax gradient.
        log_std_init: the initial log-std of the UAVs' Gaussian (before the tanh).

    Examples:
        >>> SACObjectiveConfig().num_critics
        2
        >>> SACObjectiveConfig(alpha_init=0.0)
        Traceback (most recent call last):
        ...
        ValueError: algo.objective.alpha_init must be positive, got 0.0
    """

    kind: str = "sac"
    num_critics: int = 2
    gamma: float = 0.99
    reward_scale: float = 0.01
    reward: str = "per_uav"
    alpha_init: float = 0.02
    alpha_lr: float = 3e-4
    sensor_entropy_fraction: float = 0.5
    uav_entropy_per_dim: float = -1.0
    gumbel_temperature: float = 1.0
    log_std_init: float = -0.5

    def __post_init__(self) -> None:
        if self.kind != "sac":
            raise ValueError(f"algo.objective.kind must be 'sac' here, got {self.kind!r}")
        if self.reward not in REWARD_KEYS:
            raise ValueError(
                f"algo.objective.reward must be one of {sorted(REWARD_KEYS)}, got {self.reward!r}"
            )
        _check(self, "algo.objective", positive_int=("num_critics",),
               positive=("reward_scale", "alpha_init", "alpha_lr", "gumbel_temperature"),
               unit=("gamma", "sensor_entropy_fraction"))
        for name in ("uav_entropy_per_dim", "log_std_init"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"algo.objective.{name} must be a finite number, got {value!r}")


#: The library's objectives by ``algo.objective.kind``.
OBJECTIVES = {"td3": ObjectiveConfig, "ddpg": ObjectiveConfig, "sac": SACObjectiveConfig}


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
        sensor_actor_lr: the sensor actors' own learning rate (``None``: ``actor_lr``);
            3x the actors' rate by default: the offloading must move away from the
            distance prior faster than the flight and steps change.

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
    sensor_actor_lr: float | None = 3e-4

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
        if isinstance(self.order, str):  # list("sideways") would be its letters
            raise ValueError(  # noqa: TRY004 (a config error)
                f"algo.updater.order must be a list of the groups, e.g. [sensor, uav], got "
                f"{self.order!r}"
            )
        self.order = list(self.order)
        if sorted(self.order) != ["sensor", "uav"]:
            raise ValueError(f"algo.updater.order must name sensor and uav once, got {self.order!r}")
        _check(self, "algo.updater", positive_int=("policy_delay",),
               positive=("actor_lr", "critic_lr"), unit=("tau",))
        if self.tau == 0:
            raise ValueError(f"algo.updater.tau must be in (0, 1], got {self.tau!r}")
        if self.max_grad_norm is not None:
            _check(self, "algo.updater", positive=("max_grad_norm",))
        if self.sensor_actor_lr is not None:
            _check(self, "algo.updater", positive=("sensor_actor_lr",))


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
