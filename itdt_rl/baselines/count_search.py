"""The exact per-slot optimum for the makespan delay by a best-first search over task counts.

With the makespan delay a UAV's cost is ``k_n h(D_n)``: the product of its number of tasks
and its makespan. Once every count k_n is fixed, the slot is a transportation problem with
one convex deadline term per UAV, whose LP relaxation is nearly integral; mixing counts
is what makes the single program hard (its root gap is 1-7 % on default slots). So
:func:`solve_by_counts` branches on the count vector first:

1. Lagrangian bounds (:class:`LevelBounds`): pricing each sensor at lambda_r, every UAV n
   with m tasks is worth at most ``A_n(m)`` (the m best tasks at bang-bang steps), so a
   count vector k is worth at most ``sum(lambda) + sum_n A_n(k_n)``;
   :func:`improve_multipliers` lowers these bounds by Polyak subgradient steps.
2. :class:`CountSearch` hands out the count vectors best-first (a max-plus bound on the
   UAVs not yet given a count), in decreasing order of the bound.
3. :class:`~itdt_rl.baselines.fixed_counts.FixedCountProgram` solves each vector's
   compact program with HiGHS; the duals of its LP relaxation are new multipliers, whose
   bound table tightens the search from then on.

The search stops when the next vector's bound is no better than the best decision found:
every decision not examined is then provably no better, so the result is exact.
``docs/optimum.md`` derives the bounds.
"""
from __future__ import annotations

import heapq
import time

import numpy as np
from scipy.optimize import linprog

from itdt_rl.baselines.fixed_counts import FixedCountProgram, slack
from itdt_rl.baselines.slot_program import (
    SlotInstance,
    SlotSolution,
    best_steps,
    evaluate_assignment,
)

_MAX_TABLES = 64  # fixed-count LP multipliers kept as extra bounds per slot


