"""The exact per-slot optimum of the ITDT model as a mixed-integer program (HiGHS).

One slot of one environment (spec steps 3-7) is the program
``max_{n(.), S} sum_r (phi1 F_r - phi2 D_r - rho_r)`` over the offloading n(r) and the
inference steps S_r. :func:`solve_slot` solves it exactly with HiGHS
(:func:`scipy.optimize.milp`); :func:`enumerate_slot` checks it on tiny slots by
enumerating every assignment with the analytic best steps of :func:`best_steps`. The
formulation and its proofs are in ``docs/optimum.md``. Pure numpy/scipy: no torch.
"""
from __future__ import annotations

import itertools
import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import csr_array

logger = logging.getLogger(__name__)

ALLOCATIONS = ("clipped", "normalized")
DELAYS = ("makespan", "per_task")
MAX_ASSIGNMENTS = 200_000


def rate_at_distance(distance, *, bandwidth: float = 50e3, transmit_power: float = 0.1,
                     channel_gain_db: float = -50.0, noise_power_dbm: float = -100.0) -> np.ndarray:
    """Spec step 5: ``R = B log2(1 + P h0 d^-2 / sigma0^2)`` (bits/s) at 3-D distance d (m).

    Examples:
        >>> round(float(rate_at_distance(100.0)))  # 50e3 log2(1 + 0.1 * 1e-5 / 100**2 / 1e-13)
        498361
    """
    d = np.asarray(distance, dtype=np.float64)
    gain = 10.0 ** (channel_gain_db / 10.0) * d**-2.0
    noise = 10.0 ** ((noise_power_dbm - 30.0) / 10.0)
    return bandwidth * np.log2(1.0 + transmit_power * gain / noise)


@dataclass(frozen=True)
class SlotInstance:
    """One slot of one environment: everything the per-slot program needs (SI units).

    Args:
        rate: ``[N, R]`` rate R_{n,r} of sensor r to UAV n (bits/s), precomputed.
        data_bits: ``[R]`` s_r of the slot (bits).
        frequency: ``[N]`` f_n (steps/s).
        s_max: ``[R]`` S_r^max.
        f_max: ``[R]`` F_r^max.
        s_min: S^min; f_min: F^min; step_budget: S_n (C3); phi_fidelity: phi1;
            phi_delay: phi2; deadline: D^max (s).
        allocation: ``"clipped"`` (S_min <= S_r <= S_max_r, sum <= S_n) or
            ``"normalized"`` (eq. 20: a UAV with tasks spends exactly S_n, S_r >= 0).
        delay: ``"makespan"`` (D_r = D_n(r), eq. 12) or ``"per_task"``.

    Examples:
        >>> inst = SlotInstance(rate=[[1e5, 2e5]], data_bits=[1e5, 0.0], frequency=[100.0],
        ...                     s_max=[500.0, 500.0], f_max=[100.0, 100.0])
        >>> inst.num_uavs, inst.num_sensors, inst.transmit_time.tolist()
        (1, 2, [[1.0, 0.0]])
    """

    rate: np.ndarray
    data_bits: np.ndarray
    frequency: np.ndarray
    s_max: np.ndarray
    f_max: np.ndarray
    s_min: float = 0.0
    f_min: float = 0.0
    step_budget: float = 1e6
    phi_fidelity: float = 1.0
    phi_delay: float = 5.0
    deadline: float = 10.0
    allocation: str = "clipped"
    delay: str = "makespan"

    def __post_init__(self) -> None:
        for name in ("rate", "data_bits", "frequency", "s_max", "f_max"):
            arr = np.array(getattr(self, name), dtype=np.float64)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be finite, got {arr}")
        if self.rate.ndim != 2 or self.rate.size == 0:
            raise ValueError(f"rate must be a non-empty [N, R] array, got shape {self.rate.shape}")
        n, r = self.rate.shape
        for name, size in (("data_bits", r), ("frequency", n), ("s_max", r), ("f_max", r)):
            if getattr(self, name).shape != (size,):
                raise ValueError(f"{name} must have shape ({size},), got {getattr(self, name).shape}")
        checks = (("rate", self.rate, 0.0, False), ("frequency", self.frequency, 0.0, False),
                  ("data_bits", self.data_bits, 0.0, True), ("f_max", self.f_max, 0.0, True),
                  ("s_max", self.s_max, self.s_min, False))
        for name, arr, low, closed in checks:
            if np.any(arr < low) or (not closed and np.any(arr == low)):
                raise ValueError(f"{name} must be {'>=' if closed else '>'} {low}, got {arr}")
        for name in ("s_min", "f_min", "step_budget", "phi_fidelity", "phi_delay", "deadline"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0) or (name == "step_budget" and value == 0):
                raise ValueError(f"{name} must be finite and {'>' if name == 'step_budget' else '>='} 0, "
                                 f"got {value}")
        if self.allocation not in ALLOCATIONS:
            raise ValueError(f"allocation must be one of {ALLOCATIONS}, got {self.allocation!r}")
        if self.delay not in DELAYS:
            raise ValueError(f"delay must be one of {DELAYS}, got {self.delay!r}")

    @property
    def num_uavs(self) -> int:
        """N."""
        return self.rate.shape[0]

    @property
    def num_sensors(self) -> int:
        """R."""
        return self.rate.shape[1]

    @property
    def transmit_time(self) -> np.ndarray:
        """``[N, R]`` D^trans of sensor r if offloaded to UAV n: s_r / R_{n,r} (s)."""
        return self.data_bits[None, :] / self.rate

    @property
    def slope(self) -> np.ndarray:
        """``[R]`` fidelity per step F_max_r / (S_max_r - S_min)."""
        return self.f_max / (self.s_max - self.s_min)

    def with_rate(self, rate) -> SlotInstance:
        """The same slot with other rates (scalar or ``[N, R]``), e.g. the upper bound.

        Examples:
            >>> inst = SlotInstance(rate=[[1e5]], data_bits=[1e5], frequency=[100.0],
            ...                     s_max=[500.0], f_max=[100.0])
            >>> inst.with_rate(2e5).transmit_time.tolist()
            [[0.5]]
        """
        return replace(self, rate=np.broadcast_to(np.asarray(rate, np.float64), self.rate.shape))


