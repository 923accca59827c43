"""Parts named in config by Hydra's ``_target_`` (or a short alias): the library's or a user's.

Every part of an algorithm (the objective, the critics, the actors, the updater, the
exploration and the replay buffer) can be named in its yaml by a ``_target_``, the dotted
path of a class or factory function on the Python path, with the factory's keyword
arguments beside it::

    exploration:
      _target_: my_parts.ExponentialNoise   # a file my_parts.py on the python path
      sigma_init: 0.3
      half_life_frames: 2000
      warmup_frames: 160

Each kind of part has one factory signature (:data:`PARTS`): the library passes the
leading arguments positionally and the yaml's keys as keyword arguments. The library's
own parts are named the same way; their short names (:data:`ALIASES`: ``kind: td3``,
``kind: sequential``, ...) are aliases of their ``_target_``, kept for the command line.
A key the yaml leaves out takes the factory's default (its signature is the one place a
default is written), and is filled into the config, so that the run's config.yaml shows
every value the part was built with.

| part | yaml key | factory | returns |
| --- | --- | --- | --- |
| objective | ``algo.objective`` | ``factory(policy, critics, **args)`` | a LossModule with ``value_loss``, ``actor_loss`` and ``policy`` |
| critic | ``model.critic`` | ``factory(env_config, **args)`` | a TensorDictModule writing ``"state_action_value"`` |
| actor | ``model.sensor_actor``, ``model.uav_actor`` | ``factory(env_config, group, **args)`` | an ``nn.Module``: ``[*B, n_agents, obs] -> [*B, n_agents, action]`` |
| updater | ``algo.updater`` | ``factory(loss, **args)`` | an object with ``update``, ``state_dict``, ``load_state_dict``, ``num_updates`` |
| exploration | ``algo.exploration`` | ``factory(policy, **args)`` | an ``nn.Module`` policy with ``step``, ``frames``, ``sigma``, ``warmup_frames`` (the trainer's warm-up) |
| replay | ``replay`` | ``factory(env_config, **args)`` | a TorchRL ``ReplayBuffer`` with a batch size |

A config is checked when it is read, before any work: the target must import, and its
keys must be arguments of the factory (``inspect.signature``); a class target must be of
the right kind. A factory function's result is checked when it is built. Each failure is
a :class:`ValueError` naming the key.
"""
from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields, make_dataclass
from typing import Any

import hydra.utils
from omegaconf import DictConfig, OmegaConf

from itdt_rl.config.signatures import (
    accepted_arguments,
    check_arguments,
    locate,
    parameter_default,
    signature_defaults,
)

#: Hydra's key for the dotted path of a class or factory.
TARGET = "_target_"


@dataclass(frozen=True)
class PartKind:
    """A kind of part: how its factory is called and what it must build.

    Args:
        leading: the names of the positional arguments the library passes first.
        what: what the part must be, for error messages.
        class_ok: whether a class target can build such a part (checked on reading).
        instance_ok: whether a built object is such a part (checked on building).
        reserved: config keys that the library reads itself, with their defaults; they
            are not passed to the factory. A default given as ``(argument, fallback)`` is
            the factory's default of that argument (``fallback`` if it has none), and the
            library passes the key's value to that argument when the factory takes it.
        check: validates the reserved keys' values (a ValueError naming the key).

    Examples:
        >>> kind = PartKind(("env_config",), "a module", lambda c: True, lambda o: True)
        >>> kind.leading
        ('env_config',)
    """

    leading: tuple[str, ...]
    what: str
    class_ok: Callable[[type], bool]
    instance_ok: Callable[[Any], bool]
    reserved: Mapping[str, Any] = None  # type: ignore[assignment]
    check: Callable[[Any], None] | None = None

    def reserved_defaults(self, factory: Callable | None = None) -> dict[str, Any]:
        """The reserved keys and their defaults for ``factory`` (none: an empty mapping)."""
        out = {}
        for key, default in (self.reserved or {}).items():
            if isinstance(default, tuple):
                argument, fallback = default
                value = parameter_default(factory, argument) if factory else fallback
                default = fallback if value is inspect.Parameter.empty or value is None else value
            out[key] = default
        return out

    def passed(self) -> dict[str, str]:
        """The factory arguments fed from reserved keys: argument -> key."""
        return {d[0]: k for k, d in (self.reserved or {}).items() if isinstance(d, tuple)}


