"""Parts named in config by Hydra's ``_target_``: the library's or the user's own.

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
leading arguments positionally and the yaml's keys as keyword arguments.

| part | yaml key | factory | returns |
| --- | --- | --- | --- |
| objective | ``algo.objective`` | ``factory(policy, critics, **args)`` | a LossModule with ``value_loss``, ``actor_loss`` and ``policy`` |
| critic | ``model.critic`` | ``factory(env_config, **args)`` | a TensorDictModule writing ``"state_action_value"`` |
| actor | ``model.sensor_actor``, ``model.uav_actor`` | ``factory(env_config, group, **args)`` | an ``nn.Module``: ``[*B, n_agents, obs] -> [*B, n_agents, action]`` |
| updater | ``algo.updater`` | ``factory(loss, **args)`` | an object with ``update``, ``state_dict``, ``load_state_dict``, ``num_updates`` |
| exploration | ``algo.exploration`` | ``factory(policy, **args)`` | an ``nn.Module`` policy with ``step``, ``frames``, ``sigma`` |
| replay | ``replay`` | ``factory(env_config, **args)`` | a TorchRL ``ReplayBuffer`` with a batch size |

A config is checked when it is read, before any work: the target must import, and its
keys must be arguments of the factory (``inspect.signature``); a class target must be of
the right kind. A factory function's result is checked when it is built. Each failure is
a :class:`ValueError` naming the key.
"""
from __future__ import annotations

import inspect
import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields, make_dataclass
from typing import Any

import hydra.utils
from omegaconf import DictConfig, OmegaConf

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
            are not passed to the factory.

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

    def reserved_defaults(self) -> Mapping[str, Any]:
        """The reserved keys and their defaults (none: an empty mapping)."""
        return self.reserved or {}


class TargetConfig:
    """The base of the config of a part named by ``_target_``.

    The config of each such part is a dataclass with the field ``_target_`` and one field
    per key of its yaml, so :func:`dataclasses.asdict` gives back the yaml exactly (for
    config.yaml and checkpoints). Reserved keys missing from the yaml read as their
    defaults.

    Examples:
        >>> cfg = target_config({"_target_": "itdt_rl.replay.compact_replay",
        ...                      "capacity": 100}, "replay", PARTS["replay"])
        >>> cfg.target, cfg.arguments()
        ('itdt_rl.replay.compact_replay', {'capacity': 100})
    """

    _kind: PartKind
    _section: str

    @property
    def target(self) -> str:
        """The dotted path of the factory."""
        return getattr(self, TARGET)

    def arguments(self) -> dict[str, Any]:
        """The factory's keyword arguments: every key but ``_target_`` and reserved keys."""
        reserved = self._kind.reserved_defaults()
        return {f.name: getattr(self, f.name) for f in fields(self)
                if f.name != TARGET and f.name not in reserved}

    def __getattr__(self, name: str) -> Any:
        reserved = type(self)._kind.reserved_defaults()
        if name in reserved:
            return reserved[name]
        if name == "warmup_frames":  # the trainer's warm-up: the factory's default, or 0
            default = _parameter_default(locate(self.target, ""), name)
            return 0 if default is inspect.Parameter.empty else default
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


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


def locate(path: str, key: str) -> Callable:
    """The class or function at a dotted path (Hydra's ``get_object``).

    Raises:
        ValueError: naming ``key``, when ``path`` is not a string or does not import.

    Examples:
        >>> locate("itdt_rl.modules.ExplorationPolicy", "algo.exploration._target_").__name__
        'ExplorationPolicy'
        >>> locate("my_missing_module.Thing", "algo.objective._target_")
        Traceback (most recent call last):
        ...
        ValueError: algo.objective._target_ does not import, got 'my_missing_module.Thing': ModuleNotFoundError: No module named 'my_missing_module'
    """
    if not isinstance(path, str) or not path:
        raise ValueError(
            f"{key} must be the dotted path of a class or function, got {path!r}")
    hydra_log = logging.getLogger("hydra.utils")  # get_object logs what it raises
    was_disabled, hydra_log.disabled = hydra_log.disabled, True
    try:
        obj = hydra.utils.get_object(path)
    except Exception as error:  # any import failure is a config error
        cause = error.__cause__ or error
        raise ValueError(f"{key} does not import, got {path!r}: {type(cause).__name__}: "
                         f"{cause}") from error
    finally:
        hydra_log.disabled = was_disabled
    if not callable(obj):
        raise ValueError(  # noqa: TRY004 (a config error: ValueError, like every config error)
            f"{key} must name a class or function, got {path!r} ({type(obj).__name__})")
    return obj


def _parameter_default(factory: Callable, name: str) -> Any:
    try:
        parameter = inspect.signature(factory).parameters.get(name)
    except (TypeError, ValueError):
        return inspect.Parameter.empty
    return inspect.Parameter.empty if parameter is None else parameter.default


