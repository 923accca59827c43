"""Builds the joint policy and the critics of an ITDT environment from a network config."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from torch import nn

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.observation import UAVObservation
from itdt_rl.modules.actors import ACTIVATIONS, make_group_actor
from itdt_rl.modules.critics import make_twin_critics
from itdt_rl.modules.policy import JointPolicy
from itdt_rl.utils.config import from_mapping


@dataclass
class ModelConfig:
    """Network shapes of the actors and critics (``conf/model/default.yaml``).

    Args:
        actor_cells: hidden layer sizes of the UAV actors.
        critic_cells: hidden layer sizes of every critic.
        sensor_actor_cells: hidden layer sizes of the sensor actors. A sensor actor runs
            once per sensor (R x batch rows), so it is kept small: at R=40 a 256-wide
            sensor actor costs more than the critics.
        activation: hidden activation (``relu``, ``tanh``, ``elu``).
        share_params: one actor per group (True) or one per agent (False).
        offloading_head: ``"tanh"`` scores, or ``"gumbel"`` (straight-through
            Gumbel-softmax one-hot choice) for the sensor actors.
        gumbel_temperature: temperature of the Gumbel head.

    Examples:
        >>> ModelConfig(actor_cells=[64]).critic_cells
        [256, 256]
        >>> ModelConfig(offloading_head="softmax")
        Traceback (most recent call last):
        ...
        ValueError: model.offloading_head must be 'tanh' or 'gumbel', got 'softmax'
    """

    actor_cells: list[int] = field(default_factory=lambda: [256, 256])
    critic_cells: list[int] = field(default_factory=lambda: [256, 256])
    sensor_actor_cells: list[int] = field(default_factory=lambda: [64, 64])
    activation: str = "relu"
    share_params: bool = True
    offloading_head: str = "tanh"
    gumbel_temperature: float = 1.0

    def __post_init__(self) -> None:
        for name in ("actor_cells", "critic_cells", "sensor_actor_cells"):
            cells = list(getattr(self, name))
            if not cells or any(not isinstance(c, int) or c <= 0 for c in cells):
                raise ValueError(f"model.{name} must be positive integers, got {cells!r}")
            setattr(self, name, cells)
        if self.activation not in ACTIVATIONS:
            raise ValueError(
                f"model.activation must be one of {sorted(ACTIVATIONS)}, got {self.activation!r}"
            )
        if self.offloading_head not in ("tanh", "gumbel"):
            raise ValueError(
                f"model.offloading_head must be 'tanh' or 'gumbel', got {self.offloading_head!r}"
            )
        if not self.gumbel_temperature > 0:
            raise ValueError(
                f"model.gumbel_temperature must be positive, got {self.gumbel_temperature!r}"
            )
        if not isinstance(self.share_params, bool):  # "no" would be truthy: shared nets
            raise ValueError(f"model.share_params must be a boolean, got {self.share_params!r}")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> ModelConfig:
        """Builds the config from a (Hydra) mapping; unknown keys are an error."""
        return from_mapping(cls, mapping, "model")


def build_joint_policy(env_config: ITDTConfig, model: ModelConfig | None = None) -> JointPolicy:
    """The joint policy of both groups for ``env_config``.

    Examples:
        >>> policy = build_joint_policy(ITDTConfig(num_uavs=2, num_sensors=3))
        >>> type(policy.sensor_actor.module[1]).__name__
        'Tanh'
    """
    model = model or ModelConfig()
    common = dict(share_params=model.share_params, activation=model.activation)
    sensor = make_group_actor(
        "sensor",
        n_agents=env_config.num_sensors,
        observation_dim=env_config.sensor_obs_dim,
        action_dim=env_config.sensor_action_dim,
        num_cells=model.sensor_actor_cells,
        head=model.offloading_head,
        gumbel_temperature=model.gumbel_temperature,
        **common,
    )
    uav = make_group_actor(
        "uav",
        n_agents=env_config.num_uavs,
        observation_dim=env_config.uav_obs_dim,
        action_dim=env_config.uav_action_dim,
        num_cells=model.actor_cells,
        **common,
    )
    return JointPolicy(sensor, uav, UAVObservation(env_config))


def build_critics(env_config: ITDTConfig, model: ModelConfig | None, num_critics: int) -> list[nn.Module]:
    """``num_critics`` centralized critics for ``env_config``.

    Examples:
        >>> len(build_critics(ITDTConfig(num_uavs=2, num_sensors=3), ModelConfig([8], [8]), 2))
        2
    """
    model = model or ModelConfig()
    return make_twin_critics(
        env_config, num_critics, num_cells=model.critic_cells, activation=model.activation
    )
