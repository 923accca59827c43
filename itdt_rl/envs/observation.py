"""The agents' observations (spec eq. 15, 18), one source of truth for env and policies.

The UAV observation depends on the sensors' actions of the same slot, so it cannot be
part of the environment's step output. :func:`uav_observation` (and its TensorDict form
:class:`UAVObservation`) builds it from the environment state and the sensor actions;
the environment fills it in with the same function, and every policy pipeline calls it
between the sensor actors and the UAV actors.

Every feature is divided by the upper end of its configured range (positions by l,
distances by the area's largest 3-D distance), so observations lie in [0, 1].
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import Tensor

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.physics import assignment_matrix, distances, offloading_decision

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
    return high if high > 0 else 1.0


def _write_sensor_features(
    out: Tensor,
    sensor_position: Tensor,
    data_size: Tensor,
    s_max: Tensor,
    f_max: Tensor,
    config: ITDTConfig,
) -> None:
    """Writes a sensor's own normalized features into ``out[..., 0:5]``."""
    data_high = config.data_size_kb[1] * config.bits_per_kb
    torch.mul(s_max, 1.0 / _scale(config.sensor_max_steps[1]), out=out[..., 0])
    torch.mul(f_max, 1.0 / _scale(config.sensor_max_fidelity[1]), out=out[..., 1])
    torch.mul(sensor_position, 1.0 / config.area_size, out=out[..., 2:4])
    torch.mul(data_size, 1.0 / _scale(data_high), out=out[..., 4])


def _uav_features(uav_position: Tensor, frequency: Tensor, config: ITDTConfig) -> Tensor:
    """A UAV's normalized ``[x_n, y_n, f_n]``, ``[*B, N, 3]``."""
    return torch.cat(
        (uav_position / config.area_size, (frequency / config.uav_frequency[1]).unsqueeze(-1)),
        dim=-1,
    )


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
    per = 4 if config.distance_features else 3
    out = sensor_position.new_empty(*batch, r, 5 + per * n)
    _write_sensor_features(out, sensor_position, data_size, s_max, f_max, config)
    per_uav = out[..., 5:].unflatten(-1, (n, per))  # [*B, R, N, per]
    per_uav[..., :3] = _uav_features(uav_position, frequency, config).unsqueeze(-3)
    if config.distance_features:
        dist = distances(uav_position, sensor_position, config.altitude)  # [*B, N, R]
        torch.mul(dist.transpose(-1, -2), 1.0 / config.max_distance, out=per_uav[..., 3])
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
    *batch, r, _ = sensor_position.shape
    n = uav_position.shape[-2]
    per = 7 if config.distance_features else 6
    if uav_index is None:
        uav_index = offloading_decision(sensor_action)
    alpha = assignment_matrix(uav_index, n)  # [*B, N, R]
    own = sensor_position.new_empty(*batch, r, per)  # the features if offloaded to n
    own[..., 0] = 1.0
    _write_sensor_features(own[..., 1:], sensor_position, data_size, s_max, f_max, config)
    out = sensor_position.new_empty(*batch, n, 3 + per * r)
    out[..., :3] = _uav_features(uav_position, frequency, config)
    per_sensor = out[..., 3:].unflatten(-1, (r, per))  # [*B, N, R, per], a view of out
    torch.mul(own.unsqueeze(-3), alpha.unsqueeze(-1), out=per_sensor)
    if config.distance_features:
        dist = distances(uav_position, sensor_position, config.altitude)
        per_sensor[..., 6] = dist.mul_(alpha).mul_(1.0 / config.max_distance)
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