class TargetConfig:
    """The base of the config of a part named by ``_target_``.

    The config of each such part is a dataclass with the field ``_target_`` and one field
    per argument of its factory (the yaml's, then the defaults of the others) and per
    reserved key, so :func:`dataclasses.asdict` gives back every value it is built with
    (for config.yaml and checkpoints).

    Examples:
        >>> cfg = target_config({"_target_": "itdt_rl.replay.compact_replay",
        ...                      "capacity": 100}, "replay", PARTS["replay"])
        >>> cfg.target, cfg.arguments()["capacity"]
        ('itdt_rl.replay.compact_replay', 100)
    """

    _kind: PartKind
    _section: str

    @property
    def target(self) -> str:
        """The dotted path of the factory."""
        return getattr(self, TARGET)

    @property
    def kind(self) -> str | None:
        """The library's short name of the part (:data:`ALIASES`), ``None`` for a user's."""
        aliases = ALIASES.get(self._section, {})
        return next((alias for alias, path in aliases.items() if path == self.target), None)

    def arguments(self) -> dict[str, Any]:
        """The factory's keyword arguments: every key but ``_target_`` and reserved keys."""
        reserved = self._kind.reserved or {}
        return {f.name: getattr(self, f.name) for f in fields(self)
                if f.name != TARGET and f.name not in reserved}


_CLASSES: dict[tuple, type] = {}


def _config_class(section: str, kind: PartKind, keys: tuple[str, ...]) -> type:
    """One dataclass per (section, keys), so that equal configs compare equal."""
    cache_key = (section, id(kind), keys)
    if cache_key not in _CLASSES:
        name = "".join(p.title() for p in section.replace("_", ".").split(".")) + "Part"
        cls = make_dataclass(name, [(TARGET, str), *[(k, Any) for k in keys]],
                             bases=(TargetConfig,))
        cls._kind, cls._section = kind, section
        _CLASSES[cache_key] = cls
    return _CLASSES[cache_key]


def is_target(value: Any) -> bool:
    """Whether a config value names its part by ``_target_`` (a mapping with the key, or
    an already read :class:`TargetConfig`).

    Examples:
        >>> is_target({"_target_": "x.y"}), is_target("pooled")
        (True, False)
    """
    return isinstance(value, TargetConfig) or (isinstance(value, Mapping) and TARGET in value)


def target_config(mapping: Mapping[str, Any] | TargetConfig, section: str,
                  kind: PartKind) -> TargetConfig:
    """Reads and checks the config of a part named by ``_target_``.

    Args:
        mapping: the yaml of the part: ``_target_`` and the factory's keyword arguments
            (and the kind's reserved keys).
        section: the config key of the part, e.g. ``"algo.objective"`` (for errors).
        kind: what part it is (:data:`PARTS`).

    Examples:
        >>> cfg = target_config({"_target_": "itdt_rl.modules.ExplorationPolicy",
        ...                      "sigma_init": 0.5, "warmup_frames": 10},
        ...                     "algo.exploration", PARTS["exploration"])
        >>> cfg.warmup_frames, cfg.arguments()  # the others: the signature's defaults
        (10, {'sigma_init': 0.5, 'sigma_end': 0.05, 'annealing_frames': 500000, 'warmup_frames': 10})
        >>> target_config({"_target_": "itdt_rl.modules.ExplorationPolicy", "sigma": 0.5},
        ...               "algo.exploration", PARTS["exploration"])
        Traceback (most recent call last):
        ...
        ValueError: algo.exploration.sigma is not an argument of itdt_rl.modules.ExplorationPolicy, got 0.5 (its arguments: ['sigma_init', 'sigma_end', 'annealing_frames', 'warmup_frames'])
    """
    if isinstance(mapping, TargetConfig):
        return mapping
    values = dict(OmegaConf.to_container(mapping, resolve=True)
                  if isinstance(mapping, DictConfig) else mapping)
    values = resolve_alias(values, section)
    target = values.pop(TARGET)
    factory = locate(target, f"{section}.{TARGET}")
    if inspect.isclass(factory) and not kind.class_ok(factory):
        raise ValueError(f"{section}.{TARGET} must name {kind.what}, got {target!r}")
    reserved = kind.reserved_defaults(factory)
    check_arguments(factory, kind.leading, {k: v for k, v in values.items() if k not in reserved},
                    section, target)
    defaults = signature_defaults(factory, len(kind.leading))
    for argument in kind.passed():
        defaults.pop(argument, None)
    values = {**defaults, **values}
    values.update({k: values.get(k, v) for k, v in reserved.items()})
    if kind.check is not None:
        kind.check(values, section)
    cls = _config_class(section, kind, tuple(values))
    return cls(**{TARGET: target}, **values)


