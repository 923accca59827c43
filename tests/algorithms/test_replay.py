"""The compact replay buffer: observations dropped on write, rebuilt exactly on sample."""
from __future__ import annotations

import io

import pytest
import torch

from itdt_rl.envs import ITDTEnv
from itdt_rl.replay import (
    ReplayConfig,
    load_replay_state_dict,
    make_replay_buffer,
    replay_state_dict,
)

from .conftest import N, R, tiny_config

OBSERVATIONS = [("sensor", "observation"), ("uav", "observation"),
                ("next", "sensor", "observation"), ("next", "uav", "observation")]


def transitions(envs=4, steps=5, seed=0):
    """Env transitions of random actions, flat; every observation built by the env."""
    torch.manual_seed(seed)
    return ITDTEnv(tiny_config(), batch_size=[envs], seed=seed).rollout(steps).reshape(-1)


def buffer(capacity=100, batch_size=8):
    return make_replay_buffer(ReplayConfig(capacity=capacity, batch_size=batch_size), tiny_config())


def stored(rb):
    return rb.storage.get(torch.arange(len(rb)))


def test_stored_transitions_hold_no_observations():
    rb = buffer()
    rb.extend(transitions())
    data = stored(rb)
    keys = set(data.keys(True, True))
    for key in OBSERVATIONS:
        assert key not in keys
    # what a slot is recomputed from: the state (both ends), both actions, reward, flags
    for key in [("sensor", "position"), ("sensor", "data_size"), ("sensor", "s_max"),
                ("sensor", "f_max"), ("uav", "position"), ("uav", "frequency"),
                ("sensor", "action"), ("uav", "action"), ("next", "reward"),
                ("next", "terminated"), ("next", "truncated"), ("next", "uav", "position")]:
        assert key in keys, key
    # floats per transition: 2 x state (5R + 3N) + actions (RN + N(2+R)) + reward + its N
    # per-UAV shares = 61, against 2 x (13R + 24N) = 174 for the observations alone
    floats = sum(v[0].numel() for k, v in data.items(True, True) if v.is_floating_point())
    assert floats == 2 * (5 * R + 3 * N) + R * N + N * (2 + R) + 1 + N == 61


def test_sampled_batches_have_the_environments_observations():
    data = transitions(envs=4, steps=5)
    rb = buffer(batch_size=64)
    rb.extend(data)
    for _ in range(2):
        batch, info = rb.sample(return_info=True)
        index = info["index"]
        original = data[index]
        for key in [("sensor", "observation"), ("uav", "observation"),
                    ("next", "sensor", "observation")]:
            torch.testing.assert_close(batch[key], original[key], rtol=0, atol=1e-6)
        for key in [("sensor", "action"), ("uav", "action"), ("next", "reward"),
                    ("next", "truncated"), ("next", "uav", "position")]:
            assert torch.equal(batch[key], original[key]), key
    # sampling never writes observations back into the storage
    assert ("sensor", "observation") not in set(stored(rb).keys(True, True))


def test_capacity_wraps_around_and_keeps_the_newest():
    data = transitions(envs=2, steps=5)  # 10 transitions
    data["next", "reward"] = torch.arange(10.0).unsqueeze(-1)
    rb = buffer(capacity=6, batch_size=2)
    rb.extend(data)
    assert len(rb) == 6
    # a ring of 6: transitions 6..9 overwrite slots 0..3, slots 4, 5 keep 4, 5
    assert stored(rb)["next", "reward"].squeeze(-1).tolist() == [6.0, 7.0, 8.0, 9.0, 4.0, 5.0]
    assert replay_state_dict(rb)["cursor"] == 4


@pytest.mark.parametrize("name", ["capacity", "batch_size"])
@pytest.mark.parametrize("value", [0, -5, 2.5, True, "100", None])
def test_replay_config_rejects_bad_sizes(name, value):
    with pytest.raises(ValueError, match=f"replay.{name} must be a positive integer, got "
                                         f"{value!r}".replace("(", r"\(").replace(")", r"\)")):
        ReplayConfig(**{name: value})


def test_replay_config_accepts_integral_floats_and_rejects_unknown_keys():
    config = ReplayConfig.from_mapping({"capacity": 1e6, "batch_size": 256.0})
    assert (config.capacity, config.batch_size) == (1_000_000, 256)
    assert isinstance(config.capacity, int)
    with pytest.raises(ValueError, match="unknown replay config key 'size'"):
        ReplayConfig.from_mapping({"size": 10})


def test_batch_size_sets_the_sample_size():
    rb = buffer(capacity=50, batch_size=7)
    rb.extend(transitions())
    assert rb.sample().batch_size == torch.Size([7])


def _round_trip(state: dict) -> dict:
    """Through torch.save / torch.load, as a checkpoint goes."""
    f = io.BytesIO()
    torch.save(state, f)
    f.seek(0)
    return torch.load(f, weights_only=True)


@pytest.mark.parametrize("count", [0, 7, 12])  # empty, partly filled, wrapped around
def test_replay_state_round_trips(count):
    data = transitions(envs=4, steps=5)
    original = buffer(capacity=10, batch_size=4)
    if count:
        original.extend(data[:count])
    restored = buffer(capacity=10, batch_size=4)
    load_replay_state_dict(restored, _round_trip(replay_state_dict(original)))
    assert len(restored) == len(original) == min(count, 10)
    state = replay_state_dict(restored)
    assert state["cursor"] == count % 10
    if count:
        assert (stored(restored) == stored(original)).all()
        torch.manual_seed(3)
        a = original.sample()
        torch.manual_seed(3)
        b = restored.sample()
        assert (a == b).all()
    # writing goes on at the same place in both
    original.extend(data[12:15])
    restored.extend(data[12:15])
    assert (stored(restored) == stored(original)).all()
    assert replay_state_dict(restored)["cursor"] == replay_state_dict(original)["cursor"]


def test_replay_state_loads_only_into_an_empty_buffer():
    rb = buffer()
    rb.extend(transitions()[:3])
    state = replay_state_dict(rb)
    with pytest.raises(ValueError, match="empty buffer, got 3 items"):
        load_replay_state_dict(rb, state)
