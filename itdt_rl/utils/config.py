"""Building validated config dataclasses from Hydra/OmegaConf mappings."""
from __future__ import annotations

from dataclasses import fields
from typing import Any, Mapping, TypeVar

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