def resolve_alias(values: Mapping[str, Any], section: str) -> dict[str, Any]:
    """The mapping of a part with its short name (``kind``) replaced by its
    ``_target_`` (:data:`ALIASES`); a mapping with neither names the section's default.

    Examples:
        >>> resolve_alias({"kind": "td3", "gamma": 0.9}, "algo.objective")
        {'_target_': 'itdt_rl.objectives.MultiGroupTD3Loss', 'gamma': 0.9}
        >>> resolve_alias({"kind": "ppo"}, "algo.objective")
        Traceback (most recent call last):
        ...
        ValueError: algo.objective.kind must be one of ['ddpg', 'sac', 'td3'], got 'ppo'
    """
    values = dict(values)
    aliases = ALIASES.get(section, {})
    if TARGET in values:
        if "kind" in values:
            raise ValueError(
                f"{section}.kind and {section}._target_ both name the part, got "
                f"{values['kind']!r} and {values[TARGET]!r}; choose a library part by its "
                f"group ({section.replace('.', '/')}=<name>), or give _target_ alone")
        return values
    if not aliases:
        raise ValueError(f"{section} must name its part by _target_, got {sorted(values)}")
    kind = values.pop("kind", DEFAULT_ALIAS[section])
    if kind not in aliases:
        raise ValueError(f"{section}.kind must be one of {sorted(aliases)}, got {kind!r}")
    return {TARGET: aliases[kind], **values}


def _instantiate_nested(value: Any) -> Any:
    """Nested ``_target_`` mappings in the arguments, instantiated by Hydra."""
    if isinstance(value, Mapping) and TARGET in value:
        return hydra.utils.instantiate(dict(value), _convert_="all")
    if isinstance(value, Mapping):
        return {k: _instantiate_nested(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_instantiate_nested(v) for v in value]
    return value


def build_part(config: TargetConfig, *leading: Any) -> Any:
    """Calls the factory of ``config`` as ``factory(*leading, **arguments)`` and checks
    that it built the right kind of part.

    Raises:
        ValueError: naming the config key, when the part is of the wrong kind or its
            factory refuses its arguments with a ValueError.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> cfg = target_config({"_target_": "itdt_rl.replay.compact_replay", "batch_size": 4},
        ...                     "replay", PARTS["replay"])
        >>> build_part(cfg, ITDTConfig(num_uavs=1, num_sensors=2)).batch_size
        4
        >>> bad = target_config({"_target_": "copy.copy"}, "replay", PARTS["replay"])
        >>> build_part(bad, ITDTConfig())
        Traceback (most recent call last):
        ...
        ValueError: replay._target_ must build a TorchRL ReplayBuffer with a batch size, got ITDTConfig from 'copy.copy'
    """
    section, kind = config._section, config._kind
    factory = locate(config.target, f"{section}.{TARGET}")
    arguments = {k: _instantiate_nested(v) for k, v in config.arguments().items()}
    for argument, key in kind.passed().items():
        if argument in accepted_arguments(factory):
            arguments[argument] = getattr(config, key)
    try:
        part = factory(*leading, **arguments)
    except ValueError as error:
        message = str(error)
        named = next((k for k in arguments if message.startswith(f"{k} ")), None)
        if named is not None:  # "actor_lr must be positive" -> "algo.updater.actor_lr ..."
            raise ValueError(f"{section}.{message}") from error
        raise ValueError(f"{section} ({config.target}): {error}") from error
    if not kind.instance_ok(part):
        raise ValueError(f"{section}.{TARGET} must build {kind.what}, got "
                         f"{type(part).__name__} from {config.target!r}")
    return part


def _has(*names: str) -> Callable[[Any], bool]:
    return lambda obj: all(hasattr(obj, n) for n in names)


def _module(cls_or_obj, *names: str) -> bool:
    import torch.nn

    is_module = (issubclass(cls_or_obj, torch.nn.Module) if inspect.isclass(cls_or_obj)
                 else isinstance(cls_or_obj, torch.nn.Module))
    return is_module and _has(*names)(cls_or_obj)


def _loss_class(cls) -> bool:
    from torchrl.objectives import LossModule

    return issubclass(cls, LossModule) and _has("value_loss", "actor_loss")(cls)


def _loss(obj) -> bool:
    return _loss_class(type(obj)) and callable(obj.value_loss) and hasattr(obj, "policy")


def _critic(obj) -> bool:
    from tensordict.nn import TensorDictModuleBase

    return isinstance(obj, TensorDictModuleBase) and "state_action_value" in obj.out_keys


def _replay(cls_or_obj) -> bool:
    from torchrl.data import ReplayBuffer

    if inspect.isclass(cls_or_obj):
        return issubclass(cls_or_obj, ReplayBuffer)
    return isinstance(cls_or_obj, ReplayBuffer) and cls_or_obj._batch_size is not None


#: What the critics regress on: the shared reward, or each UAV's share of it.
REWARD_KEYS = {"shared": "reward", "per_uav": ("uav", "reward_share")}


def _check_objective(values: Mapping[str, Any], section: str) -> None:
    n = values["num_critics"]
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"{section}.num_critics must be a positive integer, got {n!r}")
    if values["reward"] not in REWARD_KEYS:
        raise ValueError(f"{section}.reward must be one of {sorted(REWARD_KEYS)}, "
                         f"got {values['reward']!r}")


