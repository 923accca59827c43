"""Parts named in config by Hydra's ``_target_``: configs generated from the parts'
signatures (hydra-zen), read and built with errors that name the config key.

A part (an objective, an updater, an exploration, a network, a replay buffer: the
library's or a user's) is a class or factory named by the dotted path ``_target_``, with
its keyword arguments beside it::

    exploration:
      _target_: my_parts.ExponentialNoise   # a file my_parts.py on the python path
      sigma_init: 0.3
      warmup_frames: 160

Its config is the dataclass that hydra-zen's ``builds(factory,
populate_full_signature=True)`` generates (:func:`part_node`): ``_target_`` and every
argument at its signature's default, the one place where a default is written (a class
that forwards ``**kwargs`` to its base takes the base's arguments too). The library
passes the leading arguments itself (the policy, the critics, the environment's config);
they are left out of the config. :func:`read_part` fills a yaml into that dataclass (a key the
signature lacks is refused; the values are kept as given, for the part to check) and
:func:`build_part` calls the factory (hydra-zen's ``instantiate``), where each part checks
its values; each failure is a :class:`ValueError` naming the key, before any work starts.

This module names no part of the library: the layers above it say which parts there are.
"""
from __future__ import annotations

import dataclasses
import functools
import inspect
import logging
from collections.abc import Callable, Mapping
from typing import Any

import hydra.utils
from hydra.errors import InstantiationException
from hydra_zen import builds, instantiate
from omegaconf import DictConfig, OmegaConf

#: Hydra's key for the dotted path of a class or factory.
TARGET = "_target_"


def locate(path: str, key: str) -> Callable:
    """The class or function at a dotted path (Hydra's ``get_object``).

    Raises:
        ValueError: naming ``key``, when ``path`` is not a string or does not import.

    Examples:
        >>> locate("statistics.NormalDist", "noise._target_").__name__
        'NormalDist'
        >>> locate("my_missing_module.Thing", "noise._target_")
        Traceback (most recent call last):
        ...
        ValueError: noise._target_ does not import, got 'my_missing_module.Thing': ModuleNotFoundError: No module named 'my_missing_module'
    """
    if not isinstance(path, str) or not path:
        raise ValueError(f"{key} must be the dotted path of a class or function, got {path!r}")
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


def _forwarded_base(factory: Callable) -> type | None:
    """The base class whose ``__init__`` a class's ``**kwargs`` go to (``None``: none)."""
    if not inspect.isclass(factory):
        return None
    owners = [k for k in factory.__mro__ if "__init__" in vars(k)]
    if not owners or owners[0] is object:
        return None
    kinds = [p.kind for p in inspect.signature(owners[0].__init__).parameters.values()]
    if inspect.Parameter.VAR_KEYWORD not in kinds or len(owners) < 2 or owners[1] is object:
        return None
    return owners[1]


@functools.cache
def part_node(factory: Callable, path: str, leading: int = 0, passed: tuple[str, ...] = (),
              base: type | None = None) -> type:
    """The config dataclass of ``factory``, named ``path``: hydra-zen's
    ``builds(factory, populate_full_signature=True)`` without its first ``leading``
    positional arguments and the keyword arguments ``passed`` (the library gives them),
    over the node of the base that a class forwards ``**kwargs`` to and over ``base``
    (keys that the library reads beside the factory's arguments).

    Examples:
        >>> def make(env_config, *, cells=(8,), scale=0.5): ...
        >>> node = part_node(make, "m.make", 1)
        >>> OmegaConf.to_container(OmegaConf.structured(node))
        {'_target_': 'm.make', 'cells': [8], 'scale': 0.5}
    """
    forwarded = _forwarded_base(factory)
    excluded = (*_leading_names(factory, leading), *passed)
    own = builds(factory, populate_full_signature=True, zen_exclude=excluded)
    inherited = () if forwarded is None else (part_node(
        forwarded, f"{forwarded.__module__}.{forwarded.__qualname__}", leading, passed),)
    node = builds(factory, populate_full_signature=True, zen_exclude=excluded,
                  builds_bases=inherited)
    # the keys in the order a reader looks for them: the factory's own arguments, then
    # those it forwards to its base, then the library's keys (``base``)
    last = [f.name for f in dataclasses.fields(base)] if base is not None else []
    order = [n for n in [f.name for c in (own, *inherited) for f in dataclasses.fields(c)]
             if n != TARGET and n not in last]
    by_name = {f.name: f for f in (*dataclasses.fields(base or _Empty), *dataclasses.fields(node))}
    return dataclasses.make_dataclass(node.__name__, kw_only=True, fields=[
        (TARGET, str, dataclasses.field(default=path)),
        *[(n, by_name[n].type, _plain_default(by_name[n])) for n in dict.fromkeys([*order, *last])]])