@dataclass(frozen=True)
class SlotSolution:
    """A solved slot: the decision, its objective and how it was found.

    Attributes:
        uav_index: ``[R]`` n(r) (``-1`` where no solution was found).
        steps: ``[R]`` S~_r.
        objective: the program's objective (utility minus penalties) of the decision.
        status: ``"optimal"``, ``"time_limit"``, ``"infeasible"`` or HiGHS's message.
        solve_time: wall time (s).
        bound: the best proven upper bound on the objective (nan where unknown).

    Examples:
        >>> SlotSolution(np.array([0]), np.array([1.0]), 2.0, "optimal", 0.1).bound
        nan
    """

    uav_index: np.ndarray
    steps: np.ndarray
    objective: float
    status: str
    solve_time: float
    bound: float = field(default=float("nan"))


def _parts(inst: SlotInstance, uav_index, steps):
    """Fidelity F_r, delay D_r and the objective terms of a decision (vectors [R])."""
    idx = np.asarray(uav_index)
    s = np.asarray(steps, dtype=np.float64)
    if idx.shape != (inst.num_sensors,) or s.shape != idx.shape:
        raise ValueError(f"uav_index and steps must have shape ({inst.num_sensors},), "
                         f"got {idx.shape} and {s.shape}")
    if not np.issubdtype(idx.dtype, np.integer) or np.any((idx < 0) | (idx >= inst.num_uavs)):
        raise ValueError(f"uav_index must be integers in [0, {inst.num_uavs}), got {idx}")
    return _terms(inst, idx, np.arange(idx.size), s)


