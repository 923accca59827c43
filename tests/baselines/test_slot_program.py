"""The exact per-slot program: MILP == brute force, hand-worked slots, the upper bound."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from itdt_rl.baselines.slot_program import (
    MAX_ASSIGNMENTS,
    SlotInstance,
    best_steps,
    enumerate_slot,
    evaluate_assignment,
    rate_at_distance,
)
from itdt_rl.baselines.slot_solver import solve_slot

ALTITUDE = 50.0
# (name, extra SlotInstance arguments): deadline 10 s rarely binds on tiny slots, 3 s does
VARIANTS = {
    "default": {},
    "binding_deadline": {"deadline": 3.0},
    "fidelity_floor": {"f_min": 80.0, "deadline": 4.0},
    "tight_budget": {"step_budget": 900.0, "deadline": 5.0},
}


def random_slot(rng, n_uav, n_sen, *, distance_scale=1.0, **kwargs) -> SlotInstance:
    """A slot drawn like the spec's default config (positions in a 1000 m square, H = 50 m)."""
    sensors = rng.uniform(0, 1000, (n_sen, 2))
    uavs = rng.uniform(0, 1000, (n_uav, 2))
    ground = np.linalg.norm(uavs[:, None] - sensors[None], axis=-1) * distance_scale
    return SlotInstance(rate=rate_at_distance(np.hypot(ground, ALTITUDE)),
                        data_bits=rng.uniform(0, 24, n_sen) * 8192,
                        frequency=rng.uniform(100, 400, n_uav),
                        s_max=rng.uniform(400, 600, n_sen),
                        f_max=rng.uniform(50, 150, n_sen), **kwargs)


def check_feasible(inst: SlotInstance, sol) -> None:
    """C1 (one UAV per sensor), C3 (steps within budget) and the allocation's domain."""
    idx, steps = sol.uav_index, sol.steps
    assert idx.shape == (inst.num_sensors,) and np.issubdtype(idx.dtype, np.integer)
    assert np.all((idx >= 0) & (idx < inst.num_uavs))
    used = np.bincount(idx, weights=steps, minlength=inst.num_uavs)
    tol = 1e-6 * inst.step_budget
    assert np.all(used <= inst.step_budget + tol)
    if inst.allocation == "normalized":  # a UAV with tasks spends exactly S_n
        active = np.bincount(idx, minlength=inst.num_uavs) > 0
        np.testing.assert_allclose(used[active], inst.step_budget, rtol=1e-6)
        assert np.all(steps >= -1e-6)
    else:
        assert np.all(steps >= inst.s_min - 1e-6) and np.all(steps <= inst.s_max + 1e-6)


def assert_close(a: float, b: float, rel: float = 1e-6) -> None:
    assert abs(a - b) <= rel * max(1.0, abs(a), abs(b)), (a, b)


CASES = [(shape, delay, allocation, variant, seed)
         for shape in ((2, 4), (3, 3))
         for delay in ("makespan", "per_task")
         for allocation in ("clipped", "normalized")
         for variant in VARIANTS
         for seed in (0, 1)]


@pytest.mark.parametrize("shape,delay,allocation,variant,seed", CASES)
def test_milp_equals_enumeration(shape, delay, allocation, variant, seed):
    rng = np.random.default_rng([seed, *shape, len(variant)])
    kwargs = dict(VARIANTS[variant], delay=delay, allocation=allocation)
    if variant == "tight_budget" and allocation == "clipped":
        kwargs["s_min"] = 50.0  # S_min > 0 with a budget that can bind (C3)
    inst = random_slot(rng, *shape, **kwargs)
    exact, sol = enumerate_slot(inst), solve_slot(inst)
    assert sol.status == exact.status == "optimal"
    assert_close(sol.objective, exact.objective)
    assert_close(evaluate_assignment(inst, sol.uav_index, sol.steps), sol.objective)
    assert_close(evaluate_assignment(inst, exact.uav_index, exact.steps), exact.objective)
    check_feasible(inst, sol)
    check_feasible(inst, exact)
    assert sol.bound >= sol.objective - 1e-6 * max(1.0, abs(sol.objective))
    for kwargs in ({"method": "milp"}, {"method": "milp", "prune": False}):
        assert_close(solve_slot(inst, **kwargs).objective, exact.objective)


def hand_slot(n_uav: int = 1, **kwargs) -> SlotInstance:
    """Round numbers: 1e5 bits at 1e5 bit/s (1 s to send), 100 steps/s, S_max 500, F_max 100."""
    defaults = {"rate": np.full((n_uav, 2), 1e5), "data_bits": [1e5, 1e5],
                "frequency": [100.0] * n_uav, "s_max": [500.0, 500.0], "f_max": [100.0, 100.0]}
    return SlotInstance(**{**defaults, **kwargs})