@dataclasses.dataclass
class _Empty:
    """No keys."""


def _plain_default(field: dataclasses.Field) -> dataclasses.Field:
    """A field's default as a yaml writes it: a tuple as a list."""
    if isinstance(field.default, tuple):
        value = list(field.default)
        return dataclasses.field(default_factory=lambda: list(value))
    return dataclasses.field(default=field.default, default_factory=field.default_factory)


def _leading_names(factory: Callable, leading: int) -> tuple[str, ...]:
    """The names of the first ``leading`` positional arguments of ``factory``."""
    try:
        params = inspect.signature(factory).parameters.values()
    except (TypeError, ValueError):
        return ()
    kind = inspect.Parameter
    return tuple(p.name for p in params if p.kind in (kind.POSITIONAL_ONLY,
                                                      kind.POSITIONAL_OR_KEYWORD))[:leading]


def is_target(value: Any) -> bool:
    """Whether a config value names its part by ``_target_`` (a mapping with the key, or
    a config read by :func:`read_part`).

    Examples:
        >>> is_target({"_target_": "x.y"}), is_target("pooled")
        (True, False)
    """
    if isinstance(value, Mapping) or dataclasses.is_dataclass(value):
        return TARGET in (value if isinstance(value, Mapping) else vars(value))
    return False


def _positional(factory: Callable, leading: tuple[str, ...], section: str, path: str) -> None:
    """Checks that ``factory`` takes ``leading`` positionally."""
    try:
        params = list(inspect.signature(factory).parameters.values())
    except (TypeError, ValueError):  # no signature to read (some builtins): trust it
        return
    kind = inspect.Parameter
    positional = [p for p in params if p.kind in (kind.POSITIONAL_ONLY, kind.POSITIONAL_OR_KEYWORD)]
    if len(positional) < len(leading) and not any(p.kind is kind.VAR_POSITIONAL for p in params):
        raise ValueError(f"{section}._target_ must take the positional arguments "
                         f"({', '.join(leading)}), got {path!r}{inspect.signature(factory)}")