def _forwarded(cls: type, named: list[str], leading: int) -> tuple[list[str], bool]:
    """The keyword arguments of a class whose ``__init__`` forwards ``**kwargs`` up its
    bases: those of every ``__init__`` (past its ``leading`` positional ones) up to the
    first without ``**kwargs`` (then the class takes no others), or any (``True``) if
    every one forwards them."""
    kind = inspect.Parameter
    names = list(named)
    inits = [vars(k)["__init__"] for k in cls.__mro__ if "__init__" in vars(k)]
    for init in inits[1:]:
        if init is object.__init__:
            break
        try:
            params = list(inspect.signature(init).parameters.values())[1:]  # not self
        except (TypeError, ValueError):
            return names, True
        positional = [p for p in params if p.kind is kind.POSITIONAL_OR_KEYWORD][:leading]
        names += [p.name for p in params if p.kind in (kind.POSITIONAL_OR_KEYWORD,
                  kind.KEYWORD_ONLY) and p not in positional and p.name not in names]
        if not any(p.kind is kind.VAR_KEYWORD for p in params):
            return names, False
    return names, True


def check_arguments(factory: Callable, leading: tuple[str, ...], args: Mapping[str, Any],
                    section: str, target: str) -> None:
    """Checks that ``factory(*leading, **args)`` binds to the factory's signature.

    Raises:
        ValueError: naming ``section.<key>`` for an unknown or missing argument.

    Examples:
        >>> def make(env_config, *, cells=(8,)): ...
        >>> check_arguments(make, ("env_config",), {"cells": [4]}, "model.critic", "m.make")
        >>> check_arguments(make, ("env_config",), {"width": 4}, "model.critic", "m.make")
        Traceback (most recent call last):
        ...
        ValueError: model.critic.width is not an argument of m.make, got 4 (its arguments: ['cells'])
    """
    try:
        signature = inspect.signature(factory)
    except (TypeError, ValueError):  # no signature to read (some builtins): trust it
        return
    params = list(signature.parameters.values())
    kind = inspect.Parameter
    positional = [p for p in params if p.kind in (kind.POSITIONAL_ONLY, kind.POSITIONAL_OR_KEYWORD)]
    var_positional = any(p.kind is kind.VAR_POSITIONAL for p in params)
    var_keyword = any(p.kind is kind.VAR_KEYWORD for p in params)
    if len(positional) < len(leading) and not var_positional:
        raise ValueError(
            f"{section}._target_ must take the positional arguments ({', '.join(leading)}), "
            f"got {target!r}{signature}"
        )
    taken = {p.name for p in positional[: len(leading)]}
    named = [p.name for p in params if p.kind in (kind.POSITIONAL_OR_KEYWORD, kind.KEYWORD_ONLY)
             and p.name not in taken]
    if var_keyword and inspect.isclass(factory):  # **kwargs forwarded to a base __init__
        named, var_keyword = _forwarded(factory, named, len(leading))
    for key, value in args.items():
        if key in taken:
            raise ValueError(f"{section}.{key} is passed by the library (as one of "
                             f"{list(leading)}), not from config, got {value!r}")
        if key not in named and not var_keyword:
            raise ValueError(f"{section}.{key} is not an argument of {target}, got {value!r} "
                             f"(its arguments: {named})")
    for p in params[len(leading):]:
        if (p.kind in (kind.POSITIONAL_OR_KEYWORD, kind.KEYWORD_ONLY) and p.default is p.empty
                and p.name not in args and p.name not in taken):
            raise ValueError(f"{section}.{p.name} is required by {target}{signature}")
    try:
        signature.bind(*leading, **args)
    except TypeError as error:
        raise ValueError(f"{section}: the arguments {sorted(args)} do not fit "
                         f"{target}{signature}: {error}") from error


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
        >>> cfg.warmup_frames, cfg.arguments()
        (10, {'sigma_init': 0.5, 'warmup_frames': 10})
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
    target = values.pop(TARGET)
    factory = locate(target, f"{section}.{TARGET}")
    if inspect.isclass(factory) and not kind.class_ok(factory):
        raise ValueError(f"{section}.{TARGET} must name {kind.what}, got {target!r}")
    reserved = kind.reserved_defaults()
    check_arguments(factory, kind.leading, {k: v for k, v in values.items() if k not in reserved},
                    section, target)
    cls = _config_class(section, kind, tuple(values))
    return cls(**{TARGET: target}, **values)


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
    try:
        part = factory(*leading, **arguments)
    except ValueError as error:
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


#: The kinds of parts, by name; see the module docstring for the factory signatures.
PARTS: dict[str, PartKind] = {
    "objective": PartKind(
        ("policy", "critics"), "a LossModule with value_loss and actor_loss", _loss_class, _loss,
        reserved={"num_critics": 2, "reward": None}),
    "critic": PartKind(("env_config",), "a TensorDictModule writing 'state_action_value'",
                       lambda c: _module(c), _critic),
    "actor": PartKind(("env_config", "group"), "an nn.Module", lambda c: _module(c),
                      lambda o: _module(o)),
    "updater": PartKind(("loss",), "an updater (update, state_dict, load_state_dict, "
                        "num_updates)", _has("update", "state_dict", "load_state_dict"),
                        _has("update", "state_dict", "load_state_dict", "num_updates")),
    "exploration": PartKind(("policy",), "an nn.Module policy with step, frames and sigma",
                            lambda c: _module(c, "step"),
                            lambda o: _module(o, "step", "frames", "sigma")),
    "replay": PartKind(("env_config",), "a TorchRL ReplayBuffer with a batch size", _replay,
                       _replay),
}
