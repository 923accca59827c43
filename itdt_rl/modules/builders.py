"""Builds the joint policy and the critics of an ITDT environment from a network config."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import nn

from itdt_rl.config import (
    PARTS,
    TargetConfig,
    build_part,
    is_target,
    signature_defaults,
    target_config,
)
from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.observation import UAVObservation
from itdt_rl.modules.actors import ACTIVATIONS, make_group_actor
from itdt_rl.modules.critics import make_twin_critics
from itdt_rl.modules.entities import SENSOR_OWN, UAV_OWN
from itdt_rl.modules.policy import JointPolicy
from itdt_rl.modules.pooled_critic import PooledCritic, make_pooled_critic
from itdt_rl.modules.set_actors import PerSensorStepActor, PerUAVScoreActor
from itdt_rl.utils.config import from_mapping

#: The architectures each network may take: the paper's flat MLP, or a structured one.
SENSOR_ACTORS = ("per_uav", "mlp")
UAV_ACTORS = ("per_sensor", "mlp")
CRITICS = ("pooled", "mlp")


def _pooled(name: str) -> Any:
    """A default of the pooled critic, read from its signature (its one source)."""
    return signature_defaults(PooledCritic, 2)[name]


@dataclass
class ModelConfig:
    """Network shapes of the actors and critics (``model``; its defaults are registered as
    ``model/default`` by :mod:`itdt_rl.config.store`).

    Args:
        actor_cells: hidden layer sizes of the UAV actors.
        critic_cells: hidden layer sizes of every critic (of its per-UAV value head, for
            the pooled critic).
        sensor_actor_cells: hidden layer sizes of the sensor actors. A sensor actor runs
            once per sensor (R x batch rows), so it is kept small: at R=40 a 256-wide
            sensor actor costs more than the critics.
        sensor_actor: ``"per_uav"`` (one score head shared by all UAVs,
            :class:`~itdt_rl.modules.set_actors.PerUAVScoreActor`) or ``"mlp"`` (the
            paper's flat MLP over the observation).
        uav_actor: ``"per_sensor"`` (one step head shared by all sensor slots, over the
            UAV's pooled load, :class:`~itdt_rl.modules.set_actors.PerSensorStepActor`)
            or ``"mlp"`` (flat).
        critic: ``"pooled"`` (sensor-UAV pairs pooled per UAV, one value per UAV,
            :class:`~itdt_rl.modules.pooled_critic.PooledCritic`) or ``"mlp"`` (the
            paper's flat MLP over the 2,825-long joint vector at N=5, R=40).

            Each of ``sensor_actor``, ``uav_actor`` and ``critic`` may instead name any
            class or factory by ``_target_`` with its arguments (see
            :mod:`itdt_rl.config.parts`): an actor body ``factory(env_config, group,
            **args)`` mapping ``[*B, n_agents, obs]`` to ``[*B, n_agents, action]`` (the
            group's head is added), a critic ``factory(env_config, **args)`` returning a
            TensorDictModule that writes ``"state_action_value"`` (``[*B, 1]``, or one
            value per head).
        pair_cells: hidden sizes of the pooled critic's pair encoder.
        offloading_temperature: the softmax temperature through which the pooled
            critic passes gradient to the sensors' scores.
        distance_prior: the initial weight of ``-d_n,r`` in the per-UAV scores of the
            sensor actor (learnable; 0: none), so that a new policy offloads to the
            nearest UAV, spreads the load over the UAVs, and learns from there (see
            :class:`~itdt_rl.modules.set_actors.PerUAVScoreActor`).
        centroid_prior: the initial weight of the direction toward the centroid of a
            UAV's own sensors in the flight of the UAV actor (learnable; 0: none; see
            :class:`~itdt_rl.modules.set_actors.PerSensorStepActor`).
        activation: hidden activation (``relu``, ``tanh``, ``elu``).
        share_params: one actor per group (True) or one per agent (False).
        offloading_head: ``"tanh"`` scores, or ``"gumbel"`` (straight-through
            Gumbel-softmax one-hot choice) for the sensor actors.
        gumbel_temperature: temperature of the Gumbel head.

    Examples:
        >>> ModelConfig(actor_cells=[64]).critic_cells
        [64, 64]
        >>> ModelConfig(offloading_head="softmax")
        Traceback (most recent call last):
        ...
        ValueError: model.offloading_head must be 'tanh' or 'gumbel', got 'softmax'
    """

    actor_cells: list[int] = field(default_factory=lambda: [64])
    critic_cells: list[int] = field(default_factory=lambda: _pooled("head_cells"))
    sensor_actor_cells: list[int] = field(default_factory=lambda: [32])
    activation: str = "relu"
    share_params: bool = True
    offloading_head: str = "gumbel"
    gumbel_temperature: float = 1.0
    sensor_actor: str = "per_uav"
    uav_actor: str = "per_sensor"
    critic: str = "pooled"
    pair_cells: list[int] = field(default_factory=lambda: _pooled("pair_cells"))
    offloading_temperature: float = field(default_factory=lambda: _pooled("temperature"))
    distance_prior: float = 20.0
    centroid_prior: float = 5.0

    def __post_init__(self) -> None:
        for name, choices in (("sensor_actor", SENSOR_ACTORS), ("uav_actor", UAV_ACTORS),
                              ("critic", CRITICS)):
            value = getattr(self, name)
            if is_target(value):
                kind = PARTS["critic" if name == "critic" else "actor"]
                setattr(self, name, target_config(value, f"model.{name}", kind))
            elif value not in choices:
                raise ValueError(
                    f"model.{name} must be one of {list(choices)}, got {getattr(self, name)!r}"
                )
        for name in ("actor_cells", "critic_cells", "sensor_actor_cells", "pair_cells"):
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
        for name in ("distance_prior", "centroid_prior"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
                raise ValueError(f"model.{name} must be non-negative, got {value!r}")
        for name in ("gumbel_temperature", "offloading_temperature"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise ValueError(f"model.{name} must be positive, got {value!r}")
        if not isinstance(self.share_params, bool):  # "no" would be truthy: shared nets
            raise ValueError(f"model.share_params must be a boolean, got {self.share_params!r}")
        if not self.share_params and (self.sensor_actor != "mlp" or self.uav_actor != "mlp"):
            raise ValueError(
                "model.share_params=false (one network per agent) needs the flat actors "
                f"(model.sensor_actor=mlp, model.uav_actor=mlp), got {self.sensor_actor!r}, "
                f"{self.uav_actor!r}: a structured actor is one network shared by design"
            )

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> ModelConfig:
        """Builds the config from a (Hydra) mapping; unknown keys are an error."""
        return from_mapping(cls, mapping, "model")


def _target_body(config: TargetConfig, env_config: ITDTConfig, group: str) -> nn.Module:
    """A user's actor body, checked on a dummy batch: ``[1, n, obs] -> [1, n, action]``."""
    body = build_part(config, env_config, group)
    n, obs, act = (
        (env_config.num_sensors, env_config.sensor_obs_dim, env_config.sensor_action_dim)
        if group == "sensor"
        else (env_config.num_uavs, env_config.uav_obs_dim, env_config.uav_action_dim)
    )
    with torch.no_grad():
        shape = tuple(body(torch.zeros(1, n, obs)).shape)
    if shape != (1, n, act):
        raise ValueError(f"model.{group}_actor._target_ must map [*B, {n}, {obs}] to "
                         f"[*B, {n}, {act}], got {list(shape)} from {config.target!r}")
    return body


def build_joint_policy(env_config: ITDTConfig, model: ModelConfig | None = None) -> JointPolicy:
    """The joint policy of both groups for ``env_config``.

    Examples:
        >>> policy = build_joint_policy(ITDTConfig(num_uavs=2, num_sensors=3))
        >>> type(policy.sensor_actor.module.head).__name__  # the default offloading head
        'StraightThroughGumbelHead'
    """
    model = model or ModelConfig()
    common = dict(share_params=model.share_params, activation=model.activation)
    activation = ACTIVATIONS[model.activation]
    n, r = env_config.num_uavs, env_config.num_sensors
    sensor_body = uav_body = None
    if isinstance(model.sensor_actor, TargetConfig):
        sensor_body = _target_body(model.sensor_actor, env_config, "sensor")
    elif model.sensor_actor == "per_uav":
        uav_features = (env_config.sensor_obs_dim - SENSOR_OWN) // n
        sensor_body = PerUAVScoreActor(n, uav_features, model.sensor_actor_cells, activation,
                                       distance_prior=model.distance_prior)
    if isinstance(model.uav_actor, TargetConfig):
        uav_body = _target_body(model.uav_actor, env_config, "uav")
    elif model.uav_actor == "per_sensor":
        sensor_features = (env_config.uav_obs_dim - UAV_OWN) // r
        uav_body = PerSensorStepActor(r, n, sensor_features, model.actor_cells, activation,
                                      centroid_prior=model.centroid_prior)
    sensor = make_group_actor(
        "sensor",
        n_agents=r,
        observation_dim=env_config.sensor_obs_dim,
        action_dim=env_config.sensor_action_dim,
        num_cells=model.sensor_actor_cells,
        head=model.offloading_head,
        gumbel_temperature=model.gumbel_temperature,
        body=sensor_body,
        **common,
    )
    uav = make_group_actor(
        "uav",
        n_agents=n,
        observation_dim=env_config.uav_obs_dim,
        action_dim=env_config.uav_action_dim,
        num_cells=model.actor_cells,
        body=uav_body,
        **common,
    )
    return JointPolicy(sensor, uav, UAVObservation(env_config))


def build_critics(env_config: ITDTConfig, model: ModelConfig | None, num_critics: int) -> list[nn.Module]:
    """``num_critics`` centralized critics for ``env_config``, independently initialized
    (a ``_target_`` critic's factory is called once for each).

    Examples:
        >>> len(build_critics(ITDTConfig(num_uavs=2, num_sensors=3), ModelConfig([8], [8]), 2))
        2
    """
    model = model or ModelConfig()
    if isinstance(num_critics, bool) or not isinstance(num_critics, int) or num_critics < 1:
        raise ValueError(f"num_critics must be a positive integer, got {num_critics!r}")
    if isinstance(model.critic, TargetConfig):
        return [build_part(model.critic, env_config) for _ in range(num_critics)]
    if model.critic == "mlp":
        return make_twin_critics(
            env_config, num_critics, num_cells=model.critic_cells, activation=model.activation
        )
    return [
        make_pooled_critic(
            env_config, pair_cells=model.pair_cells, head_cells=model.critic_cells,
            activation_class=ACTIVATIONS[model.activation],
            temperature=model.offloading_temperature,
        )
        for _ in range(num_critics)
    ]
