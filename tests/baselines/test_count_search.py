"""The count search: its bounds hold, its vectors come in order, and it is exact."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from itdt_rl.baselines.count_search import (
    CountSearch,
    LevelBounds,
    improve_multipliers,
    solve_by_counts,
)
from itdt_rl.baselines.fixed_counts import FixedCountProgram
from itdt_rl.baselines.slot_program import (
    SlotInstance,
    best_steps,
    evaluate_assignment,
)
from itdt_rl.baselines.slot_solver import solve_slot

from .test_slot_program import VARIANTS, assert_close, check_feasible, random_slot

OPTIONS = [(allocation, variant) for allocation in ("clipped", "normalized")
           for variant in VARIANTS]


def tiny_slot(seed: int, allocation: str, variant: str, shape=(2, 4)) -> SlotInstance:
    kwargs = dict(VARIANTS[variant], delay="makespan", allocation=allocation)
    if variant == "tight_budget" and allocation == "clipped":
        kwargs["s_min"] = 50.0
    return random_slot(np.random.default_rng([seed, *shape, len(variant)]), *shape, **kwargs)


def best_by_counts(inst: SlotInstance) -> dict:
    """Brute force: the best objective of every count vector (-inf where C3 fails)."""
    best = {}
    for idx in map(np.array, itertools.product(range(inst.num_uavs), repeat=inst.num_sensors)):
        counts = tuple(np.bincount(idx, minlength=inst.num_uavs).tolist())
        steps = best_steps(inst, idx)
        value = -np.inf if steps is None else evaluate_assignment(inst, idx, steps)
        best[counts] = max(best.get(counts, -np.inf), value)
    return best


@pytest.mark.parametrize("allocation,variant", OPTIONS)
def test_level_bounds_hold_for_every_count(allocation, variant):
    inst = tiny_slot(0, allocation, variant)
    bounds = LevelBounds(inst)
    lam = np.random.default_rng(1).normal(0.0, 20.0, inst.num_sensors)  # any lambda is valid
    pair = bounds.pair_bounds(lam)
    for counts, value in best_by_counts(inst).items():
        for n, m in enumerate(counts):
            assert pair[n, m] >= value - 1e-9 * max(1.0, abs(value))
    total, grad, _ = bounds.dual(lam)
    assert total >= max(best_by_counts(inst).values()) - 1e-9
    assert_close(total, pair.max(1).min())  # every UAV's row holds the best vector
    assert grad.shape == (inst.num_sensors,) and set(np.unique(grad)) <= {-1.0, 0.0, 1.0}


def test_level_values_by_hand():
    # one UAV, tasks of 0 bits: F gains 0.2 and 0.4 per step, a step costs m * 5 / 100 s
    inst = SlotInstance([[1e5, 1e5]], [0.0, 0.0], [100.0], [500.0] * 2, [100.0, 200.0])
    values = LevelBounds(inst).values(np.array([10.0, 0.0]))
    # m = 1: max(100 - 25 - 10, 200 - 25 - 0) = 175 (nu = 0; 5 s is within the deadline)
    # m = 2: both at S_max: 300 - 2 * 5 * 10 = 200 (D = 10 s, no lateness) minus lambda 10
    np.testing.assert_allclose(values, [[0.0, 175.0, 190.0]])


def test_count_search_orders_vectors_like_brute_force():
    rng = np.random.default_rng(4)
    tables = [rng.normal(0, 5, (3, 6)) for _ in range(3)]
    tables[0][1, 2] = -np.inf  # a count that a pair bound excluded
    offsets = [1.0, -2.0, 0.5]

    def bound(counts):
        return min(o + t[np.arange(3), counts].sum() for o, t in zip(offsets, tables))

    vectors = [c for c in itertools.product(range(6), repeat=3) if sum(c) == 5]
    search = CountSearch(tables[0], offsets[0])
    for table, offset in zip(tables[1:], offsets[1:]):
        search.add_bound(table, offset)
    threshold, popped = -3.0, []
    while (item := search.pop(threshold)) is not None:
        popped.append(item)
    expected = sorted(((bound(c), c) for c in vectors if bound(c) > threshold), reverse=True)
    assert [c for _, c in popped] == [c for _, c in expected]
    np.testing.assert_allclose([b for b, _ in popped], [b for b, _ in expected])


@pytest.mark.parametrize("allocation,variant", OPTIONS)
def test_fixed_count_program_equals_brute_force(allocation, variant):
    inst = tiny_slot(2, allocation, variant)
    program = FixedCountProgram(inst)
    for counts, value in best_by_counts(inst).items():
        found, idx, _ = program.solve(counts)
        if value == -np.inf:
            assert found == -np.inf and idx is None
            continue
        assert_close(found, value)
        assert tuple(np.bincount(idx, minlength=inst.num_uavs)) == counts
        assert_close(evaluate_assignment(inst, idx, best_steps(inst, idx)), value)
        assert program.solve(counts, cutoff=value + 1.0)[0] == -np.inf  # nothing above it


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("shape", [(3, 12), (4, 16)])
def test_count_search_equals_the_milp(seed, shape):
    inst = random_slot(np.random.default_rng([seed, *shape]), *shape)
    sol, milp = solve_by_counts(inst), solve_slot(inst, method="milp")
    assert sol.status == milp.status == "optimal"
    assert_close(sol.objective, milp.objective)
    assert_close(sol.bound, sol.objective)
    assert_close(evaluate_assignment(inst, sol.uav_index, sol.steps), sol.objective)
    check_feasible(inst, sol)


def test_multipliers_only_lower_the_bound():
    inst = random_slot(np.random.default_rng(5), 3, 12)
    bounds = LevelBounds(inst)
    start = bounds.dual(np.zeros(12))[0]
    lam, value, bound = improve_multipliers(bounds, np.zeros(12), solve_by_counts(inst).objective)
    assert bound <= start and value.shape == (3, 13)
    assert_close(bound, bounds.dual(lam)[0])


def test_time_limit_gives_a_decision_and_a_bound():
    inst = random_slot(np.random.default_rng(0), 5, 40)  # needs several count vectors
    sol = solve_by_counts(inst, time_limit=0.0)
    exact = solve_by_counts(inst)
    assert sol.status == "time_limit" and exact.status == "optimal"
    assert sol.objective <= exact.objective + 1e-9 <= sol.bound + 1e-6
    check_feasible(inst, sol)


def test_bad_method_and_delay_are_refused():
    inst = random_slot(np.random.default_rng(0), 2, 3)
    with pytest.raises(ValueError, match="'simplex'"):
        solve_slot(inst, method="simplex")
    with pytest.raises(ValueError, match="'per_task'"):
        solve_by_counts(random_slot(np.random.default_rng(0), 2, 3, delay="per_task"))
