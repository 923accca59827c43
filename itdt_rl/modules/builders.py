"""Builds the joint policy and the critics of an ITDT environment from a network config."""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import torch
from omegaconf import OmegaConf
from tensordict.nn import TensorDictModuleBase
from torch import nn

from itdt_rl.config import TARGET, build_part, is_target, part_node, read_part
from itdt_rl.config import arguments as part_arguments
from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.observation import UAVObservation
from itdt_rl.modules.actors import (
    ACTIVATIONS,
    GUMBEL_TEMPERATURE,
    group_dims,
    make_group_actor,
    mlp_actor,
)
from itdt_rl.modules.coordinated_sensors import (
    attention_score_actor,
    sequential_score_actor,
    two_round_score_actor,
)
from itdt_rl.modules.critics import make_central_critic
from itdt_rl.modules.policy import JointPolicy
from itdt_rl.modules.pooled_critic import make_pooled_critic
from itdt_rl.modules.set_actors import per_sensor_step_actor, per_uav_score_actor
from itdt_rl.modules.values import make_local_values, make_pooled_value
from itdt_rl.utils.config import from_mapping

#: The library's networks by short name (the values of ``model.sensor_actor``,
#: ``model.uav_actor`` and ``model.critic``), the first of each its default, and how the
#: keys of :class:`ModelConfig` set each one's arguments: network -> short name ->
#: (factory, {factory argument: ModelConfig key}). A key sets the same hyperparameter
#: whatever the architecture (``sensor_actor_cells`` is the sensor actor's ``num_cells``,
#: per-UAV or flat); a key that the chosen factory does not take is unused.
NETWORKS: dict[str, dict[str, tuple[Callable, dict[str, str]]]] = {
    "sensor_actor": {
        # two_round first (the default): the per-UAV pair features, then a round of UAV
        # prices; the other sensor actors that coordinate (docs/learning.md, "Policy
        # classes that coordinate"): attention across the sensors, choices made sensor by
        # sensor; per_uav: each sensor on its own observation alone
        **{name: (factory, {"num_cells": "sensor_actor_cells", "activation": "activation",
                            "distance_prior": "distance_prior"})
           for name, factory in (("two_round", two_round_score_actor),
                                 ("attention", attention_score_actor),
                                 ("sequential", sequential_score_actor))},
        "per_uav": (per_uav_score_actor, {"num_cells": "sensor_actor_cells",
                                          "activation": "activation",
                                          "distance_prior": "distance_prior",
                                          "pair_chunks": "pair_chunks"}),
        "mlp": (mlp_actor, {"num_cells": "sensor_actor_cells", "activation": "activation",
                            "share_params": "share_params"}),
    },
    "uav_actor": {
        "per_sensor": (per_sensor_step_actor, {"num_cells": "actor_cells",
                                               "activation": "activation",
                                               "centroid_prior": "centroid_prior"}),
        "mlp": (mlp_actor, {"num_cells": "actor_cells", "activation": "activation",
                            "share_params": "share_params"}),
    },
    "critic": {
        "pooled": (make_pooled_critic, {"pair_cells": "pair_cells", "head_cells": "critic_cells",
                                        "activation": "activation",
                                        "temperature": "offloading_temperature"}),
        "mlp": (make_central_critic, {"num_cells": "critic_cells", "activation": "activation"}),
    },
}
#: The on-policy learners' value networks by short name (the values of
#: ``algo.objective.value``, :class:`~itdt_rl.objectives.ppo_arguments.ValueKeys`), with the keys of
#: :class:`ModelConfig` that set their arguments, as :data:`NETWORKS`.
VALUE_NETWORKS: dict[str, tuple[Callable, dict[str, str]]] = {
    "pooled": (make_pooled_value, {"pair_cells": "pair_cells", "head_cells": "critic_cells",
                                   "activation": "activation"}),
    "local": (make_local_values, {"num_cells": "critic_cells", "activation": "activation",
                                  "share_params": "share_params"}),
}
#: The arguments that the library passes to a network's factory positionally.
LEADING = {"sensor_actor": ("env_config", "group"), "uav_actor": ("env_config", "group"),
           "critic": ("env_config",)}


def network_path(factory: Callable) -> str:
    """The ``_target_`` of a library network's factory.

    Examples:
        >>> network_path(make_pooled_critic)
        'itdt_rl.modules.pooled_critic.make_pooled_critic'
    """
    return f"{factory.__module__}.{factory.__qualname__}"


