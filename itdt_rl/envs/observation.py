"""The agents' observations (spec eq. 15, 18), one source of truth for env and policies.

The UAV observation depends on the sensors' actions of the same slot, so the environment
cannot output it: :func:`uav_observation` (and its TensorDict form :class:`UAVObservation`)
builds it from the environment state and the sensor actions, every policy pipeline calls
it between the sensor actors and the UAV actors, and the environment uses the same
function (``rand_action``, the step). ``reset`` outputs
:func:`uav_observation_before_offloading`, the layout with every alpha zero.

Every feature is divided by the upper end of its configured range (positions by l,
distances by the area's largest 3-D distance, clipped at 1), so observations lie in
[0, 1] for every state the environment can reach.

How it is built (CPU throughput at large B): the per-sensor features are first written
as contiguous feature rows ``[K, *B, R]`` (vectorized, one pass each). The sensor
observation lays them out agent-major with one matrix product by a 0/1 placement matrix,
which writes every output row once (exact: each entry is one feature times 1), instead
of one strided pass over the whole output per feature. The UAV observation starts from
zeros and receives each sensor's features at its own UAV with one ``scatter_``, since a
sensor appears in exactly one UAV's observation.
"""
from __future__ import annotations

import functools

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import Tensor

from itdt_rl.envs.config import SENSOR_OWN, UAV_OWN, ITDTConfig
from itdt_rl.envs.physics import offloading_decision, own_squared_distance

#: The environment-state keys that observations are built from.
STATE_KEYS = {
    "sensor_position": ("sensor", "position"),
    "data_size": ("sensor", "data_size"),
    "s_max": ("sensor", "s_max"),
    "f_max": ("sensor", "f_max"),
    "uav_position": ("uav", "position"),
    "frequency": ("uav", "frequency"),
}


def _scale(high: float) -> float:
    """The divisor of a feature: its range's high end, or 1 where that is 0 in float32."""
    return high if float(np.float32(high)) > 0 else 1.0


def _write_sensor_rows(
    rows: Tensor, sensor_position: Tensor, data_size: Tensor, s_max: Tensor, f_max: Tensor,
    config: ITDTConfig,
) -> None:
    """Writes the normalized ``[S^max, F^max, x_r, y_r, s_r,t]`` into ``rows[0:5]``."""
    torch.div(s_max, _scale(config.sensor_max_steps[1]), out=rows[0])
    torch.div(f_max, _scale(config.sensor_max_fidelity[1]), out=rows[1])
    torch.div(sensor_position[..., 0], config.area_size, out=rows[2])
    torch.div(sensor_position[..., 1], config.area_size, out=rows[3])
    torch.div(data_size, _scale(config.data_size_kb[1] * config.bits_per_kb), out=rows[4])


def _write_uav_features(
    out: Tensor, uav_position: Tensor, frequency: Tensor, config: ITDTConfig
) -> None:
    """Writes a UAV's normalized ``[x_n, y_n, f_n]`` into ``out[..., 0:3]``."""
    torch.div(uav_position, config.area_size, out=out[..., 0:2])
    torch.div(frequency, config.uav_frequency[1], out=out[..., 2])


@functools.lru_cache(maxsize=32)
def _placement(columns: tuple[int, ...], width: int, dtype, device) -> Tensor:
    """The 0/1 matrix ``[len(columns), width]`` that puts feature row k at ``columns[k]``."""
    matrix = torch.zeros(len(columns), width, dtype=dtype, device=device)
    matrix[torch.arange(len(columns)), torch.tensor(columns)] = 1.0
    return matrix


def _lay_out(rows: Tensor, columns: tuple[int, ...], width: int) -> Tensor:
    """``out[..., columns[k]] = rows[k]``, zeros elsewhere: ``[*B, R, width]``."""
    placement = _placement(columns, width, rows.dtype, rows.device)
    out = torch.mm(rows.reshape(rows.shape[0], -1).t(), placement)
    return out.view(*rows.shape[1:], width)