class LevelBounds:
    """Lagrangian upper bounds on the value of every UAV at every task count (makespan).

    For multipliers lambda (one per sensor) and any nu in [0, m], a UAV n with a task set J
    of m tasks satisfies ``V_n(J) - sum_J lambda <= A_n(m)``, the sum of the m largest
    ``w_nr = max_S [phi1 F(S) - (m phi2 + nu)(t_nr + S / f_n)] - lambda_r`` (S at S_min or
    S_max) plus ``nu D^max`` (``normalized``: F = F_max and the constant S_n / f_n). The
    F_min penalty and C3 are dropped, which only loosens the bound.

    Args:
        instance: the slot (its delay option must be ``"makespan"``).
        grid: how many nu = c m, c evenly in [0, 1], each (n, m) takes the best of.

    >>> inst = SlotInstance([[1e5, 1e5]], [0.0, 0.0], [100.0], [500.0] * 2, [100.0, 200.0])
    >>> values = LevelBounds(inst).values(np.zeros(2))
    >>> values.round(6).tolist()  # m=1: 200 - 5*5 = 175; m=2: 100 + 200 - 2*5*10 = 200
    [[0.0, 175.0, 200.0]]
    """

    def __init__(self, instance: SlotInstance, grid: int = 9) -> None:
        inst, n_sen, nu_grid = instance, instance.num_sensors, np.linspace(0.0, 1.0, grid)
        self.num_uavs, self.num_sensors = inst.num_uavs, n_sen
        if inst.allocation == "normalized":
            gain, dur = inst.phi_fidelity * inst.f_max[:, None], inst.transmit_time[..., None]
            const = inst.step_budget / inst.frequency
        else:
            cand = np.stack([np.full(n_sen, inst.s_min), inst.s_max], 1)
            gain = inst.phi_fidelity * inst.slope[:, None] * (cand - inst.s_min)
            dur = inst.transmit_time[..., None] + cand / inst.frequency[:, None, None]
            const = np.zeros(inst.num_uavs)
        m = np.arange(1.0, n_sen + 1)
        price = inst.phi_delay * m + nu_grid[:, None] * m  # [grid, m]: m phi2 + nu
        # base[c, n, m, r] = max_S (gain - price dur); offset[c, n, m] = nu D^max - price c_n
        self._base = (gain - price[:, None, :, None, None] * dur[:, None]).max(-1)
        self._offset = (nu_grid[:, None] * m * inst.deadline)[:, None] - price[:, None] * const[
            :, None]
        self._shift = np.arange(n_sen + 1)[:, None] - np.arange(n_sen + 1)

    def _levels(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(w [grid, N, m, R], A_n(m) [N, R+1], the best grid index [N, m]) at lam."""
        w, diag = self._base - lam, np.arange(self.num_sensors)
        top = np.cumsum(-np.sort(-w, axis=-1), -1)
        level = top[..., diag, diag] + self._offset  # [grid, N, m]: the m best of level m
        best = level.argmin(0)
        value = np.concatenate([np.zeros((self.num_uavs, 1)),
                                np.take_along_axis(level, best[None], 0)[0]], 1)
        return w, value, best

    def values(self, lam: np.ndarray) -> np.ndarray:
        """``[N, R+1]`` A_n(m) at multipliers lam (m = 0: 0)."""
        return self._levels(lam)[1]

    def _convolve(self, acc: np.ndarray, value: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Max-plus convolution: ``out[j] = max_k acc[j - k] + value[k]`` and its argmax k."""
        shift = self._shift
        table = np.where(shift >= 0, acc[np.clip(shift, 0, None)] + value, -np.inf)
        return table.max(1), table.argmax(1)

    def dual(self, lam: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """(bound on the slot, a subgradient in lambda, :meth:`values`) at multipliers lam."""
        w, value, best = self._levels(lam)
        acc, choices = np.r_[0.0, np.full(self.num_sensors, -np.inf)], []
        for row in value:
            acc, choice = self._convolve(acc, row)
            choices.append(choice)
        grad, left = np.ones(self.num_sensors), self.num_sensors
        for n in reversed(range(self.num_uavs)):  # back-track the best count vector
            k = choices[n][left]
            if k:  # its k best tasks at level k leave the sensors' sum
                row = w[best[n, k - 1], n, k - 1]
                grad[np.argpartition(-row, k - 1)[:k]] -= 1.0
            left -= k
        return float(lam.sum() + acc[-1]), grad, value

    def pair_bounds(self, lam: np.ndarray, value: np.ndarray | None = None) -> np.ndarray:
        """``[N, R+1]`` bounds on every decision that gives UAV n exactly m tasks."""
        value = self.values(lam) if value is None else value
        out = np.empty_like(value)
        for n in range(self.num_uavs):
            acc = np.r_[0.0, np.full(self.num_sensors, -np.inf)]
            for row in np.delete(value, n, axis=0):
                acc = self._convolve(acc, row)[0]
            out[n] = value[n] + acc[::-1]
        return out + lam.sum()


def improve_multipliers(bounds: LevelBounds, lam: np.ndarray, target: float,
                        iterations: int = 30) -> tuple[np.ndarray, np.ndarray, float]:
    """Polyak subgradient steps on lambda towards ``target`` (a known decision's value).

    Returns the best (multipliers, :meth:`LevelBounds.values`, bound) seen; stops early
    once the bound is within 1e-9 of the target (the target is then optimal).

    >>> inst = SlotInstance([[1e5, 1e5]] * 2, [0.0, 0.0], [100.0] * 2, [500.0] * 2, [100.0] * 2)
    >>> lam, _, bound = improve_multipliers(LevelBounds(inst), np.zeros(2), target=150.0)
    >>> round(bound, 6)  # one task per UAV: 2 * (100 - 25), reached exactly
    150.0
    """
    best, scale, stale = (lam, None, np.inf), 1.0, 0
    for _ in range(iterations):
        bound, grad, value = bounds.dual(lam)
        if bound < best[2]:
            best, stale = (lam, value, bound), 0
        else:
            stale += 1
            scale, stale = (scale / 2, 0) if stale >= 4 else (scale, stale)
        gap = bound - target
        if gap <= 1e-9 * max(1.0, abs(target)) or not grad.any():
            break
        lam = lam - scale * gap / (grad @ grad) * grad
    return best


class CountSearch:
    """Count vectors k (sum R) by decreasing upper bound, one at a time (best-first).

    Each bound table ``value [N, R+1]`` with its offset bounds a vector by ``offset + sum_n
    value[n, k_n]``; a vector's bound is the smallest over the tables, and a partial vector
    (the counts of the first UAVs) is ranked by the smallest over the tables of its sum
    plus the max-plus best of the remaining UAVs. That never underestimates a completion,
    so the full vectors come out in decreasing order of their bound. Tables added later
    (:meth:`add_bound`) tighten the search from then on: a node ranked with fewer tables is
    re-ranked when it comes up. ``-inf`` entries are never used. The caller passes its
    current threshold to each :meth:`pop`, so what cannot reach it is dropped.

    Args:
        value: ``[N, R+1]`` the bound of UAV n with m tasks. offset: added to every sum.

    >>> search = CountSearch(np.array([[0.0, 5.0, 1.0], [0.0, 4.0, 3.0]]))
    >>> search.pop(2.0)
    (9.0, (1, 1))
    >>> search.add_bound(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 2.5]]))  # (0, 2) <= 2.5
    >>> search.pop(2.0), search.pop(2.6)
    ((2.5, (0, 2)), None)
    """

    def __init__(self, value: np.ndarray, offset: float = 0.0) -> None:
        self._offsets, self._values, self._suffixes = [], [], []
        self.add_bound(value, offset)
        self._heap = [(-float(self._offsets[0] + self._suffixes[0][0, -1]), 1, ())]

    def add_bound(self, value: np.ndarray, offset: float = 0.0) -> None:
        """Adds the bound ``offset + sum_n value[n, k_n]`` (any valid one tightens)."""
        width = value.shape[1]
        suffix = [np.r_[0.0, np.full(width - 1, -np.inf)]]  # best of the last UAVs
        shift = np.arange(width)[:, None] - np.arange(width)
        for row in value[::-1]:
            table = np.where(shift >= 0, suffix[-1][np.clip(shift, 0, None)] + row, -np.inf)
            suffix.append(table.max(1))
        self._offsets.append(float(offset))
        self._values.append(value)
        self._suffixes.append(np.array(suffix[::-1]))  # [n, j]: UAVs n.. with j tasks
        self._all = (np.array(self._offsets), np.stack(self._values), np.stack(self._suffixes))

    def _children(self, counts: tuple[int, ...]) -> np.ndarray:
        """The bounds of ``counts + (k,)`` for k = 0 .. the tasks left."""
        offsets, values, suffixes = self._all
        n, left = len(counts), values.shape[2] - 1 - sum(counts)
        acc = offsets + values[:, np.arange(n), list(counts)].sum(1)
        k = np.arange(left + 1)
        return (acc[:, None] + values[:, n, k] + suffixes[:, n + 1, left - k]).min(0)

    def _rank(self, counts: tuple[int, ...]) -> float:
        """The bound of a (partial) vector with every table."""
        return float(self._children(counts[:-1])[counts[-1]] if counts else
                     self._children(()).max())

    def pop(self, threshold: float) -> tuple[float, tuple[int, ...]] | None:
        """The next vector whose bound exceeds ``threshold`` (None: there is none)."""
        heap, n_uav, n_tables = self._heap, len(self._values[0]), len(self._offsets)
        while heap and -heap[0][0] > threshold:
            priority, ranked_with, counts = heapq.heappop(heap)
            if ranked_with < n_tables:  # re-rank with the tables added since
                bound = min(self._rank(counts), -priority)
                heapq.heappush(heap, (-bound, n_tables, counts))
                continue
            if len(counts) == n_uav:
                return -priority, counts
            bound = self._children(counts)
            for k in np.flatnonzero(bound > threshold):  # finite, and above the threshold
                heapq.heappush(heap, (-float(bound[k]), n_tables, counts + (int(k),)))
        return None


def transportation_incumbent(instance: SlotInstance, bounds: LevelBounds | None = None):
    """A good decision and multipliers from transportation LPs at guessed counts.

    Each round gives every UAV a count, prices the tasks with bang-bang steps at that count
    and solves the transportation LP (every sensor once, UAV n takes k_n); its row duals are
    multipliers for :class:`LevelBounds`, and the counts move to the best of the bounds (up
    to 4 rounds). Returns ((value, n(r), steps), the smallest pair bounds seen, the
    multipliers of the smallest overall bound).

    >>> inst = SlotInstance([[1e5] * 2] * 2, [0.0] * 2, [100.0] * 2, [500.0] * 2, [100.0] * 2)
    >>> (value, uav_index, steps), _, _ = transportation_incumbent(inst)
    >>> value, sorted(uav_index.tolist()), steps.tolist()
    (150.0, [0, 1], [500.0, 500.0])
    """
    inst, bounds = instance, bounds or LevelBounds(instance)
    n_uav, n_sen, f = inst.num_uavs, inst.num_sensors, inst.frequency[:, None]
    count = np.full(n_uav, n_sen // n_uav) + (np.arange(n_uav) < n_sen % n_uav)
    late, best, pair, lam_best = np.ones(n_uav), (-np.inf, None, None), np.inf, (np.inf, None)
    rows = np.vstack([np.tile(np.eye(n_sen), n_uav), np.kron(np.eye(n_uav), np.ones(n_sen))])
    for _ in range(4):
        coef, steps = ((inst.phi_delay + late) * count)[:, None], 0.0
        if inst.allocation == "clipped":  # bang-bang steps at this count
            steps = np.where(inst.phi_fidelity * inst.slope * f > coef, inst.s_max, inst.s_min)
        value = inst.phi_fidelity * inst.slope * (steps - inst.s_min) - coef * (
            inst.transmit_time + steps / f)
        res = linprog(-value.ravel(), A_eq=rows, b_eq=np.r_[np.ones(n_sen), count], bounds=(0, 1))
        idx, lam = res.x.reshape(n_uav, n_sen).argmax(0), -res.eqlin.marginals[:n_sen]
        table = bounds.pair_bounds(lam)
        pair, lam_best = np.minimum(pair, table), min(lam_best, (table.max(), tuple(lam)))
        steps = best_steps(inst, idx)
        found = -np.inf if steps is None else evaluate_assignment(inst, idx, steps)
        if found > best[0]:
            best = (found, idx, steps)
        if pair.argmax(1).sum() != n_sen or np.array_equal(pair.argmax(1), count):
            break
        count = pair.argmax(1)
        late = np.bincount(idx, inst.transmit_time[idx, np.arange(n_sen)] + (
            0.0 if steps is None else steps) / inst.frequency[idx], n_uav) > inst.deadline
    return best, pair, np.array(lam_best[1])


def solve_by_counts(instance: SlotInstance, *, time_limit: float | None = None) -> SlotSolution:
    """The exact optimum of a makespan slot by the best-first search over count vectors.

    Args:
        instance: the slot (delay ``"makespan"``, either allocation).
        time_limit: seconds, checked before each count vector; when reached, the best
            decision so far with status ``"time_limit"`` and the bound of the first count
            vector not examined.

    >>> inst = SlotInstance([[1e5] * 2] * 2, [0.0] * 2, [100.0] * 2, [500.0] * 2, [100.0] * 2)
    >>> sol = solve_by_counts(inst)
    >>> sorted(sol.uav_index.tolist()), round(sol.objective, 6), sol.status, round(sol.bound, 6)
    ([0, 1], 150.0, 'optimal', 150.0)
    """
    if instance.delay != "makespan":
        raise ValueError(f"solve_by_counts needs delay 'makespan', got {instance.delay!r}")
    # Multipliers from a coarse nu grid (fast steps), the final bounds from a fine one.
    start, coarse, fine = time.perf_counter(), LevelBounds(instance, 3), LevelBounds(instance)
    (best, idx, _), pair, lam = transportation_incumbent(instance, coarse)
    lam = improve_multipliers(coarse, lam, best if np.isfinite(best) else 0.0)[0]
    value = fine.values(lam)
    pair = np.minimum(pair, fine.pair_bounds(lam, value))
    value = np.where(pair < best - slack(best), -np.inf, value)  # counts proven worse
    search, program, status, bound = CountSearch(value, lam.sum()), None, "optimal", -np.inf
    tables = 0  # bound tables added from fixed-count LPs
    while (popped := search.pop(best + slack(best))) is not None:
        vector_bound, counts = popped
        if time_limit is not None and time.perf_counter() - start > time_limit:
            status, bound = "time_limit", vector_bound
            break
        program = program or FixedCountProgram(instance)
        found, assignment, duals = program.solve(counts, cutoff=best)
        if found > best:
            best, idx = found, assignment
        if duals is not None and tables < _MAX_TABLES:  # a fixed-count LP's multipliers
            search.add_bound(coarse.values(duals), duals.sum())
            tables += 1
    elapsed = time.perf_counter() - start
    if idx is None:  # no decision satisfies C3 (or none was found in time)
        n_sen, status = instance.num_sensors, "infeasible" if status == "optimal" else status
        return SlotSolution(np.full(n_sen, -1), np.full(n_sen, np.nan), -np.inf, status,
                            elapsed, -np.inf if status == "infeasible" else bound)
    steps = best_steps(instance, idx)
    best = evaluate_assignment(instance, idx, steps)  # exact, the solver's up to tolerances
    return SlotSolution(idx, steps, best, status, elapsed, float(max(bound, best)))