def _network_node(network: str, name: str) -> type:
    factory = NETWORKS[network][name][0]
    return part_node(factory, network_path(factory), len(LEADING[network]))


def _default(key: str) -> Any:
    """The default of :class:`ModelConfig`'s ``key``: that of the argument it sets in the
    first library network that takes it (each network's default first), read from the
    config that hydra-zen generates from its factory's signature, the one place where it
    is written.

    Examples:
        >>> _default("sensor_actor_cells"), _default("share_params")
        ([32], True)
    """
    for network, parts in NETWORKS.items():
        for name, (_, keys) in parts.items():
            defaults = OmegaConf.to_container(OmegaConf.structured(_network_node(network, name)))
            for argument, model_key in keys.items():
                if model_key == key and defaults.get(argument) is not None:
                    return defaults[argument]
    raise KeyError(f"no library network takes model.{key}")


def _is_module_class(cls: type) -> bool:
    return issubclass(cls, nn.Module)


def _builds(network: str) -> Callable[[Any], bool]:
    if network == "critic":
        return lambda obj: isinstance(obj, TensorDictModuleBase) and (
            "state_action_value" in obj.out_keys)
    return lambda obj: isinstance(obj, nn.Module)


#: What each network's factory must build, for errors.
WHAT = {"sensor_actor": "an nn.Module", "uav_actor": "an nn.Module",
        "critic": "a TensorDictModule writing 'state_action_value'"}