def sensor_observation(
    sensor_position: Tensor,
    data_size: Tensor,
    s_max: Tensor,
    f_max: Tensor,
    uav_position: Tensor,
    frequency: Tensor,
    config: ITDTConfig,
) -> Tensor:
    """Sensor r's observation ``[*B, R, sensor_obs_dim]`` (eq. 15).

    Layout: ``[S^max, F^max, x_r, y_r, s_r,t]`` then, for every UAV n,
    ``[x_n, y_n, f_n]`` and (with ``distance_features``) the 3-D distance d_{n,r}.

    Examples:
        >>> cfg = ITDTConfig(num_uavs=1, num_sensors=1, distance_features=False)
        >>> sensor_observation(torch.tensor([[500.0, 0.0]]), torch.tensor([24 * 8192.0]),
        ...                    torch.tensor([300.0]), torch.tensor([75.0]),
        ...                    torch.tensor([[1000.0, 250.0]]), torch.tensor([200.0]), cfg)
        tensor([[0.5000, 0.5000, 0.5000, 0.0000, 1.0000, 1.0000, 0.2500, 0.5000]])
    """
    *batch, r, _ = sensor_position.shape
    n = uav_position.shape[-2]
    per = config.sensor_per_uav_dim
    rows = sensor_position.new_empty(SENSOR_OWN + (n if config.distance_features else 0), *batch, r)
    if config.distance_features:  # rows 5.. = d_{n,r} / d_max, [N, *B, R]
        sx, sy = rows[2].copy_(sensor_position[..., 0]), rows[3].copy_(sensor_position[..., 1])
        d = torch.sub(uav_position[..., 0].movedim(-1, 0).unsqueeze(-1), sx, out=rows[5:])
        dy = torch.sub(uav_position[..., 1].movedim(-1, 0).unsqueeze(-1), sy)
        d.square_().addcmul_(dy, dy).add_(config.altitude**2)
        d.sqrt_().div_(config.max_distance).clamp_max_(1.0)
    _write_sensor_rows(rows, sensor_position, data_size, s_max, f_max, config)
    last = [SENSOR_OWN + per * (i + 1) - 1 for i in range(n)] if config.distance_features else []
    out = _lay_out(rows, (*range(SENSOR_OWN), *last), SENSOR_OWN + per * n)  # d_n,r: each block's last
    uav = sensor_position.new_zeros(*batch, 1, n, per)  # [x_n, y_n, f_n, 0] for every r
    _write_uav_features(uav, uav_position.unsqueeze(-3), frequency.unsqueeze(-2), config)
    out[..., SENSOR_OWN:].add_(uav.flatten(-2))
    return out


def uav_observation(
    sensor_action: Tensor,
    sensor_position: Tensor,
    data_size: Tensor,
    s_max: Tensor,
    f_max: Tensor,
    uav_position: Tensor,
    frequency: Tensor,
    config: ITDTConfig,
    uav_index: Tensor | None = None,
) -> Tensor:
    """UAV n's observation ``[*B, N, uav_obs_dim]``, built after the sensors' choices (eq. 18).

    Layout: ``[x_n, y_n, f_n]`` then, for every sensor slot r, ``[alpha_{n,r}, S_r^max,
    F_r^max, x_r, y_r, s_r,t]`` and (with ``distance_features``) d_{n,r}; every entry of a
    sensor that did not offload to n is zero. ``uav_index`` (n(r)) may be passed by a
    caller that has already taken the offloading decision from ``sensor_action``.

    Examples:
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=1, distance_features=False)
        >>> obs = uav_observation(torch.tensor([[0.0, 1.0]]), torch.tensor([[500.0, 0.0]]),
        ...                       torch.tensor([24 * 8192.0]), torch.tensor([300.0]),
        ...                       torch.tensor([75.0]), torch.zeros(2, 2),
        ...                       torch.tensor([100.0, 400.0]), cfg)
        >>> obs  # sensor 0 chose UAV 1
        tensor([[0.0000, 0.0000, 0.2500, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000],
                [0.0000, 0.0000, 1.0000, 1.0000, 0.5000, 0.5000, 0.5000, 0.0000, 1.0000]])
    """
    if uav_index is None:
        uav_index = offloading_decision(sensor_action)
    squared = None
    if config.distance_features:
        squared = own_squared_distance(uav_position, sensor_position, uav_index, config.altitude)
    return _uav_observation(
        uav_index, squared, sensor_position, data_size, s_max, f_max, uav_position,
        frequency, config,
    )


