"""Replay: TorchRL's buffer and storage, with compact ITDT transitions.

The replay part of a run is :class:`ReplayConfig` (the library's buffer) or any factory
named by ``_target_``, called as ``factory(env_config, **args)`` and returning a TorchRL
``ReplayBuffer`` with a batch size (see :mod:`itdt_rl.config.parts`): read a ``replay``
config with :func:`replay_config` and build it with :func:`build_replay`.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch
from torchrl.data import ReplayBuffer

from itdt_rl.config import build_part, is_target, read_part
from itdt_rl.envs.config import ITDTConfig
from itdt_rl.replay.buffer import (
    RebuildObservations,
    ReplayConfig,
    load_replay_state_dict,
    make_replay_buffer,
    replay_state_dict,
)
from itdt_rl.utils.config import to_container


def compact_replay(env_config: ITDTConfig, *, capacity: int = ReplayConfig.capacity,
                   batch_size: int = ReplayConfig.batch_size) -> ReplayBuffer:
    """The library's buffer as a replay factory: ``factory(env_config, **args)``.

    Examples:
        >>> compact_replay(ITDTConfig(num_uavs=1, num_sensors=2), capacity=10, batch_size=4).batch_size
        4
    """
    return make_replay_buffer(ReplayConfig(capacity=capacity, batch_size=batch_size), env_config)


def _is_buffer(obj: Any) -> bool:
    return isinstance(obj, ReplayBuffer) and obj._batch_size is not None


def replay_config(mapping: Mapping[str, Any] | None) -> Any:
    """The ``replay`` config: :class:`ReplayConfig`, or a part named by ``_target_``.

    Examples:
        >>> replay_config({"batch_size": 8}).batch_size
        8
        >>> replay_config({"_target_": "itdt_rl.replay.compact_replay", "size": 8})
        Traceback (most recent call last):
        ...
        ValueError: replay.size is not an argument of itdt_rl.replay.compact_replay, got 8 (its arguments: ['capacity', 'batch_size'])
    """
    values = to_container(mapping) or {}
    if is_target(values):
        return read_part(values, "replay", ("env_config",), what="a TorchRL ReplayBuffer",
                         accepts=lambda cls: issubclass(cls, ReplayBuffer))
    return ReplayConfig.from_mapping(values)


def build_replay(config: Any, env_config: ITDTConfig, *,
                 device: torch.device | str = "cpu") -> ReplayBuffer:
    """The replay buffer of a ``replay`` config, its storage on ``device`` (the
    trainer's ``train.device``; the arguments of
    :func:`~itdt_rl.replay.buffer.make_replay_buffer`).

    A ``_target_`` factory builds its own storage, which must be on ``device``.

    Raises:
        ValueError: a ``_target_`` factory built its storage on another kind of device.

    Examples:
        >>> cfg = replay_config({"_target_": "itdt_rl.replay.compact_replay", "batch_size": 2})
        >>> build_replay(cfg, ITDTConfig(num_uavs=1, num_sensors=2)).batch_size
        2
        >>> build_replay(replay_config({}), ITDTConfig(), device="cpu").storage.device
        device(type='cpu')
    """
    if isinstance(config, ReplayConfig):
        return make_replay_buffer(config, env_config, device=device)
    buffer = build_part(config, "replay", env_config, check=_is_buffer,
                        what="a TorchRL ReplayBuffer with a batch size")
    where = getattr(buffer.storage, "device", None)
    if where not in (None, "auto") and torch.device(where).type != torch.device(device).type:
        raise ValueError(
            f"replay: {config._target_} stores on {str(where)!r} but train.device is "
            f"{str(device)!r}; build its storage on train.device"
        )
    return buffer


__all__ = [
    "RebuildObservations",
    "ReplayConfig",
    "build_replay",
    "compact_replay",
    "load_replay_state_dict",
    "make_replay_buffer",
    "replay_config",
    "replay_state_dict",
]