#: The library's own parts by short name: ``kind: <alias>`` is ``_target_: <path>``.
ALIASES: dict[str, dict[str, str]] = {
    "algo.objective": {"td3": "itdt_rl.objectives.MultiGroupTD3Loss",
                       "ddpg": "itdt_rl.objectives.MultiGroupDDPGLoss",
                       "sac": "itdt_rl.objectives.MultiGroupSACLoss"},
    "algo.updater": {"sequential": "itdt_rl.updaters.SequentialUpdater",
                     "simultaneous": "itdt_rl.updaters.SimultaneousUpdater"},
    "algo.exploration": {"gaussian": "itdt_rl.modules.ExplorationPolicy",
                         "sample": "itdt_rl.modules.SamplingPolicy"},
    # the networks: ``model.sensor_actor: per_uav`` (ModelConfig's keys set their arguments)
    "model.sensor_actor": {"per_uav": "itdt_rl.modules.set_actors.per_uav_score_actor",
                           "mlp": "itdt_rl.modules.actors.mlp_actor"},
    "model.uav_actor": {"per_sensor": "itdt_rl.modules.set_actors.per_sensor_step_actor",
                        "mlp": "itdt_rl.modules.actors.mlp_actor"},
    "model.critic": {"pooled": "itdt_rl.modules.pooled_critic.make_pooled_critic",
                     "mlp": "itdt_rl.modules.critics.make_central_critic"},
}
#: The part a section without ``kind`` or ``_target_`` names (a network: by default).
DEFAULT_ALIAS = {"algo.objective": "td3", "algo.updater": "sequential",
                 "algo.exploration": "gaussian", "model.sensor_actor": "per_uav",
                 "model.uav_actor": "per_sensor", "model.critic": "pooled"}

#: The kinds of parts, by name; see the module docstring for the factory signatures.
PARTS: dict[str, PartKind] = {
    "objective": PartKind(
        ("policy", "critics"), "a LossModule with value_loss and actor_loss", _loss_class, _loss,
        # num_critics: how many critics the library builds (the loss's num_qvalue_nets);
        # reward: what they regress on (REWARD_KEYS)
        reserved={"num_critics": ("num_qvalue_nets", 2), "reward": "per_uav"},
        check=_check_objective),
    "critic": PartKind(("env_config",), "a TensorDictModule writing 'state_action_value'",
                       lambda c: _module(c), _critic),
    "actor": PartKind(("env_config", "group"), "an nn.Module", lambda c: _module(c),
                      lambda o: _module(o)),
    "updater": PartKind(("loss",), "an updater (update, state_dict, load_state_dict, "
                        "num_updates)", _has("update", "state_dict", "load_state_dict"),
                        _has("update", "state_dict", "load_state_dict", "num_updates")),
    "exploration": PartKind(("policy",), "an nn.Module policy with step, frames, sigma and "
                            "warmup_frames", lambda c: _module(c, "step"),
                            lambda o: _module(o, "step", "frames", "sigma", "warmup_frames")),
    "replay": PartKind(("env_config",), "a TorchRL ReplayBuffer with a batch size", _replay,
                       _replay),
}
