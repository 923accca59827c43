"""Building validated config dataclasses from Hydra/OmegaConf mappings."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any, TypeVar

T = TypeVar("T")


def to_container(mapping: Any) -> Any:
    """A plain Python container from an OmegaConf node (or the value itself).

    Examples:
        >>> from omegaconf import OmegaConf
        >>> to_container(OmegaConf.create({"a": [1, 2]}))
        {'a': [1, 2]}
    """
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(mapping, (DictConfig, ListConfig)):
            return OmegaConf.to_container(mapping, resolve=True)
    except ImportError:  # pragma: no cover - hydra-core is a dependency
        pass
    return mapping


def positive_ints(config: Any, section: str, names: tuple[str, ...]) -> None:
    """Checks (and coerces ``1e6``-style floats to int) the positive-integer fields ``names``.

    Examples:
        >>> from types import SimpleNamespace
        >>> cfg = SimpleNamespace(capacity=1e6)
        >>> positive_ints(cfg, "replay", ("capacity",)); cfg.capacity
        1000000
        >>> positive_ints(SimpleNamespace(capacity=0), "replay", ("capacity",))
        Traceback (most recent call last):
        ...
        ValueError: replay.capacity must be a positive integer, got 0
    """
    for name in names:
        value = getattr(config, name)
        if isinstance(value, float) and value.is_integer():
            value = int(value)
            setattr(config, name, value)
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise ValueError(f"{section}.{name} must be a positive integer, got {value!r}")


def from_mapping(cls: type[T], mapping: Mapping[str, Any] | None, section: str) -> T:
    """``cls(**mapping)``, rejecting keys that ``cls`` does not know with a clear error.

    Examples:
        >>> from dataclasses import dataclass
        >>> @dataclass
        ... class Point:
        ...     x: int = 0
        >>> from_mapping(Point, {"x": 3}, "point")
        Point(x=3)
        >>> from_mapping(Point, {"y": 3}, "point")
        Traceback (most recent call last):
        ...
        ValueError: unknown point config key 'y' (known: ['x'])
    """
    values = dict(to_container(mapping) or {})
    known = [f.name for f in fields(cls)]
    for key in values:
        if key not in known:
            raise ValueError(f"unknown {section} config key {key!r} (known: {known})")
    return cls(**values)
