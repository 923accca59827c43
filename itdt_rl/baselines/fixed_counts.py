"""The slot's program with every UAV's task count fixed (the leaves of the count search).

:class:`FixedCountProgram` holds one HiGHS model (and its LP relaxation) whose costs and
row bounds are set per count vector; ``docs/optimum.md`` ("Branching on the counts")
writes it out, and :mod:`itdt_rl.baselines.count_search` calls it.
"""
from __future__ import annotations

import highspy
import numpy as np

from itdt_rl.baselines.slot_program import SlotInstance, _Program


def slack(value: float) -> float:
    """The tolerance below which two objective values count as equal.

    >>> slack(2e9), slack(0.5), slack(-np.inf)
    (2.0, 1e-09, 0.0)
    """
    return 1e-9 * max(1.0, abs(value)) if np.isfinite(value) else 0.0


class FixedCountProgram:
    """The slot's MILP with every UAV's task count fixed, one HiGHS model for all counts.

    Variables x[n, r] (binary), steps S[n, r], lateness e[n] (and F[n, r] for the
    ``normalized`` allocation, p[r] if F_min > 0). With k_n fixed the objective
    ``sum phi1 F - sum_n k_n (phi2 D_n + e_n) - sum p`` is linear, so a new count vector
    only changes costs and row bounds (``docs/optimum.md``, "Branching on the counts").

    Args:
        instance: the slot (delay ``"makespan"``).

    >>> inst = SlotInstance([[1e5] * 2] * 2, [0.0] * 2, [100.0] * 2, [500.0] * 2, [100.0] * 2)
    >>> value, uav_index, duals = FixedCountProgram(inst).solve((1, 1))
    >>> round(value, 6), sorted(uav_index.tolist())  # 2 * (100 - 5 * 500 / 100)
    (150.0, [0, 1])
    """

    def __init__(self, instance: SlotInstance) -> None:
        inst, prog, inf = instance, _Program(), np.inf
        n_uav, n_sen, shape, f = inst.num_uavs, inst.num_sensors, inst.rate.shape, inst.frequency
        norm, (phi1, _, dmax) = inst.allocation == "normalized", inst._weights
        self.instance, self._norm = inst, norm
        self._x = prog.var(shape, 0, 1, integer=True)
        self._steps = prog.var(shape, 0, inst.step_budget if norm else inst.s_max)
        self._late = prog.var((n_uav,), 0, inf)
        prog.add([(self._x.T, 1.0)], 1, 1, reduce=True)  # C1
        self._count_rows = np.arange(prog.rows, prog.rows + n_uav)
        prog.add([(self._x, 1.0)], 0, 0, reduce=True)  # sum_r x = k_n (set per solve)
        prog.add([(self._steps, 1.0), (self._x, -(inst.step_budget if norm else inst.s_max))],
                 -inf, 0)
        if norm:  # F <= slope S; sum_r S = S_n [k_n > 0] (set per solve)
            fidelity = prog.var(shape, 0, inst.f_max, -phi1)
            prog.add([(fidelity, 1.0), (self._steps, -inst.slope)], -inf, 0)
            self._budget_rows = np.arange(prog.rows, prog.rows + n_uav)
            prog.add([(self._steps, 1.0)], 0, 0, reduce=True)
            fid_terms, inference = [(fidelity.T, 1.0)], []
        else:  # S_min x <= S; C3; F = slope (S - S_min x)
            if inst.s_min > 0:
                prog.add([(self._steps, 1.0), (self._x, -inst.s_min)], 0, inf)
            prog.add([(self._steps, 1.0)], -inf, inst.step_budget, reduce=True)
            fid_terms = [(self._steps.T, inst.slope[:, None]),
                         (self._x.T, -(inst.slope * inst.s_min)[:, None])]
            inference = [(self._steps, -1.0 / f[:, None])]
        self._deadline_rows = np.arange(prog.rows, prog.rows + n_uav)
        prog.add([(self._late[:, None], 1.0), (self._x, -inst.transmit_time)] + inference,
                 -dmax, inf, reduce=True)  # e_n >= D_n - D^max
        if inst.f_min > 0:  # p_r >= F_min - F_r
            prog.add([(prog.var((n_sen, 1), 0, inf, 1.0), 1.0)] + fid_terms, inst.f_min, inf,
                     True)
        (lb, ub, cost, integ), (row, col, val, rlb, rub) = prog.arrays()
        self._cost, self._row_lower, self._row_upper = cost, rlb, rub
        model = (prog.size, prog.rows, lb, ub, cost, row, col, val, rlb, rub)
        # The LP relaxation first (warm-started from the last vector's basis): it bounds the
        # vector, and is often integral; the MILP only runs where it is not.
        self._relaxation, self._program = _highs_model(*model), _highs_model(*model, integ)

    def solve(self, counts, cutoff: float = -np.inf):
        """(objective, n(r), duals) of the best decision with these counts.

        ``objective`` is -inf and n(r) None where no decision with these counts beats
        ``cutoff`` (or none is feasible). ``duals`` are the C1 row duals of the LP
        relaxation (multipliers for :class:`LevelBounds`), None where it was cut off."""
        inst, k = self.instance, np.asarray(counts, dtype=np.float64)
        phi1, phi2 = inst.phi_fidelity, inst.phi_delay
        cost = self._cost.copy()
        t, f = inst.transmit_time, inst.frequency[:, None]
        cost[self._x.ravel()] = (k[:, None] * phi2 * t + (0.0 if self._norm else phi1 * (
            inst.slope * inst.s_min))).ravel()
        if not self._norm:
            cost[self._steps.ravel()] = (k[:, None] * phi2 / f - phi1 * inst.slope).ravel()
        cost[self._late] = k
        lower, upper = self._row_lower.copy(), self._row_upper.copy()
        lower[self._count_rows] = upper[self._count_rows] = k
        offset = 0.0
        if self._norm:  # an active UAV spends exactly S_n: constant delay S_n / f_n
            active = (k > 0) * inst.step_budget
            lower[self._budget_rows] = upper[self._budget_rows] = active
            lower[self._deadline_rows] += active / inst.frequency
            offset = float(phi2 * (k * active / inst.frequency).sum())
        duals = None
        for highs in (self._relaxation, self._program):
            highs.changeColsCost(cost.size, np.arange(cost.size, dtype=np.int32), cost)
            highs.changeRowsBounds(lower.size, np.arange(lower.size, dtype=np.int32), lower,
                                   upper)
            highs.setOptionValue("objective_bound", float(-cutoff - offset + slack(cutoff))
                                 if np.isfinite(cutoff) else np.inf)  # only above cutoff
            highs.run()
            if highs.getModelStatus() != highspy.HighsModelStatus.kOptimal:
                return -np.inf, None, duals  # infeasible, or nothing above the cutoff
            solution = highs.getSolution()
            x = np.asarray(solution.col_value)[self._x]
            if duals is None:  # max problem: lambda = -(dual of the min problem's C1 rows)
                duals = -np.asarray(solution.row_dual)[:inst.num_sensors]
            if np.all(np.abs(x - np.round(x)) <= 1e-7):
                break  # the relaxation's optimum is integral, hence the MILP's
        value = -highs.getInfo().objective_function_value - offset
        return (value, x.argmax(0), duals) if value > cutoff else (-np.inf, None, duals)


def _highs_model(n_col, n_row, lb, ub, cost, row, col, val, rlb, rub, integ=None):
    """A silent HiGHS instance holding the (MI)LP given in coordinate form."""
    order, highs_options = np.lexsort((row, col)), {"mip_rel_gap": 1e-9, "threads": 1}
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = n_col, n_row
    lp.col_cost_, lp.col_lower_, lp.col_upper_ = cost, lb, ub
    lp.row_lower_, lp.row_upper_ = rlb, rub
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = np.searchsorted(col[order], np.arange(n_col + 1)).astype(np.int32)
    lp.a_matrix_.index_ = row[order].astype(np.int32)
    lp.a_matrix_.value_ = val[order]
    if integ is not None:
        lp.integrality_ = [highspy.HighsVarType(int(i)) for i in integ]
        highs_options["presolve"] = "off"  # about 20 % faster on these small programs
    highs = highspy.Highs()
    highs.silent()
    for name, value in highs_options.items():
        highs.setOptionValue(name, value)
    highs.passModel(lp)
    return highs
