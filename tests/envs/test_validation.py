"""Every invalid config or batch size fails at construction, naming the key and the value."""
from __future__ import annotations

import math
import re

import pytest

from itdt_rl.envs import ITDTConfig, ITDTEnv

COUNTS = ["num_uavs", "num_sensors", "episode_length", "bits_per_kb"]
POSITIVE = ["area_size", "altitude", "slot_length", "uav_step_budget", "transmit_power",
            "bandwidth", "deadline"]
NON_NEGATIVE = ["sensor_min_steps", "sensor_min_fidelity", "phi_fidelity", "phi_delay"]
FINITE = ["channel_gain_db", "noise_power_dbm"]
RANGES = ["uav_frequency", "uav_speed", "sensor_max_steps", "sensor_max_fidelity", "data_size_kb"]


def raises(key: str, value: str):
    """``pytest.raises`` whose message must name ``key`` and then ``value``."""
    return pytest.raises(ValueError, match=re.escape(key) + ".*" + re.escape(value))


@pytest.mark.parametrize("key", COUNTS)
@pytest.mark.parametrize("value", [0, -3, 2.0, True, "4", math.nan])
def test_counts_must_be_positive_integers(key, value):
    with raises(key, repr(value)):
        ITDTConfig(**{key: value})


@pytest.mark.parametrize("key", POSITIVE)
@pytest.mark.parametrize("value", [0.0, -1.0, 0])
def test_sizes_durations_budgets_power_bandwidth_must_be_positive(key, value):
    with raises(key, f"must be positive, got {value!r}"):
        ITDTConfig(**{key: value})


@pytest.mark.parametrize("key", NON_NEGATIVE)
def test_weights_and_minima_must_be_non_negative(key):
    with raises(key, "must be non-negative, got -0.5"):
        ITDTConfig(**{key: -0.5})


@pytest.mark.parametrize("key", POSITIVE + NON_NEGATIVE + FINITE)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_scalars_must_be_finite(key, value):
    with raises(key, f"must be finite, got {value!r}"):
        ITDTConfig(**{key: value})


@pytest.mark.parametrize("key", POSITIVE + NON_NEGATIVE + FINITE)
def test_scalars_must_be_numbers(key):
    with raises(key, "must be a number, got 'x'"):
        ITDTConfig(**{key: "x"})


@pytest.mark.parametrize("key", RANGES)
def test_range_low_must_not_exceed_high(key):
    with raises(key, "low end exceeds its high end, got (500.0, 450.0)"):
        ITDTConfig(**{key: (500.0, 450.0)})


@pytest.mark.parametrize("key", RANGES)
@pytest.mark.parametrize("pair", [(math.nan, 1.0), (1.0, math.inf), (-math.inf, 1.0)])
def test_range_ends_must_be_finite(key, pair):
    with raises(key, f"must be finite, got {pair!r}"):
        ITDTConfig(**{key: pair})


@pytest.mark.parametrize("key", RANGES)
@pytest.mark.parametrize("value", [3.0, (1.0, 2.0, 3.0), "ab"])
def test_range_must_be_a_pair(key, value):
    with raises(key, f"must be a (low, high) pair, got {value!r}"):
        ITDTConfig(**{key: value})


@pytest.mark.parametrize("key", RANGES)
def test_range_ends_must_be_numbers(key):
    with raises(key, "must be a pair of numbers, got ('a', 2.0)"):
        ITDTConfig(**{key: ("a", 2.0)})


@pytest.mark.parametrize("key", ["uav_frequency", "sensor_max_steps"])
def test_frequency_and_max_steps_ranges_must_be_positive(key):
    with raises(key, "must be positive, got (0.0, 10.0)"):
        ITDTConfig(**{key: (0.0, 10.0)})


@pytest.mark.parametrize("key", ["uav_speed", "sensor_max_fidelity", "data_size_kb"])
def test_speed_fidelity_data_ranges_must_be_non_negative(key):
    with raises(key, "must be non-negative, got (-1.0, 10.0)"):
        ITDTConfig(**{key: (-1.0, 10.0)})


def test_speed_needs_a_positive_top():
    with raises("uav_speed", "must have a positive high end, got (0.0, 0.0)"):
        ITDTConfig(uav_speed=(0.0, 0.0))


def test_max_steps_must_exceed_min_steps():
    with raises("sensor_max_steps", "(400.0, 600.0) and 400.0"):
        ITDTConfig(sensor_min_steps=400.0)


@pytest.mark.parametrize("key,value", [("allocation", "clip"), ("delay", "mean"),
                                       ("allocation", "Normalized"), ("delay", None)])
def test_unknown_option_strings(key, value):
    with raises(key, f"got {value!r}"):
        ITDTConfig(**{key: value})


def test_distance_features_must_be_a_boolean():
    with raises("distance_features", "must be a boolean, got 'yes'"):
        ITDTConfig(distance_features="yes")


def test_from_mapping_rejects_unknown_keys():
    with raises("unknown environment config key", "'num_drones'"):
        ITDTConfig.from_mapping({"num_uavs": 2, "num_drones": 3})


def test_from_mapping_validates_values():
    with raises("num_uavs", "got -1"):
        ITDTConfig.from_mapping({"num_uavs": -1})


@pytest.mark.parametrize("batch_size", [[0], [-2], [2, 3], []])
def test_bad_batch_size(batch_size):
    with raises("batch_size", f"got {batch_size!r}"):
        ITDTEnv(ITDTConfig(num_uavs=1, num_sensors=1), batch_size=batch_size)


@pytest.mark.parametrize("batch_size", [4, "4", None])
def test_batch_size_must_be_a_shape(batch_size):
    with raises("batch_size", f"got {batch_size!r}"):
        ITDTEnv(ITDTConfig(num_uavs=1, num_sensors=1), batch_size=batch_size)