@dataclass
class ModelConfig:
    """Network shapes of the actors and critics (``model``; its defaults are registered as
    ``model/default`` by :mod:`itdt_rl.registry`).

    Each network is a library part named by its short name (``sensor_actor``,
    ``uav_actor``, ``critic``: :data:`NETWORKS`), whose arguments the other keys set, or
    any part named by ``_target_``. Every default is read from the signature of a library
    network's factory: a key's value is written once, there.

    Args:
        actor_cells: hidden layer sizes of the UAV actors.
        critic_cells: hidden layer sizes of every critic (of its per-UAV value head, for
            the pooled critic).
        sensor_actor_cells: hidden layer sizes of the sensor actors (kept small: see
            :data:`~itdt_rl.modules.actors.ACTOR_CELLS`).
        sensor_actor: ``"two_round"`` (per-UAV scores, then a round in which each UAV
            publishes a price from the requests it receives and every sensor rescores,
            :func:`~itdt_rl.modules.coordinated_sensors.two_round_score_actor`), the other
            coordinating ``"attention"`` and ``"sequential"``, ``"per_uav"`` (one score head
            shared by all UAVs on the sensor's own observation,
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
    gumbel_temperature: float = GUMBEL_TEMPERATURE
    sensor_actor: str = next(iter(NETWORKS["sensor_actor"]))
    uav_actor: str = next(iter(NETWORKS["uav_actor"]))
    critic: str = next(iter(NETWORKS["critic"]))
    pair_cells: list[int] = field(default_factory=lambda: _default("pair_cells"))
    offloading_temperature: float = field(
        default_factory=lambda: _default("offloading_temperature"))
    distance_prior: float = field(default_factory=lambda: _default("distance_prior"))
    centroid_prior: float = field(default_factory=lambda: _default("centroid_prior"))
    pair_chunks: int = field(default_factory=lambda: _default("pair_chunks"))

    def __post_init__(self) -> None:
        for name, parts in NETWORKS.items():
            value = getattr(self, name)
            if is_target(value):
                setattr(self, name, read_part(value, f"model.{name}", LEADING[name],
                                              accepts=_is_module_class, what="an nn.Module"))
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

    def part(self, network: str) -> Any:
        """The config of ``network`` (``"sensor_actor"``, ``"uav_actor"`` or ``"critic"``):
        a ``_target_`` part as given, or the library part of its short name, with the
        arguments that this config's keys set (:data:`NETWORKS`).

        Examples:
            >>> part = ModelConfig(sensor_actor="mlp", sensor_actor_cells=[8]).part("sensor_actor")
            >>> from itdt_rl.config import arguments
            >>> part._target_, arguments(part)
            ('itdt_rl.modules.actors.mlp_actor', {'num_cells': [8], 'activation': 'relu', 'share_params': True})
        """
        value = getattr(self, network)
        if is_target(value):
            return value
        factory, keys = NETWORKS[network][value]
        arguments = {arg: getattr(self, key) for arg, key in keys.items()}
        return read_part({TARGET: network_path(factory), **arguments}, f"model.{network}",
                         LEADING[network])

    def with_arguments(self, network: str, **arguments: Any) -> ModelConfig:
        """This config with ``arguments`` of ``network``'s factory set beside those that
        its keys set: the same part, named by ``_target_`` (as
        ``model.sensor_actor._target_=...`` with its arguments would on the command
        line), so that a short-named network's own arguments (such as ``rounds``) can be
        set too.

        Examples:
            >>> model = ModelConfig(sensor_actor="two_round").with_arguments("sensor_actor",
            ...                                                               rounds=3)
            >>> model.sensor_actor.rounds, model.sensor_actor.num_cells
            (3, [32])
            >>> ModelConfig(sensor_actor="per_uav").with_arguments("sensor_actor", rounds=3)
            Traceback (most recent call last):
            ...
            ValueError: model.sensor_actor.rounds is not an argument of itdt_rl.modules.set_actors.per_uav_score_actor, got 3 (its arguments: ['num_cells', 'activation', 'distance_prior', 'pair_chunks'])
        """
        part = self.part(network)
        return ModelConfig(**{**asdict(self), network: {TARGET: part._target_,
                                                       **part_arguments(part), **arguments}})


def _built_body(config: Any, env_config: ITDTConfig, group: str) -> nn.Module:
    """An actor body, checked on a dummy batch: ``[1, n, obs] -> [1, n, action]``."""
    section = f"model.{group}_actor"
    body = build_part(config, section, env_config, group, check=_builds(section[6:]),
                      what=WHAT["sensor_actor"])
    n, obs, act = group_dims(env_config, group)
    with torch.no_grad():
        shape = tuple(body(torch.zeros(1, n, obs)).shape)
    if shape != (1, n, act):
        raise ValueError(f"model.{group}_actor._target_ must map [*B, {n}, {obs}] to "
                         f"[*B, {n}, {act}], got {list(shape)} from {config._target_!r}")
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
    return [build_part(part, "model.critic", env_config, check=_builds("critic"),
                       what=WHAT["critic"]) for _ in range(num_critics)]


def _is_value(obj: Any) -> bool:
    """A centralized value (writing ``"state_value"``) or one per group."""
    if isinstance(obj, Mapping):
        return sorted(obj) == ["sensor", "uav"] and all(
            isinstance(v, TensorDictModuleBase) for v in obj.values())
    return isinstance(obj, TensorDictModuleBase) and "state_value" in obj.out_keys


def build_value(env_config: ITDTConfig, model: ModelConfig | None, value: Any = "pooled") -> Any:
    """The value network(s) of an on-policy learner: ``value`` is a short name of
    :data:`VALUE_NETWORKS` (its sizes from ``model``'s keys) or a part named by
    ``_target_`` (``factory(env_config, **args)``), read as ``algo.objective.value``.

    Examples:
        >>> config = ITDTConfig(num_uavs=2, num_sensors=3)
        >>> type(build_value(config, ModelConfig(critic_cells=[8]))).__name__
        'TensorDictModule'
        >>> sorted(build_value(config, ModelConfig(critic_cells=[8]), "local"))
        ['sensor', 'uav']
        >>> build_value(config, None, "mlp")
        Traceback (most recent call last):
        ...
        ValueError: algo.objective.value must be one of ['pooled', 'local'] or a _target_ part, got 'mlp'
    """
    model = model or ModelConfig()
    section = "algo.objective.value"
    if is_target(value):
        part = value if not isinstance(value, Mapping) else read_part(value, section, ("env_config",))
    elif isinstance(value, str) and value in VALUE_NETWORKS:
        factory, keys = VALUE_NETWORKS[value]
        part = read_part({TARGET: network_path(factory),
                          **{arg: getattr(model, key) for arg, key in keys.items()}},
                         section, ("env_config",))
    else:
        raise ValueError(f"{section} must be one of {list(VALUE_NETWORKS)} or a _target_ part, "
                         f"got {value!r}")
    return build_part(part, section, env_config, check=_is_value,
                      what="a TensorDictModule writing 'state_value', or one per group")
