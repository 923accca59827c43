"""A compact TorchRL replay buffer for ITDT transitions.

A transition's observations are functions of the environment state (and, for the UAVs,
of the sensors' actions), so the buffer stores the state, the actions and the reward
(~850 floats a transition at N=5, R=40, against ~4,300 with observations) and rebuilds
the observations of every sampled batch with the environment's own builders. A full
1e6-transition buffer then fits in about 3.4 GB.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.data.replay_buffers.samplers import RandomSampler
from torchrl.envs.transforms import Transform

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.observation import STATE_KEYS, sensor_observation, uav_observation
from itdt_rl.utils.config import from_mapping, positive_ints

#: What a compact transition holds.
STORED_KEYS = [
    *STATE_KEYS.values(),
    ("sensor", "action"),
    ("uav", "action"),
    *[("next", *key) for key in STATE_KEYS.values()],
    ("next", "reward"),
    ("next", "uav", "reward_share"),
    ("next", "done"),
    ("next", "terminated"),
    ("next", "truncated"),
]


@dataclass
class ReplayConfig:
    """Replay settings (``replay``, registered as ``replay/default``): the paper's 1e6 and 256.

    Examples:
        >>> ReplayConfig(capacity=0)
        Traceback (most recent call last):
        ...
        ValueError: replay.capacity must be a positive integer, got 0
    """

    capacity: int = 1_000_000
    batch_size: int = 256

    def __post_init__(self) -> None:
        positive_ints(self, "replay", ("capacity", "batch_size"))

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> ReplayConfig:
        """Builds the config from a (Hydra) mapping; unknown keys are an error."""
        return from_mapping(cls, mapping, "replay")


class RebuildObservations(Transform):
    """Drops observations on write and rebuilds them on sample, from state and actions.

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> data = env.rollout(2).reshape(-1)
        >>> t = RebuildObservations(env.config)
        >>> stored = t.inv(data.clone())
        >>> ("sensor", "observation") in stored.keys(True)
        False
        >>> rebuilt = t(stored)
        >>> torch.equal(rebuilt["uav", "observation"], data["uav", "observation"])
        True
    """

    def __init__(self, config: ITDTConfig) -> None:
        super().__init__()
        self.config = config

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict.select(*STORED_KEYS, strict=False)

    def _observe(self, td: TensorDictBase, with_uav: bool) -> None:
        state = {name: td.get(key) for name, key in STATE_KEYS.items()}
        td.set(("sensor", "observation"), sensor_observation(config=self.config, **state))
        if with_uav:
            obs = uav_observation(td.get(("sensor", "action")), config=self.config, **state)
            td.set(("uav", "observation"), obs)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        self._observe(tensordict, with_uav=True)
        self._observe(tensordict.get("next"), with_uav=False)
        return tensordict


def make_replay_buffer(config: ReplayConfig, env_config: ITDTConfig, *,
                       device: torch.device | str = "cpu") -> ReplayBuffer:
    """TorchRL's replay buffer over a :class:`~torchrl.data.LazyTensorStorage` on
    ``device`` (the trainer's ``train.device``), uniform sampling, storing compact
    transitions.

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> rb = make_replay_buffer(ReplayConfig(capacity=100, batch_size=5), env.config)
        >>> _ = rb.extend(env.rollout(3).reshape(-1))
        >>> len(rb), rb.sample()["uav", "observation"].shape
        (12, torch.Size([5, 2, 24]))
    """
    return ReplayBuffer(
        storage=LazyTensorStorage(config.capacity, device=device),
        sampler=RandomSampler(),
        batch_size=config.batch_size,
        transform=RebuildObservations(env_config),
    )


#: The separator of the flattened key strings of :func:`replay_state_dict`.
KEY_SEPARATOR = "."


def replay_state_dict(buffer: ReplayBuffer) -> dict:
    """The filled part of the buffer and its write cursor (not the whole capacity), as
    plain data: ``data`` is a dict of tensors keyed by flattened key strings
    (``"next.sensor.position"``), which ``torch.load(..., weights_only=True)`` reads.

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=1, num_sensors=2), batch_size=[3], seed=0)
        >>> rb = make_replay_buffer(ReplayConfig(capacity=10, batch_size=2), env.config)
        >>> _ = rb.extend(env.rollout(4).reshape(-1))  # 12 > 10: the cursor wrapped
        >>> state = replay_state_dict(rb)
        >>> state["len"], state["cursor"], state["data"]["next.uav.position"].shape
        (10, 2, torch.Size([10, 1, 2]))
        >>> fresh = make_replay_buffer(ReplayConfig(capacity=10, batch_size=2), env.config)
        >>> load_replay_state_dict(fresh, state)
        >>> len(fresh), fresh._writer._cursor
        (10, 2)
    """
    n = len(buffer)
    data = {}
    if n:
        stored = buffer.storage.get(torch.arange(n)).clone()
        data = dict(stored.flatten_keys(KEY_SEPARATOR).items())
    return {"data": data, "cursor": buffer._writer._cursor, "len": n}


def _check_replay_state(state: Any, capacity: int) -> None:
    """A :class:`ValueError` naming what is wrong, unless ``state`` fits a buffer."""
    if not isinstance(state, Mapping) or not {"data", "cursor", "len"} <= set(state):
        raise ValueError(f"a replay state is a dict with 'data', 'cursor' and 'len', got {state!r:.200}")
    n, cursor, data = state["len"], state["cursor"], state["data"]
    if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= capacity:
        raise ValueError(f"replay state: len must be an integer in [0, {capacity}], got {n!r}")
    if isinstance(cursor, bool) or not isinstance(cursor, int) or not 0 <= cursor <= capacity:
        raise ValueError(f"replay state: cursor must be an integer in [0, {capacity}], got {cursor!r}")
    if not isinstance(data, Mapping):
        raise ValueError(  # noqa: TRY004 (a bad file: ValueError, like every load error)
            f"replay state: data must be a dict of tensors, got {type(data).__name__}")
    bad = [k for k, v in data.items() if not isinstance(k, str) or not isinstance(v, torch.Tensor)
           or v.dim() == 0 or v.shape[0] != n]
    if bad:
        raise ValueError(f"replay state: entries {bad[:5]} are not tensors of {n} transitions")
    if n:
        wanted = {KEY_SEPARATOR.join(key) for key in STORED_KEYS}
        missing = sorted(wanted - set(data))
        if missing:
            raise ValueError(f"replay state: the transitions lack {missing}")


def load_replay_state_dict(buffer: ReplayBuffer, state: dict) -> None:
    """Restores what :func:`replay_state_dict` saved into an empty buffer.

    Raises:
        ValueError: the buffer is not empty, or ``state`` is not a replay state that
            fits it (the buffer is left unchanged).

    Examples:
        See :func:`replay_state_dict`.

        >>> rb = make_replay_buffer(ReplayConfig(capacity=10), ITDTConfig())
        >>> load_replay_state_dict(rb, {"data": {}, "cursor": 11, "len": 0})
        Traceback (most recent call last):
        ...
        ValueError: replay state: cursor must be an integer in [0, 10], got 11
    """
    if len(buffer):
        raise ValueError(f"load_replay_state_dict needs an empty buffer, got {len(buffer)} items")
    _check_replay_state(state, buffer.storage.max_size)
    n = state["len"]
    if n:
        data = TensorDict(dict(state["data"]), batch_size=[n]).unflatten_keys(KEY_SEPARATOR)
        device = getattr(buffer.storage, "device", None)  # a checkpoint loads onto the CPU
        if device not in (None, "auto"):
            data = data.to(device)
        for key in ("sensor", "uav", ("next", "sensor"), ("next", "uav")):
            if key in data.keys(True):  # the groups' agent dimension, as the env wrote it
                data.get(key).auto_batch_size_()
        buffer.extend(data)
    buffer._writer._cursor = int(state["cursor"])
