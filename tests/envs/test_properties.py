"""Invariants of every slot over random configs, states and actions (hypothesis).

Actions include the extremes (exactly +-1, all-equal scores, values far outside [-1, 1]);
states include UAVs straight above sensors, no data at all, UAVs without a task.
"""
from __future__ import annotations

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.envs.config import ALLOCATIONS, DELAYS

B = 2


def _range(draw, low, high, min_low=None):
    a, b = draw(st.floats(low, high)), draw(st.floats(low, high))
    lo, hi = min(a, b), max(a, b)
    return (max(lo, min_low), max(hi, min_low)) if min_low is not None else (lo, hi)


@st.composite
def configs(draw):
    s_min = draw(st.sampled_from([0.0, 10.0]))
    return ITDTConfig(
        num_uavs=draw(st.integers(1, 4)),
        num_sensors=draw(st.integers(1, 6)),
        episode_length=draw(st.integers(1, 3)),
        area_size=draw(st.sampled_from([1.0, 250.0, 1000.0])),
        altitude=draw(st.sampled_from([0.5, 50.0, 300.0])),
        uav_frequency=_range(draw, 1.0, 500.0),
        uav_step_budget=draw(st.sampled_from([1.0, 700.0, 1e6])),
        uav_speed=_range(draw, 0.0, 400.0, min_low=1.0),
        sensor_max_steps=_range(draw, s_min + 1.0, 800.0),
        sensor_min_steps=s_min,
        sensor_max_fidelity=_range(draw, 0.0, 200.0),
        sensor_min_fidelity=draw(st.sampled_from([0.0, 60.0])),
        data_size_kb=draw(st.sampled_from([(0.0, 0.0), (0.0, 24.0), (30.0, 30.0)])),
        channel_gain_db=draw(st.sampled_from([-50.0, 1.0])),
        deadline=draw(st.sampled_from([0.5, 10.0])),
        allocation=draw(st.sampled_from(ALLOCATIONS)),
        delay=draw(st.sampled_from(DELAYS)),
        distance_features=draw(st.booleans()),
    )


ACTION_KINDS = ["uniform", "extreme", "outside", "ties"]


def make_action(shape, kind: str, gen: torch.Generator) -> torch.Tensor:
    if kind == "uniform":
        return torch.rand(shape, generator=gen) * 2 - 1
    if kind == "extreme":  # exactly -1 or +1: ties between equal extremes
        return torch.randint(0, 2, shape, generator=gen).float() * 2 - 1
    if kind == "outside":
        return (torch.rand(shape, generator=gen) * 2 - 1) * 50
    return torch.zeros(shape)  # every sensor ties: all go to UAV 0, the others have none


def check_slot(cfg: ITDTConfig, data) -> None:
    nxt = data["next"]
    n, r = cfg.num_uavs, cfg.num_sensors
    for key, value in data.items(True, True):
        if value.dtype.is_floating_point:
            assert torch.isfinite(value).all(), key
    # UAVs stay in the area, fidelity in [0, F^max], penalties non-negative
    pos = nxt["uav", "position"]
    assert (pos >= 0).all() and (pos <= cfg.area_size).all()
    fid, f_max = nxt["sensor", "fidelity"], data["sensor", "f_max"]
    assert (fid >= 0).all() and (fid <= f_max * (1 + 1e-6)).all()
    assert (nxt["sensor", "penalty"] >= 0).all()
    # every sensor offloads to exactly one UAV: n(r) in range, one alpha flag per sensor
    index = nxt["sensor", "uav_index"]
    assert ((index >= 0) & (index < n)).all()
    per = 7 if cfg.distance_features else 6
    alpha = data["uav", "observation"][..., 3:].unflatten(-1, (r, per))[..., 0]  # [B, N, R]
    assert torch.equal(alpha.sum(-2), torch.ones(B, r))
    assert torch.equal(alpha.argmax(-2), index)
    # C3: the steps of each UAV's tasks sum to at most S_n (exactly S_n when normalized)
    steps = nxt["sensor", "steps"]
    assert (steps >= 0).all()
    total = torch.zeros(B, n, dtype=steps.dtype).scatter_add_(-1, index, steps)
    assert (total <= cfg.uav_step_budget * (1 + 1e-5)).all()
    has_task = alpha.sum(-1) > 0
    if cfg.allocation == "clipped":  # a task never gets more than it asks, at most S^max
        assert (steps <= data["sensor", "s_max"] * (1 + 1e-6)).all()
    if cfg.allocation == "normalized":
        torch.testing.assert_close(total[has_task], torch.full_like(total[has_task],
                                                                    cfg.uav_step_budget))
    assert (nxt["uav", "makespan"][~has_task] == 0).all()  # a UAV without a task: D_n = 0
    # the shared reward is the utility minus the penalties
    reward = nxt["utility"] - nxt["sensor", "penalty"].sum(-1, keepdim=True)
    torch.testing.assert_close(nxt["reward"], reward, rtol=1e-5, atol=1e-3)
    # observations in [0, 1]
    for obs in (data["sensor", "observation"], data["uav", "observation"],
                nxt["sensor", "observation"]):
        assert (obs >= 0).all() and (obs <= 1).all()


@settings(derandomize=True, max_examples=40, deadline=None)
@given(
    cfg=configs(),
    kinds=st.lists(st.sampled_from(ACTION_KINDS), min_size=2, max_size=2),
    above=st.booleans(),
    seed=st.integers(0, 2**16),
)
def test_slot_invariants(cfg, kinds, above, seed):
    env = ITDTEnv(cfg, batch_size=[B], seed=seed)
    gen = torch.Generator().manual_seed(seed)
    td = env.reset()
    if above:  # UAV n straight above sensor n % R: horizontal distance 0
        sensors = td["sensor", "position"]
        td["uav", "position"] = sensors[:, torch.arange(cfg.num_uavs) % cfg.num_sensors]
    for step in range(3):  # the two kinds swap groups every slot
        for i, group in enumerate(("sensor", "uav")):
            shape = env.full_action_spec[group, "action"].shape
            td[group, "action"] = make_action(shape, kinds[(i + step) % 2], gen)
        data, td = env.step_and_maybe_reset(td)
        check_slot(cfg, data)
