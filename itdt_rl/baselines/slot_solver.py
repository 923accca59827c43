"""The exact optimum of one slot: the search over task counts (makespan delay) or the
disaggregated MILP of :mod:`itdt_rl.baselines.slot_program`, whichever fits.

It sits above both solvers (:mod:`~itdt_rl.baselines.count_search` builds on the slot
program's model), so the three modules import one way: slot_program <- fixed_counts <-
count_search <- slot_solver.
"""
from __future__ import annotations

import logging
import time

import numpy as np

from itdt_rl.baselines.count_search import solve_by_counts, transportation_incumbent
from itdt_rl.baselines.slot_program import METHODS, SlotInstance, SlotSolution, _build

logger = logging.getLogger(__name__)


def solve_slot(instance: SlotInstance, *, time_limit: float | None = None,
               method: str = "counts", prune: bool = True) -> SlotSolution:
    """The exact optimum of one slot (formulations and proofs: ``docs/optimum.md``).

    Args: instance: the slot. time_limit: seconds; then the best decision found and a bound.
        method: (makespan) ``"counts"``, the best-first search over task counts of
            :func:`~itdt_rl.baselines.count_search.solve_by_counts` (fast), or ``"milp"``,
            the single disaggregated MILP solved by HiGHS (per_task always uses the MILP).
        prune: (milp, makespan) drop the counts k_n that a Lagrangian bound proves worse.

    >>> inst = SlotInstance([[1e5] * 2] * 2, [0.0] * 2, [100.0] * 2, [500.0] * 2, [100.0] * 2)
    >>> sol = solve_slot(inst)  # one task per UAV: 2 * (100 - 5 * 500 / 100)
    >>> sorted(sol.uav_index.tolist()), round(sol.objective, 6), sol.status
    ([0, 1], 150.0, 'optimal')
    >>> round(solve_slot(inst, method="milp").objective, 6)
    150.0
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if instance.delay == "makespan" and method == "counts":
        return solve_by_counts(instance, time_limit=time_limit)
    start, n_sen, norm = time.perf_counter(), instance.num_sensors, instance.allocation[0] == "n"
    keep = np.ones((instance.num_uavs, n_sen + 1), dtype=bool)
    best, bound = (-np.inf, np.full(n_sen, -1), np.full(n_sen, np.nan)), np.full(keep.shape, np.inf)
    if prune and instance.delay == "makespan":
        found, bound, _ = transportation_incumbent(instance)
        if found[1] is not None:  # keep the counts that may beat it, and its own
            best, keep = found, bound >= found[0] - 1e-9 * max(1.0, abs(found[0]))
            keep[np.arange(len(keep)), np.bincount(found[1], minlength=len(keep))] = True
    prog, x, steps = _build(instance, keep)
    limit = {} if time_limit is None else {
        "time_limit": max(1e-3, time_limit + start - time.perf_counter())}
    res = prog.solve({"mip_rel_gap": 1e-9, "disp": False, **limit})
    status = {0: "optimal", 1: "time_limit", 2: "infeasible"}.get(res.status, res.message)
    if res.x is not None and -res.fun >= best[0]:
        idx = res.x[x].argmax(axis=0)
        taken = res.x[steps].sum(axis=1)[idx, np.arange(n_sen)]
        best = (-res.fun, idx, np.clip(taken, 0 if norm else instance.s_min,
                                       np.inf if norm else instance.s_max))
    elapsed, dual = time.perf_counter() - start, getattr(res, "mip_dual_bound", None)
    logger.debug("slot N=%d R=%d: %s in %.1f ms, %d of %d counts kept", instance.num_uavs, n_sen,
                 status, 1e3 * elapsed, keep.sum(), keep.size)
    dual = -dual if dual is not None and np.isfinite(dual) else bound.max(1).min()  # or the UBs
    return SlotSolution(best[1], best[2], float(best[0]), status, elapsed,
                        float(np.fmax(dual, bound[~keep].max(initial=-np.inf))))