def _terms(inst: SlotInstance, idx: np.ndarray, cols: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Objective terms of sensors ``cols`` on UAVs ``idx`` with steps s (others absent)."""
    fid = inst.f_max[cols] * np.clip((s - inst.s_min) / (inst.s_max[cols] - inst.s_min), 0.0, 1.0)
    task = inst.data_bits[cols] / inst.rate[idx, cols] + s / inst.frequency[idx]
    if inst.delay == "makespan":
        task = np.bincount(idx, weights=task, minlength=inst.num_uavs)[idx]
    penalty = np.maximum(task - inst.deadline, 0.0) + np.maximum(inst.f_min - fid, 0.0)
    return inst.phi_fidelity * fid - inst.phi_delay * task - penalty


def evaluate_assignment(instance: SlotInstance, uav_index, steps) -> float:
    """The spec's objective of one slot, ``U - sum_r rho_r``, for offloading n(r) and steps S~_r.

    Args:
        instance: the slot.
        uav_index: ``[R]`` ints, n(r) (every task is offloaded: C1 with equality).
        steps: ``[R]`` S~_r (taken as given; see :func:`is_feasible` for C3).

    Examples:
        >>> inst = SlotInstance(rate=[[1e5, 1e5]], data_bits=[1e5, 1e5], frequency=[100.0],
        ...                     s_max=[500.0, 500.0], f_max=[100.0, 100.0])
        >>> evaluate_assignment(inst, [0, 0], [100.0, 0.0])  # F=20+0, D_n=1+1+1=3 for both
        -10.0
    """
    return float(_parts(instance, uav_index, steps).sum())


def is_feasible(instance: SlotInstance, uav_index, steps, *, tol: float = 1e-6) -> bool:
    """Whether steps lie in the program's domain: C3 and the allocation option's box.

    Examples:
        >>> inst = SlotInstance(rate=[[1e5]], data_bits=[0.0], frequency=[100.0],
        ...                     s_max=[500.0], f_max=[100.0], step_budget=300.0)
        >>> is_feasible(inst, [0], [300.0]), is_feasible(inst, [0], [400.0])
        (True, False)
    """
    idx, s = np.asarray(uav_index), np.asarray(steps, dtype=np.float64)
    used = np.bincount(idx, weights=s, minlength=instance.num_uavs)
    slack = tol * max(1.0, instance.step_budget)
    if instance.allocation == "normalized":
        active = np.bincount(idx, minlength=instance.num_uavs) > 0
        return bool(np.all(s >= -tol) and np.all(np.abs(used[active] - instance.step_budget) <= slack))
    box = np.all(s >= instance.s_min - tol) and np.all(s <= instance.s_max + tol)
    return bool(box and np.all(used <= instance.step_budget + slack))


def _fill(segments, start: np.ndarray, budget: float, must_use: bool):
    """Greedy continuous knapsack: segments (task, length, slope) by slope, best first."""
    steps, left = start.copy(), budget
    for task, length, slope in sorted(segments, key=lambda seg: -seg[2]):  # stable sort
        if left <= 0.0 or (slope <= 0.0 and not must_use):
            break
        take = min(length, left)
        steps[task] += take
        left -= take
    return None if must_use and left > 1e-9 * max(1.0, budget) else steps


def _uav_steps(inst: SlotInstance, n: int, tasks: np.ndarray, active: np.ndarray):
    """Best steps of UAV n's tasks, all ``active`` (S >= S_min) or not (S in [0, S_min])."""
    k, f, phi1, phi2 = tasks.size, inst.frequency[n], inst.phi_fidelity, inst.phi_delay
    t = inst.transmit_time[n, tasks]
    norm, per_task = inst.allocation == "normalized", inst.delay == "per_task"
    start = np.where(active, inst.s_min, 0.0)
    budget = inst.step_budget - start.sum()
    if budget < 0.0:
        return None
    segments = []
    for j, r in enumerate(tasks):
        lo = start[j]
        hi = (np.inf if active[j] else inst.s_min) if norm else inst.s_max[r]
        s_fid = inst.s_min + inst.f_min / inst.slope[r] if inst.slope[r] > 0 else np.inf
        points = np.unique(np.clip([lo, s_fid, inst.s_max[r], f * (inst.deadline - t[j]), hi], lo, hi))
        for a, b in zip(points[:-1], points[1:]):
            mid = a + 1.0 if b == np.inf else 0.5 * (a + b)
            gain = inst.slope[r] * (phi1 + (mid < s_fid)) if active[j] and mid < inst.s_max[r] else 0.0
            if per_task:
                gain -= (phi2 + (mid > f * (inst.deadline - t[j]))) / f
            segments.append((j, b - a, gain))
    if per_task or norm:
        return _fill(segments, start, budget, must_use=norm)
    # makespan, clipped: V(sigma) = G(sigma) - k h(T0 + sigma / f) is concave in the total
    # sigma of extra steps; its maximum lies at a breakpoint of G or of h.
    order = sorted(segments, key=lambda seg: -seg[2])
    ends = np.concatenate([[0.0], np.cumsum([seg[1] for seg in order])])
    gains = np.concatenate([[0.0], np.cumsum([seg[1] * seg[2] for seg in order])])
    cap = min(budget, ends[-1])
    t0 = t.sum() + start.sum() / f
    cand = np.unique(np.clip(np.concatenate([ends, [cap, f * (inst.deadline - t0)]]), 0.0, cap))
    delay = t0 + cand / f
    value = np.interp(cand, ends, gains) - k * (phi2 * delay + np.maximum(delay - inst.deadline, 0.0))
    return _fill(segments, start, float(cand[np.argmax(value)]), must_use=True)


def _uav_best(inst: SlotInstance, n: int, tasks: np.ndarray):
    """(value, steps) of UAV n's best steps for its task set, or None if infeasible."""
    if inst.allocation == "normalized" and inst.s_min > 0.0:
        patterns = itertools.product((True, False), repeat=tasks.size)  # active subsets
    else:
        patterns = [(True,) * tasks.size]
    best = None
    for pattern in patterns:
        steps = _uav_steps(inst, n, tasks, np.array(pattern, dtype=bool))
        if steps is None:
            continue
        value = float(_terms(inst, np.full(tasks.size, n), tasks, steps).sum())
        if best is None or value > best[0]:
            best = (value, steps)
    return best


def best_steps(instance: SlotInstance, uav_index) -> np.ndarray | None:
    """The analytic optimal steps for a fixed offloading n(r) (None if C3 cannot hold).

    Per UAV the objective is concave piecewise linear in the steps (after fixing which
    tasks reach S_min under "normalized" with S_min > 0), so the optimum is a greedy fill
    of linear pieces by marginal value, stopped at a breakpoint (``docs/optimum.md``).

    Examples:
        >>> inst = SlotInstance(rate=[[1e5, 1e5]], data_bits=[0.0, 0.0], frequency=[100.0],
        ...                     s_max=[500.0, 500.0], f_max=[100.0, 200.0])
        >>> best_steps(inst, [0, 0]).tolist()  # marginal cost 2*5/100 = 0.1 < 0.2, 0.4
        [500.0, 500.0]
    """
    idx = np.asarray(uav_index)
    steps = np.zeros(instance.num_sensors)
    for n in range(instance.num_uavs):
        tasks = np.flatnonzero(idx == n)
        if tasks.size:
            best = _uav_best(instance, n, tasks)
            if best is None:
                return None
            steps[tasks] = best[1]
    return steps


def enumerate_slot(instance: SlotInstance) -> SlotSolution:
    """The optimum by brute force: every one of the N^R assignments, with :func:`best_steps`.

    Independent of the MILP: a UAV's best steps depend only on its own task set, so each
    (UAV, set) pair is solved once (analytically) and every assignment sums its UAVs.

    Raises:
        ValueError: if N^R exceeds ``MAX_ASSIGNMENTS`` (200000).

    Examples:
        >>> inst = SlotInstance(rate=[[1e5, 1e5], [1e5, 1e5]], data_bits=[0.0, 0.0],
        ...                     frequency=[100.0, 100.0], s_max=[500.0, 500.0],
        ...                     f_max=[100.0, 100.0])
        >>> sol = enumerate_slot(inst)  # one task per UAV: 2 * (100 - 5 * 5)
        >>> sol.uav_index.tolist(), sol.objective
        ([0, 1], 150.0)
    """
    n_uav, n_sen = instance.num_uavs, instance.num_sensors
    if n_uav**n_sen > MAX_ASSIGNMENTS:
        raise ValueError(f"N^R = {n_uav}^{n_sen} assignments exceed {MAX_ASSIGNMENTS}; too big")
    start = time.perf_counter()
    cache: dict[tuple[int, tuple[int, ...]], tuple[float, np.ndarray] | None] = {}
    best_value, best_idx = -np.inf, None
    for assignment in itertools.product(range(n_uav), repeat=n_sen):
        idx, value = np.array(assignment), 0.0
        for n in set(assignment):
            key = (n, tuple(np.flatnonzero(idx == n)))
            if key not in cache:
                cache[key] = _uav_best(instance, n, np.array(key[1]))
            if cache[key] is None:
                value = -np.inf
                break
            value += cache[key][0]
        if value > best_value:
            best_value, best_idx = value, idx
    elapsed = time.perf_counter() - start
    if best_idx is None:
        return SlotSolution(np.full(n_sen, -1), np.full(n_sen, np.nan), -np.inf, "infeasible", elapsed)
    steps = np.zeros(n_sen)
    for n in set(best_idx.tolist()):
        tasks = np.flatnonzero(best_idx == n)
        steps[tasks] = cache[(n, tuple(tasks))][1]
    return SlotSolution(best_idx, steps, float(best_value), "optimal", elapsed, float(best_value))


class _Program:
    """A MILP ``min c.x`` assembled from blocks of variables and rows (sparse, vectorised)."""

    def __init__(self) -> None:
        self.size, self.rows = 0, 0
        self.cols: list[list] = [[], [], [], []]  # lb, ub, cost, integrality
        self.entries: list[list] = [[], [], [], [], []]  # row, col, value, row lb, row ub

    def var(self, shape, lb, ub, cost=0.0, integer=False) -> np.ndarray:
        count = int(np.prod(shape))
        for store, value in zip(self.cols, (lb, ub, cost, float(integer))):
            store.append(np.broadcast_to(np.asarray(value, np.float64), shape).ravel())
        self.size += count
        return np.arange(self.size - count, self.size).reshape(shape)

    def add(self, terms, lb, ub, reduce: bool = False) -> None:
        """Rows ``lb <= sum_j coef[k, j] var[idx[k, j]] <= ub``: one per element of the first
        term's ``idx``, or with ``reduce`` one per element but summed over its last axis."""
        shape = np.shape(terms[0][0])
        count = int(np.prod(shape[:-1] if reduce else shape))
        for idx, coef in terms:
            idx = np.asarray(idx).reshape(count, -1)
            self.entries[0].append(np.broadcast_to(np.arange(count)[:, None] + self.rows, idx.shape).ravel())
            self.entries[1].append(idx.ravel())
            self.entries[2].append(np.broadcast_to(np.asarray(coef, np.float64).reshape(
                (count, -1) if np.ndim(coef) else (1, 1)), idx.shape).ravel())
        self.entries[3].append(np.broadcast_to(np.asarray(lb, np.float64), (count,)))
        self.entries[4].append(np.broadcast_to(np.asarray(ub, np.float64), (count,)))
        self.rows += count

    def solve(self, options: dict):
        lb, ub, cost, integ = (np.concatenate(c) for c in self.cols)
        row, col, val, rlb, rub = (np.concatenate(e) for e in self.entries)
        matrix = csr_array((val, (row, col)), shape=(self.rows, self.size))
        return milp(cost, integrality=integ, bounds=Bounds(lb, ub),
                    constraints=LinearConstraint(matrix, rlb, rub), options=options)


def _level_bounds(inst: SlotInstance) -> tuple[np.ndarray, np.ndarray]:
    """``[N, R]`` tight bounds L_{n,m} <= D_n <= U_{n,m} on the makespan of m = 1..R tasks."""
    t, f, budget = inst.transmit_time, inst.frequency[:, None], inst.step_budget
    t_hi = np.cumsum(-np.sort(-t, axis=1), axis=1)
    if inst.allocation == "normalized":
        return np.cumsum(np.sort(t, axis=1), axis=1) + budget / f, t_hi + budget / f
    low = np.cumsum(np.sort(t + inst.s_min / f, axis=1), axis=1)
    high = np.cumsum(-np.sort(-(t + inst.s_max[None, :] / f), axis=1), axis=1)
    return low, np.minimum(high, t_hi + budget / f)


def _build(inst: SlotInstance) -> tuple[_Program, np.ndarray, np.ndarray]:
    """The MILP of ``docs/optimum.md`` (minimising minus the objective); returns (x, S)."""
    n_uav, n_sen, inf = inst.num_uavs, inst.num_sensors, np.inf
    t, f, slope, budget = inst.transmit_time, inst.frequency[:, None], inst.slope, inst.step_budget
    phi1, phi2, dmax = inst.phi_fidelity, inst.phi_delay, inst.deadline
    norm, per_task = inst.allocation == "normalized", inst.delay == "per_task"
    shape, prog = (n_uav, n_sen), _Program()
    x_cost = phi2 * t if per_task else 0.0
    if not norm:  # F_r = slope_r (S_r - S_min): linear on the box S_min x <= S <= S_max x
        x_cost = x_cost + phi1 * slope * inst.s_min
    x = prog.var(shape, 0.0, 1.0, x_cost, integer=True)
    prog.add([(x.T, 1.0)], 1.0, 1.0, reduce=True)  # C1 with equality
    s_cost = phi2 / f if per_task else 0.0
    s_max = np.broadcast_to(inst.s_max, shape)
    if norm:
        steps = prog.var(shape, 0.0, budget, s_cost)
        fid = prog.var(shape, 0.0, np.broadcast_to(inst.f_max, shape), -phi1)
        on = x if inst.s_min == 0.0 else prog.var(shape, 0.0, 1.0, integer=True)
        if on is not x:  # on = 1: S >= S_min may give fidelity; on = 0: F = 0
            prog.add([(on, 1.0), (x, -1.0)], -inf, 0.0)
        prog.add([(steps, 1.0), (x, -budget)], -inf, 0.0)
        prog.add([(fid, 1.0), (on, -np.broadcast_to(inst.f_max, shape))], -inf, 0.0)
        prog.add([(fid, 1.0), (steps, -np.broadcast_to(slope, shape)),
                  (on, np.broadcast_to(slope * inst.s_min, shape))], -inf, 0.0)
        fid_terms = [(fid.T, 1.0)]
    else:
        steps = prog.var(shape, 0.0, s_max, s_cost - phi1 * slope)
        prog.add([(steps, 1.0), (x, -s_max)], -inf, 0.0)
        if inst.s_min > 0.0:
            prog.add([(steps, 1.0), (x, -inst.s_min)], 0.0, inf)
        if inst.s_max.sum() > budget:  # C3, unless no UAV can exceed it
            prog.add([(steps, 1.0)], -inf, budget, reduce=True)
        fid_terms = [(steps.T, np.broadcast_to(slope[:, None], (n_sen, n_uav))),
                     (x.T, np.broadcast_to(-(slope * inst.s_min)[:, None], (n_sen, n_uav)))]
    if inst.f_min > 0.0:  # p_r >= F_min - F_r
        prog.add([(prog.var((n_sen, 1), 0.0, inf, 1.0), 1.0)] + fid_terms, inst.f_min, inf, reduce=True)
    if per_task:
        if norm:  # y_n = 1 iff UAV n has a task; it then spends exactly S_n
            active = prog.var(n_uav, 0.0, 1.0, integer=True)
            prog.add([(x, 1.0), (np.broadcast_to(active[:, None], shape), -1.0)], -inf, 0.0)
            prog.add([(active[:, None], 1.0), (x, -1.0)], -inf, 0.0, reduce=True)
            prog.add([(steps, 1.0), (active[:, None], -budget)], 0.0, 0.0, reduce=True)
        late = prog.var(shape, 0.0, inf, 1.0)  # e_{n,r} >= t x + S / f - D^max x
        prog.add([(late, 1.0), (x, dmax - t), (steps, np.broadcast_to(-1.0 / f, shape))], 0.0, inf)
        return prog, x, steps
    # makespan: one-hot count u_{n,m}; D_{n,m} = D_n if k_n = m else 0 (disaggregation)
    count = np.arange(n_sen + 1, dtype=np.float64)
    low, high = _level_bounds(inst)
    level = np.broadcast_to(count[1:], shape)
    u = prog.var((n_uav, n_sen + 1), 0.0, 1.0, integer=True)
    prog.add([(u, 1.0)], 1.0, 1.0, reduce=True)
    prog.add([(u, np.broadcast_to(count, u.shape)), (x, -1.0)], 0.0, 0.0, reduce=True)
    span = prog.var(shape, 0.0, high, phi2 * level)
    prog.add([(span, 1.0), (u[:, 1:], -high)], -inf, 0.0)
    prog.add([(span, 1.0), (u[:, 1:], -low)], 0.0, inf)
    late = prog.var(shape, 0.0, np.maximum(high - dmax, 0.0), level)
    prog.add([(late, 1.0), (span, -1.0), (u[:, 1:], dmax)], 0.0, inf)
    link = [(span, 1.0), (x, -t)]
    if norm:
        link.append((u[:, 1:], -budget / np.broadcast_to(f, shape)))
        prog.add([(steps, 1.0), (u[:, 1:], -budget)], 0.0, 0.0, reduce=True)
    else:
        link.append((steps, np.broadcast_to(-1.0 / f, shape)))
    prog.add(link, 0.0, 0.0, reduce=True)
    return prog, x, steps


def solve_slot(instance: SlotInstance, *, time_limit: float | None = None,
               mip_rel_gap: float = 1e-9) -> SlotSolution:
    """The exact optimum of one slot: the MILP of ``docs/optimum.md`` solved by HiGHS.

    Args:
        instance: the slot.
        time_limit: HiGHS's wall-clock limit (s); on expiry the incumbent is returned with
            status ``"time_limit"``.
        mip_rel_gap: HiGHS's relative optimality gap (default 1e-9: exact in practice).

    Examples:
        >>> inst = SlotInstance(rate=[[1e5, 1e5], [1e5, 1e5]], data_bits=[0.0, 0.0],
        ...                     frequency=[100.0, 100.0], s_max=[500.0, 500.0],
        ...                     f_max=[100.0, 100.0])
        >>> sol = solve_slot(inst)
        >>> sorted(sol.uav_index.tolist()), round(sol.objective, 6), sol.status
        ([0, 1], 150.0, 'optimal')
    """
    start = time.perf_counter()
    prog, x, steps = _build(instance)
    options = {"mip_rel_gap": mip_rel_gap, "disp": False}
    if time_limit is not None:
        options["time_limit"] = float(time_limit)
    res = prog.solve(options)
    elapsed = time.perf_counter() - start
    status = {0: "optimal", 1: "time_limit", 2: "infeasible"}.get(res.status, res.message)
    logger.debug("slot N=%d R=%d: %s in %.1f ms", instance.num_uavs, instance.num_sensors,
                 status, 1e3 * elapsed)
    bound = -float(getattr(res, "mip_dual_bound", np.nan) or np.nan)
    if res.x is None:
        n_sen = instance.num_sensors
        value = -np.inf if status == "infeasible" else np.nan
        return SlotSolution(np.full(n_sen, -1), np.full(n_sen, np.nan), value, status, elapsed, bound)
    uav_index = res.x[x].argmax(axis=0)
    chosen = res.x[steps][uav_index, np.arange(instance.num_sensors)]
    high = instance.s_max if instance.allocation == "clipped" else np.inf
    chosen = np.clip(chosen, instance.s_min if instance.allocation == "clipped" else 0.0, high)
    return SlotSolution(uav_index, chosen, -float(res.fun), status, elapsed, bound)
