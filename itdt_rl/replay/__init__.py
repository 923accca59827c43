"""Replay: TorchRL's buffer and storage, with compact ITDT transitions."""
from itdt_rl.replay.buffer import (
    RebuildObservations,
    ReplayConfig,
    load_replay_state_dict,
    make_replay_buffer,
    replay_state_dict,
)

__all__ = [
    "RebuildObservations",
    "ReplayConfig",
    "load_replay_state_dict",
    "make_replay_buffer",
    "replay_state_dict",
]
