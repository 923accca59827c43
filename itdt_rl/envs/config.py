"""Configuration of the ITDT environment: the spec's constants, ranges and options.

Every value of the entity table of docs/model.md lives here, with the spec's
default. Construction validates everything, so that a bad value fails before any work
starts, with a :class:`ValueError` naming the key and the value.
"""
from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any, Literal

ALLOCATIONS = ("clipped", "normalized")
DELAYS = ("makespan", "per_task")

_POSITIVE_INTS = ("num_uavs", "num_sensors", "episode_length", "bits_per_kb")
_POSITIVE_FLOATS = (
    "area_size",
    "altitude",
    "slot_length",
    "uav_step_budget",
    "transmit_power",
    "bandwidth",
    "deadline",
)
_NON_NEGATIVE_FLOATS = ("sensor_min_steps", "sensor_min_fidelity", "phi_fidelity", "phi_delay")
_FINITE_FLOATS = ("channel_gain_db", "noise_power_dbm")
# range name -> (low end must be > 0, low end must be >= 0)
_RANGES = {
    "uav_frequency": "positive",
    "uav_speed": "non_negative",
    "sensor_max_steps": "positive",
    "sensor_max_fidelity": "non_negative",
    "data_size_kb": "non_negative",
}


@dataclass(frozen=True)
class ITDTConfig:
    """All constants, ranges and options of the ITDT environment (spec defaults).

    A "range" is a ``(low, high)`` pair drawn uniformly; ``low == high`` fixes the value.

    Args:
        num_uavs: N, the number of UAV agents.
        num_sensors: R, the number of roadside sensor agents.
        episode_length: T, slots per episode (then truncation).
        area_size: l, the side of the square area (m).
        altitude: H, the UAVs' flight altitude (m).
        slot_length: tau, the slot duration (s).
        uav_frequency: range of f_n, the UAV compute frequency (steps/s), drawn at reset.
        uav_step_budget: S_n, the UAV step budget per slot (steps), constraint C3.
        uav_speed: (v_min, v_max) (m/s).
        sensor_max_steps: range of S_r^max (steps), drawn at reset.
        sensor_min_steps: S_r^min (steps).
        sensor_max_fidelity: range of F_r^max, drawn at reset.
        sensor_min_fidelity: F_r^min, the fidelity requirement of C2.
        data_size_kb: range of s_r,t (KB), drawn every slot.
        bits_per_kb: bits in one KB (8192).
        transmit_power: P_r (W).
        channel_gain_db: h0, the channel power gain at 1 m (dB). The paper's table says
            "1 db"; the spec's default is -50 dB.
        noise_power_dbm: sigma_0^2 (dBm).
        bandwidth: B, one sensor's OFDMA sub-channel (Hz).
        deadline: D^max, the DT update deadline (s).
        phi_fidelity: phi_1, the weight of fidelity in the utility.
        phi_delay: phi_2, the weight of delay in the utility.
        allocation: ``"clipped"`` (requested steps, projected onto C3 when over budget) or
            ``"normalized"`` (the paper's eq. 20 literally: weights share out S_n).
        delay: ``"makespan"`` (every task of a UAV is charged its makespan, eq. 12) or
            ``"per_task"`` (each task its own transmission plus inference delay).
        distance_features: add the normalized 3-D sensor-UAV distances to the
            observations (a documented extra feature).

    Examples:
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3)
        >>> cfg.max_flight_distance
        150.0
        >>> ITDTConfig(num_uavs=0)
        Traceback (most recent call last):
        ...
        ValueError: num_uavs must be a positive integer, got 0
    """

    num_uavs: int = 5
    num_sensors: int = 40
    episode_length: int = 50
    area_size: float = 1000.0
    altitude: float = 50.0
    slot_length: float = 1.0
    uav_frequency: tuple[float, float] = (100.0, 400.0)
    uav_step_budget: float = 1e6
    uav_speed: tuple[float, float] = (70.0, 150.0)
    sensor_max_steps: tuple[float, float] = (400.0, 600.0)
    sensor_min_steps: float = 0.0
    sensor_max_fidelity: tuple[float, float] = (50.0, 150.0)
    sensor_min_fidelity: float = 0.0
    data_size_kb: tuple[float, float] = (0.0, 24.0)
    bits_per_kb: int = 8192
    transmit_power: float = 0.1
    channel_gain_db: float = -50.0
    noise_power_dbm: float = -100.0
    bandwidth: float = 50e3
    deadline: float = 10.0
    phi_fidelity: float = 1.0
    phi_delay: float = 5.0
    allocation: Literal["clipped", "normalized"] = "clipped"
    delay: Literal["makespan", "per_task"] = "makespan"
    distance_features: bool = True

    def __post_init__(self) -> None:
        for name in _RANGES:
            value = getattr(self, name)
            if isinstance(value, str) or not hasattr(value, "__len__") or len(value) != 2:
                raise ValueError(f"{name} must be a (low, high) pair, got {value!r}")
            if any(isinstance(v, bool) or not isinstance(v, numbers.Real) for v in value):
                raise ValueError(f"{name} must be a pair of numbers, got {value!r}")
            object.__setattr__(self, name, (float(value[0]), float(value[1])))
        self._validate()

    def _validate(self) -> None:
        for name in _POSITIVE_INTS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value <= 0:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
            object.__setattr__(self, name, int(value))
        for name in _POSITIVE_FLOATS + _NON_NEGATIVE_FLOATS + _FINITE_FLOATS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueError(f"{name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
            if name in _POSITIVE_FLOATS and value <= 0:
                raise ValueError(f"{name} must be positive, got {value!r}")
            if name in _NON_NEGATIVE_FLOATS and value < 0:
                raise ValueError(f"{name} must be non-negative, got {value!r}")
            object.__setattr__(self, name, float(value))
        for name, kind in _RANGES.items():
            low, high = getattr(self, name)
            if not (math.isfinite(low) and math.isfinite(high)):
                raise ValueError(f"{name} must be finite, got {(low, high)!r}")
            if low > high:
                raise ValueError(f"{name} low end exceeds its high end, got {(low, high)!r}")
            if kind == "positive" and low <= 0:
                raise ValueError(f"{name} must be positive, got {(low, high)!r}")
            if kind == "non_negative" and low < 0:
                raise ValueError(f"{name} must be non-negative, got {(low, high)!r}")
        if self.uav_speed[1] <= 0:
            raise ValueError(f"uav_speed must have a positive high end, got {self.uav_speed!r}")
        if self.sensor_max_steps[0] <= self.sensor_min_steps:
            raise ValueError(
                "sensor_max_steps must exceed sensor_min_steps, got "
                f"{self.sensor_max_steps!r} and {self.sensor_min_steps!r}"
            )
        if self.allocation not in ALLOCATIONS:
            raise ValueError(f"allocation must be one of {ALLOCATIONS}, got {self.allocation!r}")
        if self.delay not in DELAYS:
            raise ValueError(f"delay must be one of {DELAYS}, got {self.delay!r}")
        if not isinstance(self.distance_features, bool):
            raise ValueError(
                f"distance_features must be a boolean, got {self.distance_features!r}"
            )

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> ITDTConfig:
        """Builds a config from a plain or OmegaConf mapping; unknown keys are an error.

        Examples:
            >>> ITDTConfig.from_mapping({"num_uavs": 3, "uav_speed": [70, 150]}).num_uavs
            3
            >>> ITDTConfig.from_mapping({"num_drones": 3})
            Traceback (most recent call last):
            ...
            ValueError: unknown environment config key 'num_drones'
        """
        known = {f.name for f in fields(cls)}
        for key in mapping:
            if key not in known and key != "_target_":
                raise ValueError(f"unknown environment config key {key!r}")
        values = {k: v for k, v in mapping.items() if k in known}
        for name in _RANGES:
            if name in values and not isinstance(values[name], (str, tuple)):
                try:
                    values[name] = tuple(values[name])
                except TypeError:
                    pass
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """The config as a plain dict (ranges as lists), e.g. for a checkpoint."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    # ----- derived constants (linear scale, SI units) -----
    @property
    def channel_gain(self) -> float:
        """h0 in linear scale."""
        return 10.0 ** (self.channel_gain_db / 10.0)

    @property
    def noise_power(self) -> float:
        """sigma_0^2 in W."""
        return 10.0 ** ((self.noise_power_dbm - 30.0) / 10.0)

    @property
    def max_flight_distance(self) -> float:
        """L_max = v_max * tau (m)."""
        return self.uav_speed[1] * self.slot_length

    @property
    def max_distance(self) -> float:
        """The largest 3-D sensor-UAV distance (m), used to normalize distances."""
        return math.sqrt(2.0 * self.area_size**2 + self.altitude**2)

    @property
    def sensor_obs_dim(self) -> int:
        """Length of one sensor's observation vector."""
        return SENSOR_OWN + self.sensor_per_uav_dim * self.num_uavs

    @property
    def uav_obs_dim(self) -> int:
        """Length of one UAV's observation vector."""
        return UAV_OWN + self.uav_per_sensor_dim * self.num_sensors

    @property
    def sensor_action_dim(self) -> int:
        """One score per UAV."""
        return self.num_uavs

    @property
    def uav_action_dim(self) -> int:
        """Heading, speed, and one step weight per sensor slot."""
        return 2 + self.num_sensors

    @property
    def sensor_per_uav_dim(self) -> int:
        """Length of a sensor's features of one UAV (:data:`SENSOR_PER_UAV`, + d_n,r)."""
        return len(SENSOR_PER_UAV) + int(self.distance_features)

    @property
    def uav_per_sensor_dim(self) -> int:
        """Length of a UAV's features of one sensor slot (:data:`UAV_PER_SENSOR`, + d_n,r)."""
        return len(UAV_PER_SENSOR) + int(self.distance_features)


# The observation layout (docs/model.md, eqs. 15 and 18), defined here only: a sensor
# observes its own features, then each UAV's; a UAV its own, then each sensor slot's; with
# ``distance_features`` the distance d_n,r closes each per-UAV and per-sensor block.
SENSOR_OWN = 5  #: S^max, F^max, x_r, y_r, s_r,t
UAV_OWN = 3  #: x_n, y_n, f_n
#: A sensor's features of one UAV (before d_n,r).
SENSOR_PER_UAV = ("x", "y", "frequency")
#: A UAV's features of one sensor slot (before d_n,r): whether the sensor offloads to it,
#: then the sensor's S^max, F^max, position and data size.
UAV_PER_SENSOR = ("alpha", "s_max", "f_max", "x", "y", "data_size")
#: Where a sensor slot's position lies in a UAV's features of it.
UAV_SLOT_POSITION = slice(UAV_PER_SENSOR.index("x"), UAV_PER_SENSOR.index("y") + 1)