def test_hand_one_uav_makespan():
    # F gains 0.2 per step; a step costs 2 tasks * 5 / 100 = 0.1 (0.12 past the deadline),
    # so both tasks run 500 steps: D_n = 1 + 1 + 500/100 + 500/100 = 12 s for both tasks.
    # objective = (100 + 100) - 5 * (12 + 12) - 2 * (12 - 10) = 200 - 120 - 4 = 76
    sol = solve_slot(hand_slot())
    assert_close(sol.objective, 76.0)
    np.testing.assert_allclose(sol.steps, [500.0, 500.0])
    assert_close(enumerate_slot(hand_slot()).objective, 76.0)


def test_hand_two_uavs_split_the_tasks():
    # one task per UAV: D = 1 + 5 = 6 s each, no penalty: 2 * (100 - 5 * 6) = 140 > 76
    sol = solve_slot(hand_slot(n_uav=2))
    assert_close(sol.objective, 140.0)
    assert sorted(sol.uav_index.tolist()) == [0, 1]


def test_hand_per_task_delay():
    # each task is charged only its own 1 + 5 = 6 s: 200 - 5 * (6 + 6) = 140
    assert_close(solve_slot(hand_slot(delay="per_task")).objective, 140.0)


def test_hand_normalized_spends_the_budget():
    # S_n = 1000 split 500/500 saturates both: D_n = 2 + 1000/100 = 12 s, as by hand above
    sol = solve_slot(hand_slot(allocation="normalized", step_budget=1000.0))
    assert_close(sol.objective, 76.0)
    assert_close(float(sol.steps.sum()), 1000.0)


def test_hand_deadline_breakpoint():
    # one task, nothing to send, slope 27.5/500 = 0.055 per step, between the cost 5/100
    # before the deadline and 6/100 after it: steps stop at the deadline, S = 100 * 2 = 200.
    # objective = 0.055 * 200 - 5 * 2 = 1.0 (500 steps: 27.5 - 25 - 3 = -0.5; 0 steps: 0)
    inst = SlotInstance(rate=[[1e5]], data_bits=[0.0], frequency=[100.0], s_max=[500.0],
                        f_max=[27.5], deadline=2.0)
    sol = solve_slot(inst)
    assert_close(sol.objective, 1.0)
    np.testing.assert_allclose(sol.steps, [200.0])
    np.testing.assert_allclose(best_steps(inst, [0]), [200.0])


def test_hand_fidelity_floor():
    # F_max = 10 over 500 steps: 0.02 per step, plus 0.02 more from the floor F_min = 50 > F
    # (penalty 50 - F): 0.04 < the cost 5 / 100 = 0.05 of a step, so no steps at all.
    # objective = 0 - 0 - 50 = -50 (all 500 steps: 10 - 5 * 5 - (50 - 10) = -55)
    inst = SlotInstance(rate=[[1e5]], data_bits=[0.0], frequency=[100.0], s_max=[500.0],
                        f_max=[10.0], f_min=50.0)
    sol = solve_slot(inst)
    assert_close(sol.objective, -50.0)
    np.testing.assert_allclose(sol.steps, [0.0], atol=1e-6)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**16), delay=st.sampled_from(["makespan", "per_task"]),
       allocation=st.sampled_from(["clipped", "normalized"]), scale=st.floats(1.0, 3.0))
def test_upper_bound_dominates(seed, delay, allocation, scale):
    # rates at d = H are the largest possible (d >= H): the slot's optimum can only grow
    rng = np.random.default_rng(seed)
    inst = random_slot(rng, 2, 4, distance_scale=scale, delay=delay, allocation=allocation)
    bound = solve_slot(inst.with_rate(rate_at_distance(ALTITUDE)))
    sol = solve_slot(inst)
    assert np.all(rate_at_distance(ALTITUDE) >= inst.rate)
    assert bound.objective >= sol.objective - 1e-6 * max(1.0, abs(sol.objective))


@settings(max_examples=25, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**16), delay=st.sampled_from(["makespan", "per_task"]),
       allocation=st.sampled_from(["clipped", "normalized"]))
def test_best_steps_beat_any_steps(seed, delay, allocation):
    # the analytic steps of a fixed assignment are at least as good as random feasible ones
    rng = np.random.default_rng(seed)
    inst = random_slot(rng, 2, 5, delay=delay, allocation=allocation, deadline=6.0,
                       step_budget=1500.0)
    idx = rng.integers(0, 2, 5)
    steps = rng.uniform(0, 1, 5) * inst.s_max
    for n in range(2):  # make the random steps feasible: C3 / spend exactly S_n
        mine = idx == n
        total = steps[mine].sum()
        if (allocation == "normalized" and total > 0) or total > inst.step_budget:
            steps[mine] *= inst.step_budget / total
    best = best_steps(inst, idx)
    assert evaluate_assignment(inst, idx, best) >= evaluate_assignment(inst, idx, steps) - 1e-9
    fixed = enumerate_slot(inst)
    assert fixed.objective >= evaluate_assignment(inst, idx, best) - 1e-9