def read_part(values: Mapping[str, Any], section: str, leading: tuple[str, ...] = (), *,
              passed: tuple[str, ...] = (), base: type | None = None,
              accepts: Callable[[type], bool] | None = None, what: str = "") -> Any:
    """The config of the part that ``values`` names by ``_target_``: its node
    (:func:`part_node`) with ``values`` filled in, every other argument at its default.

    Args:
        values: ``_target_`` and the factory's keyword arguments.
        section: the config key of the part, e.g. ``"algo.exploration"`` (for errors).
        leading: the arguments the library passes positionally (not in the config).
        passed: the keyword arguments the library passes (not in the config either).
        base: a dataclass of keys the library reads beside the factory's arguments.
        accepts: whether a class target can build such a part (``what`` names it).

    Examples:
        >>> cfg = read_part({"_target_": "statistics.NormalDist", "mu": 2.0}, "noise")
        >>> cfg.mu, cfg.sigma  # the other: its signature's default
        (2.0, 1.0)
        >>> read_part({"_target_": "statistics.NormalDist", "sd": 0.5}, "noise")
        Traceback (most recent call last):
        ...
        ValueError: noise.sd is not an argument of statistics.NormalDist, got 0.5 (its arguments: ['mu', 'sigma'])
    """
    values = dict(OmegaConf.to_container(values, resolve=True)
                  if isinstance(values, DictConfig) else values)
    path = values.get(TARGET)
    factory = locate(path, f"{section}.{TARGET}")
    if inspect.isclass(factory) and accepts is not None and not accepts(factory):
        raise ValueError(f"{section}.{TARGET} must name {what}, got {path!r}")
    _positional(factory, leading, section, path)
    node = part_node(factory, path, len(leading), passed, base)
    names = [f.name for f in dataclasses.fields(node) if f.name != TARGET]
    for key, value in values.items():
        if key in (*leading, *passed, *_leading_names(factory, len(leading))):
            raise ValueError(f"{section}.{key} is passed by the library (as one of "
                             f"{[*leading, *passed]}), not from config, got {value!r}")
        if key not in names and key != TARGET:
            raise ValueError(f"{section}.{key} is not an argument of {path}, got {value!r} "
                             f"(its arguments: {names})")
    missing = [n for n in names if n not in values and _required(node, n)]
    if missing:
        raise ValueError(f"{section}.{missing[0]} is required by {path}")
    return node(**values)  # the values as given: each part checks its own


def _required(node: type, name: str) -> bool:
    field = next(f for f in dataclasses.fields(node) if f.name == name)
    return field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING


def arguments(config: Any) -> dict[str, Any]:
    """A part config's keyword arguments: every field but ``_target_``.

    Examples:
        >>> arguments(read_part({"_target_": "statistics.NormalDist"}, "noise"))
        {'mu': 0.0, 'sigma': 1.0}
    """
    return {k: v for k, v in dataclasses.asdict(config).items() if k != TARGET}


def build_part(config: Any, section: str, *leading: Any, check: Callable[[Any], bool] | None = None,
               what: str = "", drop: tuple[str, ...] = (), **passed: Any) -> Any:
    """``factory(*leading, **arguments, **passed)`` for a config of :func:`read_part`
    (hydra-zen's ``instantiate``), without the keys ``drop`` (those of its ``base``);
    ``check`` tells whether the result is ``what`` the section needs.

    Raises:
        ValueError: naming ``section``, when the factory raises one (naming the argument
            too when its message starts with that argument's name), or builds the wrong
            kind of object.

    Examples:
        >>> build_part(read_part({"_target_": "statistics.NormalDist", "mu": 2.0}, "noise"), "noise")
        NormalDist(mu=2.0, sigma=1.0)
        >>> build_part(read_part({"_target_": "statistics.NormalDist", "sigma": -1.0}, "noise"),
        ...            "noise")
        Traceback (most recent call last):
        ...
        ValueError: noise.sigma must be non-negative
    """
    values = {k: v for k, v in dataclasses.asdict(config).items() if k not in drop}
    try:  # the config's arguments as plain values; the library's objects passed as they are
        part = instantiate(values, _partial_=True, _convert_="all")(*leading, **passed)
    except TypeError as error:  # the factory does not take what the library passes
        raise ValueError(f"{section} ({values[TARGET]}): {error}") from error
    except (InstantiationException, ValueError) as error:
        cause = error.__cause__ if isinstance(error, InstantiationException) else error
        if not isinstance(cause, ValueError):
            raise
        message = str(cause)
        if any(message.startswith(f"{k} ") for k in (*values, *passed)):
            raise ValueError(f"{section}.{message}") from cause
        if message.startswith(f"{section}."):
            raise cause from None
        raise ValueError(f"{section} ({values[TARGET]}): {message}") from cause
    if check is not None and not check(part):
        raise ValueError(f"{section}.{TARGET} must build {what}, got {type(part).__name__} "
                         f"from {values[TARGET]!r}")
    return part
