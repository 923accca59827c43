"""Builds the joint policy and the critics of an ITDT environment from a network config."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import nn

from itdt_rl.config import (
    ALIASES,
    DEFAULT_ALIAS,
    PARTS,
    TARGET,
    TargetConfig,
    build_part,
    is_target,
    locate,
    signature_defaults,
    target_config,
)
from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.observation import UAVObservation
from itdt_rl.modules.actors import ACTIVATIONS, group_dims, make_group_actor
from itdt_rl.modules.policy import JointPolicy
from itdt_rl.utils.config import from_mapping

#: How the keys of :class:`ModelConfig` set the arguments of each library network's
#: factory (its ``_target_``, :data:`~itdt_rl.config.parts.ALIASES`): network -> short
#: name -> {factory argument: ModelConfig key}. A key sets the same hyperparameter
#: whatever the architecture (``sensor_actor_cells`` is the sensor actor's ``num_cells``,
#: per-UAV or flat); a key that the chosen factory does not take is unused.
MODEL_KEYS: dict[str, dict[str, dict[str, str]]] = {
    "sensor_actor": {
        "per_uav": {"num_cells": "sensor_actor_cells", "activation": "activation",
                    "distance_prior": "distance_prior", "pair_chunks": "pair_chunks"},
        "mlp": {"num_cells": "sensor_actor_cells", "activation": "activation",
                "share_params": "share_params"},
    },
    "uav_actor": {
        "per_sensor": {"num_cells": "actor_cells", "activation": "activation",
                       "centroid_prior": "centroid_prior"},
        "mlp": {"num_cells": "actor_cells", "activation": "activation",
                "share_params": "share_params"},
    },
    "critic": {
        "pooled": {"pair_cells": "pair_cells", "head_cells": "critic_cells",
                   "activation": "activation", "temperature": "offloading_temperature"},
        "mlp": {"num_cells": "critic_cells", "activation": "activation"},
    },
}


def _kind(network: str):
    return PARTS["critic" if network == "critic" else "actor"]


def _default(key: str) -> Any:
    """The default of :class:`ModelConfig`'s ``key``: that of the argument it sets in the
    first library factory that gives it one (each network's default part first), the one
    place where it is written.

    Examples:
        >>> _default("sensor_actor_cells"), _default("share_params")
        ([32], True)
    """
    for network, parts in MODEL_KEYS.items():
        section = f"model.{network}"
        for alias in sorted(parts, key=lambda a: a != DEFAULT_ALIAS[section]):
            factory = locate(ALIASES[section][alias], section)
            defaults = signature_defaults(factory, len(_kind(network).leading))
            for argument, name in parts[alias].items():
                if name == key and defaults.get(argument) is not None:
                    return defaults[argument]
    raise KeyError(f"no library network takes model.{key}")


@dataclass
class ModelConfig:
    """Network shapes of the actors and critics (``model``; its defaults are registered as
    ``model/default`` by :mod:`itdt_rl.config.store`).

    Each network is a library part named by its short name (``sensor_actor``,
    ``uav_actor``, ``critic``; an alias of its factory's ``_target_``), whose arguments the
    other keys set (:data:`MODEL_KEYS`), or any part named by ``_target_``. Every default
    is read from the signature of a library network's factory: a key's value is written
    once, there.

    Args:
        actor_cells: hidden layer sizes of the UAV actors.
        critic_cells: hidden layer sizes of every critic (of its per-UAV value head, for
            the pooled critic).
        sensor_actor_cells: hidden layer sizes of the sensor actors (kept small: see
            :data:`~itdt_rl.modules.actors.ACTOR_CELLS`).
        sensor_actor: ``"per_uav"`` (one score head shared by all UAVs,
            :func:`~itdt_rl.modules.set_actors.per_uav_score_actor`) or ``"mlp"`` (the
            paper's flat MLP over the observation, :func:`~itdt_rl.modules.actors.mlp_actor`).
        uav_actor: ``"per_sensor"`` (one step head shared by all sensor slots, over the
            UAV's pooled load, :func:`~itdt_rl.modules.set_actors.per_sensor_step_actor`)
            or ``"mlp"`` (flat).
        critic: ``"pooled"`` (sensor-UAV pairs pooled per UAV, one value per UAV,
            :func:`~itdt_rl.modules.pooled_critic.make_pooled_critic`) or ``"mlp"`` (the
            paper's flat MLP over the 2,825-long joint vector at N=5, R=40,
            :func:`~itdt_rl.modules.critics.make_central_critic`).

            Each of ``sensor_actor``, ``uav_actor`` and ``critic`` may instead name any
            class or factory by ``_target_`` with its arguments (see
            :mod:`itdt_rl.config.parts`; the keys of this config do not reach it): an
            actor body ``factory(env_config, group, **args)`` mapping ``[*B, n_agents,
            obs]`` to ``[*B, n_agents, action]`` (the group's head is added), a critic
            ``factory(env_config, **args)`` returning a TensorDictModule that writes
            ``"state_action_value"`` (``[*B, 1]``, or one value per head).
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
        pair_chunks: the structured sensor actor computes its ``[*, R, N, cells]`` pair
            path on this many slices of the batch, each recomputed in the backward pass
            (:func:`~itdt_rl.modules.chunked.chunked`): a cost setting, the same scores
            and gradients; 1: in one piece.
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

    actor_cells: list[int] = field(default_factory=lambda: _default("actor_cells"))
    critic_cells: list[int] = field(default_factory=lambda: _default("critic_cells"))
    sensor_actor_cells: list[int] = field(default_factory=lambda: _default("sensor_actor_cells"))
    activation: str = field(default_factory=lambda: _default("activation"))
    share_params: bool = field(default_factory=lambda: _default("share_params"))
    offloading_head: str = "gumbel"
    gumbel_temperature: float = 1.0
    sensor_actor: str = DEFAULT_ALIAS["model.sensor_actor"]
    uav_actor: str = DEFAULT_ALIAS["model.uav_actor"]
    critic: str = DEFAULT_ALIAS["model.critic"]
    pair_cells: list[int] = field(default_factory=lambda: _default("pair_cells"))
    offloading_temperature: float = field(
        default_factory=lambda: _default("offloading_temperature"))
    distance_prior: float = field(default_factory=lambda: _default("distance_prior"))
    centroid_prior: float = field(default_factory=lambda: _default("centroid_prior"))
    pair_chunks: int = field(default_factory=lambda: _default("pair_chunks"))

    def __post_init__(self) -> None:
        for name, parts in MODEL_KEYS.items():
            value = getattr(self, name)
            if is_target(value):
                setattr(self, name, target_config(value, f"model.{name}", _kind(name)))
            elif value not in parts:
                raise ValueError(f"model.{name} must be one of {list(parts)}, got {value!r}")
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
        if isinstance(self.pair_chunks, bool) or not isinstance(self.pair_chunks, int) or (
                self.pair_chunks < 1):
            raise ValueError(f"model.pair_chunks must be a positive integer, got {self.pair_chunks!r}")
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

    def part(self, network: str) -> TargetConfig:
        """The config of ``network`` (``"sensor_actor"``, ``"uav_actor"`` or ``"critic"``):
        a ``_target_`` part as given, or the library part that its short name aliases,
        with the arguments that this config's keys set (:data:`MODEL_KEYS`).

        Examples:
            >>> part = ModelConfig(sensor_actor="mlp", sensor_actor_cells=[8]).part("sensor_actor")
            >>> part.target, part.arguments()
            ('itdt_rl.modules.actors.mlp_actor', {'num_cells': [8], 'activation': 'relu', 'share_params': True})
        """
        value = getattr(self, network)
        if isinstance(value, TargetConfig):
            return value
        section = f"model.{network}"
        arguments = {arg: getattr(self, key) for arg, key in MODEL_KEYS[network][value].items()}
        return target_config({TARGET: ALIASES[section][value], **arguments}, section,
                             _kind(network))


def _built_body(config: TargetConfig, env_config: ITDTConfig, group: str) -> nn.Module:
    """An actor body, checked on a dummy batch: ``[1, n, obs] -> [1, n, action]``."""
    body = build_part(config, env_config, group)
    n, obs, act = group_dims(env_config, group)
    with torch.no_grad():
        shape = tuple(body(torch.zeros(1, n, obs)).shape)
    if shape != (1, n, act):
        raise ValueError(f"model.{group}_actor._target_ must map [*B, {n}, {obs}] to "
                         f"[*B, {n}, {act}], got {list(shape)} from {config.target!r}")
    return body


def build_joint_policy(env_config: ITDTConfig, model: ModelConfig | None = None) -> JointPolicy:
    """The joint policy of both groups for ``env_config``: each group's body
    (:meth:`ModelConfig.part`), the sensors' first, then its head (the offloading head
    for the sensors, tanh for the UAVs unless the body bounds its actions itself).

    Examples:
        >>> policy = build_joint_policy(ITDTConfig(num_uavs=2, num_sensors=3))
        >>> type(policy.sensor_actor.module.head).__name__  # the default offloading head
        'StraightThroughGumbelHead'
    """
    model = model or ModelConfig()
    heads = {"sensor": model.offloading_head, "uav": "tanh"}
    actors = []
    for group in ("sensor", "uav"):
        n_agents, observation_dim, action_dim = group_dims(env_config, group)
        body = _built_body(model.part(f"{group}_actor"), env_config, group)
        actors.append(make_group_actor(
            group, n_agents=n_agents, observation_dim=observation_dim, action_dim=action_dim,
            head=heads[group], gumbel_temperature=model.gumbel_temperature, body=body))
    return JointPolicy(*actors, UAVObservation(env_config))


def build_critics(env_config: ITDTConfig, model: ModelConfig | None, num_critics: int) -> list[nn.Module]:
    """``num_critics`` centralized critics for ``env_config``, independently initialized
    (the factory of ``model.critic`` is called once for each).

    Examples:
        >>> len(build_critics(ITDTConfig(num_uavs=2, num_sensors=3), ModelConfig([8], [8]), 2))
        2
    """
    model = model or ModelConfig()
    if isinstance(num_critics, bool) or not isinstance(num_critics, int) or num_critics < 1:
        raise ValueError(f"num_critics must be a positive integer, got {num_critics!r}")
    part = model.part("critic")
    return [build_part(part, env_config) for _ in range(num_critics)]