def uav_observation_before_offloading(
    uav_position: Tensor, frequency: Tensor, config: ITDTConfig
) -> Tensor:
    """UAV n's observation before any sensor has chosen: ``[x_n, y_n, f_n]``, zeros after.

    What :meth:`~itdt_rl.envs.ITDTEnv.reset` and :meth:`~itdt_rl.envs.ITDTEnv.step` output
    as ``("uav", "observation")``: the layout of :func:`uav_observation` with every
    alpha_{n,r} (and so every sensor entry) zero. The policy pipeline replaces it with the
    observation built from the sensors' actions of the slot.

    Examples:
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=1, distance_features=False)
        >>> uav_observation_before_offloading(torch.tensor([[500.0, 0.0], [0.0, 250.0]]),
        ...                                   torch.tensor([100.0, 400.0]), cfg)
        tensor([[0.5000, 0.0000, 0.2500, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000],
                [0.0000, 0.2500, 1.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000]])
    """
    out = uav_position.new_zeros(*uav_position.shape[:-1], config.uav_obs_dim)
    _write_uav_features(out, uav_position, frequency, config)
    return out


def _uav_observation(
    uav_index: Tensor,
    squared_distance: Tensor | None,
    sensor_position: Tensor,
    data_size: Tensor,
    s_max: Tensor,
    f_max: Tensor,
    uav_position: Tensor,
    frequency: Tensor,
    config: ITDTConfig,
) -> Tensor:
    """:func:`uav_observation` given n(r) and (with distance features) d^2_{n(r),r}."""
    *batch, r, _ = sensor_position.shape
    n = uav_position.shape[-2]
    per = config.uav_per_sensor_dim
    rows = sensor_position.new_empty(per, *batch, r)  # alpha, S, F, x, y, s[, d]
    rows[0].fill_(1.0)
    _write_sensor_rows(rows[1:], sensor_position, data_size, s_max, f_max, config)
    if config.distance_features:
        torch.sqrt(squared_distance, out=rows[6])
        rows[6].div_(config.max_distance).clamp_max_(1.0)
    own = rows.movedim(0, -1).unsqueeze(-3)  # [*B, 1, R, per] (a strided view of the rows)
    out = sensor_position.new_zeros(*batch, n, UAV_OWN + per * r)
    _write_uav_features(out, uav_position, frequency, config)
    per_sensor = out[..., UAV_OWN:].unflatten(-1, (r, per))  # [*B, N, R, per], a view of out
    index = uav_index.unsqueeze(-2).unsqueeze(-1).expand(*batch, 1, r, per)
    per_sensor.scatter_(-3, index, own)  # each sensor's row lands at its own UAV only
    return out


class UAVObservation(TensorDictModuleBase):
    """Writes ``("uav", "observation")`` from the state and ``("sensor", "action")``.

    The TensorDict form of :func:`uav_observation`, placed between the sensor actors and
    the UAV actors of a joint policy. The environment uses the same module.

    Args:
        config: the environment config.

    Keyword Args:
        sensor_action_key: where the sensors' scores are read.
        out_key: where the UAV observation is written.

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> td = env.reset()
        >>> td["sensor", "action"] = torch.rand(4, 3, 2)
        >>> UAVObservation(env.config)(td)["uav", "observation"].shape
        torch.Size([4, 2, 24])
    """

    def __init__(
        self,
        config: ITDTConfig,
        *,
        sensor_action_key=("sensor", "action"),
        out_key=("uav", "observation"),
    ) -> None:
        super().__init__()
        self.config = config
        self.sensor_action_key = sensor_action_key
        self.in_keys = [sensor_action_key, *STATE_KEYS.values()]
        self.out_keys = [out_key]

    def forward(self, tensordict: TensorDictBase, uav_index: Tensor | None = None) -> TensorDictBase:
        state = {name: tensordict.get(key) for name, key in STATE_KEYS.items()}
        obs = uav_observation(
            tensordict.get(self.sensor_action_key), config=self.config, uav_index=uav_index, **state
        )
        tensordict.set(self.out_keys[0], obs)
        return tensordict