@pytest.mark.parametrize("delay", ["makespan", "per_task"])
def test_default_sized_slot_is_consistent(delay):
    # a larger default-config slot: the count search, the pruned and the full MILP agree
    inst = random_slot(np.random.default_rng(7), 3, 12, delay=delay)
    sol, full = solve_slot(inst), solve_slot(inst, method="milp", prune=False)
    assert_close(solve_slot(inst, method="milp").objective, full.objective)
    assert sol.status == full.status == "optimal"
    assert_close(sol.objective, full.objective)
    assert_close(evaluate_assignment(inst, sol.uav_index, sol.steps), sol.objective)
    check_feasible(inst, sol)


def test_time_limit_returns_a_valid_decision():
    inst = random_slot(np.random.default_rng(3), 5, 40)
    sol = solve_slot(inst, time_limit=0.5)
    assert sol.status in ("optimal", "time_limit")
    if sol.uav_index.min() >= 0:
        check_feasible(inst, sol)
        assert_close(evaluate_assignment(inst, sol.uav_index, sol.steps), sol.objective)
        assert sol.bound >= sol.objective - 1e-6 * abs(sol.objective)


def test_infeasible_budget():
    # S_min = 400 per task but S_n = 500: no UAV can take two tasks, and there is one UAV
    inst = hand_slot(s_min=400.0, step_budget=500.0)
    for sol in (solve_slot(inst), enumerate_slot(inst)):
        assert sol.status == "infeasible" and sol.objective == -np.inf
        assert np.all(sol.uav_index == -1)
    assert best_steps(inst, [0, 0]) is None
    assert_close(solve_slot(hand_slot(n_uav=2, s_min=400.0, step_budget=500.0)).objective,
                 2 * (100 - 5 * 6))  # one task each: 500 steps, D = 6 s


def test_rate_at_distance_matches_the_spec():
    # SNR = 0.1 W * 1e-5 / d^2 / 1e-13 W: 1e7 / d^2; R = 50 kHz * log2(1 + SNR)
    np.testing.assert_allclose(rate_at_distance([100.0, 1000.0]),
                               50e3 * np.log2(1 + 1e7 / np.array([1e4, 1e6])))
    assert np.all(np.diff(rate_at_distance(np.linspace(50, 1500, 50))) < 0)


@pytest.mark.parametrize("change,field", [
    ({"rate": [[-1.0, 1.0]]}, "rate"), ({"data_bits": [1.0]}, "data_bits"),
    ({"frequency": [0.0]}, "frequency"), ({"s_max": [500.0, 0.0]}, "s_max"),
    ({"deadline": -1.0}, "deadline"), ({"step_budget": 0.0}, "step_budget"),
    ({"allocation": "proportional"}, "allocation"), ({"delay": "max"}, "delay"),
    ({"allocation": "normalized", "s_min": 10.0}, "normalized"),
])
def test_invalid_instances_name_the_field(change, field):
    with pytest.raises(ValueError, match=field):
        hand_slot(**change)


def test_enumeration_refuses_big_slots():
    inst = random_slot(np.random.default_rng(0), 5, 8)
    assert 5**8 > MAX_ASSIGNMENTS
    with pytest.raises(ValueError, match="assignments"):
        enumerate_slot(inst)
    with pytest.raises(ValueError, match="uav_index"):
        evaluate_assignment(inst, np.full(8, 5), np.zeros(8))


def test_the_programs_defaults_are_the_environments():
    """A slot built without options is the default environment's slot, and its rates are
    the environment's channel (eq. 3): 50e3 log2(1 + 0.1 * 1e-5 / d^2 / 1e-13)."""
    import math

    import torch

    from itdt_rl.envs import ITDTConfig
    from itdt_rl.envs.physics import channel_rate
    cfg = ITDTConfig()
    inst = SlotInstance([[1e5]], [1e5], [100.0], [500.0], [100.0])
    assert (inst.s_min, inst.f_min, inst.step_budget, inst.phi_fidelity, inst.phi_delay,
            inst.deadline, inst.allocation, inst.delay) == (
        cfg.sensor_min_steps, cfg.sensor_min_fidelity, cfg.uav_step_budget, cfg.phi_fidelity,
        cfg.phi_delay, cfg.deadline, cfg.allocation, cfg.delay)
    for d in (50.0, 100.0, 700.0):
        by_hand = 50e3 * math.log2(1.0 + 0.1 * 1e-5 / d**2 / 1e-13)
        assert rate_at_distance(d) == pytest.approx(by_hand, rel=1e-12)
        assert rate_at_distance(d) == pytest.approx(channel_rate(torch.tensor([d]), cfg).item(),
                                                    rel=1e-6)
