"""Reading a factory's signature: what a part named by ``_target_`` takes, and its defaults.

The checks of :mod:`itdt_rl.config.parts` ask a class or function, found by its dotted path
(:func:`locate`), which keyword arguments it takes (up the ``__init__`` of the bases a
class forwards ``**kwargs`` to), which of them have defaults that can be written in a yaml
(:func:`signature_defaults`), and whether a yaml's keys bind to it
(:func:`check_arguments`); each failure is a :class:`ValueError` naming the config key.
"""
from __future__ import annotations

import inspect
import logging
from collections.abc import Callable, Mapping
from typing import Any

import hydra.utils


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


def parameter_default(factory: Callable, name: str) -> Any:
    """The default of ``factory``'s argument ``name`` (``inspect.Parameter.empty`` when it
    has none, or no such argument, or no signature to read).

    Examples:
        >>> def make(env_config, cells=(8,)): ...
        >>> parameter_default(make, "cells"), parameter_default(make, "env_config") is inspect.Parameter.empty
        ((8,), True)
    """
    try:
        parameter = inspect.signature(factory).parameters.get(name)
    except (TypeError, ValueError):
        return inspect.Parameter.empty
    return inspect.Parameter.empty if parameter is None else parameter.default


def _plain(value: Any) -> bool:
    """Whether a default can be written in a yaml (numbers, strings, lists of them)."""
    if isinstance(value, (list, tuple)):
        return all(_plain(v) for v in value)
    return value is None or isinstance(value, (bool, int, float, str))


def _inits(factory: Callable) -> list[Callable]:
    """The functions whose keyword arguments a factory takes: a function itself, or a
    class's ``__init__`` and those of its bases that it forwards ``**kwargs`` to."""
    if not inspect.isclass(factory):
        return [factory]
    out = []
    for init in [vars(k)["__init__"] for k in factory.__mro__ if "__init__" in vars(k)]:
        if init is object.__init__:
            break
        out.append(init)
        try:
            kinds = [p.kind for p in inspect.signature(init).parameters.values()]
        except (TypeError, ValueError):
            break
        if inspect.Parameter.VAR_KEYWORD not in kinds:
            break
    return out


def signature_defaults(factory: Callable, leading: int = 0) -> dict[str, Any]:
    """The keyword arguments of ``factory`` that have a default, with it, past its
    ``leading`` positional ones (and up the ``__init__`` of the bases that a class
    forwards ``**kwargs`` to, the nearest default winning); tuples read as lists.

    Examples:
        >>> def make(env_config, *, cells=(8,), scale=0.5, name=None, required): ...
        >>> signature_defaults(make, 1)
        {'cells': [8], 'scale': 0.5, 'name': None}
    """
    kind = inspect.Parameter
    out: dict[str, Any] = {}
    for i, init in enumerate(_inits(factory)):
        try:
            params = list(inspect.signature(init).parameters.values())
        except (TypeError, ValueError):
            break
        if inspect.isclass(factory):
            params = params[1:]  # self
        positional = [p for p in params if p.kind is kind.POSITIONAL_OR_KEYWORD][:leading]
        for p in params:
            if (p.kind in (kind.POSITIONAL_OR_KEYWORD, kind.KEYWORD_ONLY) and p not in positional
                    and p.default is not p.empty and _plain(p.default) and p.name not in out):
                value = p.default
                out[p.name] = list(value) if isinstance(value, tuple) else value
    return out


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


def accepted_arguments(factory: Callable) -> set[str]:
    """The argument names ``factory`` takes: a function's, or those of a class's
    ``__init__`` and of the bases' it forwards ``**kwargs`` to.

    Examples:
        >>> class Base:
        ...     def __init__(self, gamma=0.99): ...
        >>> class Loss(Base):
        ...     def __init__(self, policy, delay=2, **kwargs): super().__init__(**kwargs)
        >>> sorted(accepted_arguments(Loss))
        ['delay', 'gamma', 'kwargs', 'policy', 'self']
    """
    names = set()
    for init in _inits(factory):
        try:
            names |= set(inspect.signature(init).parameters)
        except (TypeError, ValueError):
            break
    return names
