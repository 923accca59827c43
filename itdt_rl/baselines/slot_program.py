"""The exact per-slot optimum of the ITDT model (spec steps 3-7) as a MILP solved by HiGHS:
:func:`solve_slot` (formulation and proofs: ``docs/optimum.md``); :func:`enumerate_slot`
checks it on tiny slots by brute force with the analytic steps of :func:`best_steps`."""
from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import csr_array

from itdt_rl.envs.config import ALLOCATIONS, DELAYS, ITDTConfig

#: The environment's defaults: the program's physics constants are the environment's.
_ENV = ITDTConfig()
METHODS = ("counts", "milp")
MAX_ASSIGNMENTS = 200_000


def rate_at_distance(distance, *, bandwidth: float = _ENV.bandwidth,
                     transmit_power: float = _ENV.transmit_power,
                     channel_gain_db: float = _ENV.channel_gain_db,
                     noise_power_dbm: float = _ENV.noise_power_dbm):
    """Spec step 5: ``R = B log2(1 + P h0 d^-2 / sigma0^2)`` (bits/s) at 3-D distance d (m).

    >>> round(float(rate_at_distance(100.0)))  # 50e3 log2(1 + 0.1 * 1e-5 / 100**2 / 1e-13)
    498361
    """
    gain = 10.0 ** (channel_gain_db / 10.0) * np.asarray(distance, dtype=np.float64) ** -2.0
    return bandwidth * np.log2(1.0 + transmit_power * gain / 10.0 ** (noise_power_dbm / 10 - 3))


@dataclass(frozen=True)
class SlotInstance:
    """One slot of one environment: everything the per-slot program needs (SI units).

    Args:
        rate: ``[N, R]`` R_{n,r} (bits/s); data_bits: ``[R]`` s_r (bits); frequency: ``[N]``
            f_n (steps/s); s_max: ``[R]`` S_r^max (> s_min); f_max: ``[R]`` F_r^max.
        s_min, f_min, step_budget, phi_fidelity, phi_delay, deadline: S^min, F^min, S_n, phi1,
            phi2, D^max (s). allocation: ``"clipped"`` (S_min <= S_r <= S_max_r, sum <= S_n)
            or ``"normalized"`` (eq. 20: a UAV with tasks spends exactly S_n; needs S_min = 0).
            delay: ``"makespan"`` (D_r = D_n(r), eq. 12) or ``"per_task"``.

    >>> inst = SlotInstance([[1e5, 2e5]], [1e5, 0.0], [100.0], [500.0, 500.0], [100.0, 50.0])
    >>> inst.num_uavs, inst.num_sensors, inst.transmit_time.tolist(), inst.slope.tolist()
    (1, 2, [[1.0, 0.0]], [0.2, 0.1])
    """

    rate: np.ndarray
    data_bits: np.ndarray
    frequency: np.ndarray
    s_max: np.ndarray
    f_max: np.ndarray
    s_min: float = _ENV.sensor_min_steps
    f_min: float = _ENV.sensor_min_fidelity
    step_budget: float = _ENV.uav_step_budget
    phi_fidelity: float = _ENV.phi_fidelity
    phi_delay: float = _ENV.phi_delay
    deadline: float = _ENV.deadline
    allocation: str = _ENV.allocation
    delay: str = _ENV.delay

    def __post_init__(self) -> None:
        for name in ("rate", "data_bits", "frequency", "s_max", "f_max"):
            object.__setattr__(self, name, np.array(getattr(self, name), dtype=np.float64))
            getattr(self, name).setflags(write=False)
        n, r = self.rate.shape if self.rate.ndim == 2 else (0, 0)
        for name, size, low, strict in (
                ("s_min", (), 0, 0), ("f_min", (), 0, 0), ("step_budget", (), 0, 1),
                ("phi_fidelity", (), 0, 0), ("phi_delay", (), 0, 0), ("deadline", (), 0, 0),
                ("rate", (n, r), 0, 1), ("frequency", (n,), 0, 1), ("data_bits", (r,), 0, 0),
                ("f_max", (r,), 0, 0), ("s_max", (r,), self.s_min, 1)):
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.shape != size or arr.size == 0:
                raise ValueError(f"{name} must have a non-empty shape {size}, got {arr.shape}")
            if not np.all(np.isfinite(arr)) or np.any(arr <= low if strict else arr < low):
                raise ValueError(f"{name} must be finite, {'>' if strict else '>='} {low}: {arr}")
        for name, allowed in (("allocation", ALLOCATIONS), ("delay", DELAYS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
        if self.allocation == "normalized" and self.s_min > 0:  # F would not be concave in S
            raise ValueError(f"allocation 'normalized' needs s_min == 0, got {self.s_min}")

    num_uavs = property(lambda self: self.rate.shape[0], doc="N.")
    num_sensors = property(lambda self: self.rate.shape[1], doc="R.")
    transmit_time = property(lambda self: self.data_bits / self.rate,
                             doc="``[N, R]`` D^trans s_r / R_{n,r} of sensor r on UAV n (s).")
    slope = property(lambda self: self.f_max / (self.s_max - self.s_min),
                     doc="``[R]`` fidelity per step, F_max_r / (S_max_r - S_min).")
    _weights = property(lambda self: (self.phi_fidelity, self.phi_delay, self.deadline))

    def with_rate(self, rate) -> SlotInstance:
        """The same slot with other rates (scalar or ``[N, R]``), e.g. the upper bound's:
        >>> SlotInstance([[1e5]], [1e5], [1.0], [1.0], [1.0]).with_rate(2e5).transmit_time
        array([[0.5]])
        """
        return replace(self, rate=np.broadcast_to(np.asarray(rate, np.float64), self.rate.shape))


@dataclass(frozen=True)
class SlotSolution:
    """A solved slot: ``uav_index`` [R] n(r) (-1: none), ``steps`` [R] S~_r, ``objective``
    (U - sum rho; -inf: none), ``status`` (optimal/time_limit/infeasible), time (s), ``bound``.

    >>> SlotSolution(np.array([0]), np.array([1.0]), 2.0, "optimal", 0.1).bound
    nan
    """

    uav_index: np.ndarray
    steps: np.ndarray
    objective: float
    status: str
    solve_time: float
    bound: float = float("nan")


def _terms(inst: SlotInstance, idx: np.ndarray, cols: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Objective terms of sensors ``cols`` on UAVs ``idx`` with steps s (no other tasks)."""
    fid = inst.f_max[cols] * np.clip((s - inst.s_min) / (inst.s_max[cols] - inst.s_min), 0, 1)
    task = inst.data_bits[cols] / inst.rate[idx, cols] + s / inst.frequency[idx]
    task = np.bincount(idx, task, inst.num_uavs)[idx] if inst.delay == "makespan" else task
    penalty = np.maximum(task - inst.deadline, 0.0) + np.maximum(inst.f_min - fid, 0.0)
    return inst.phi_fidelity * fid - inst.phi_delay * task - penalty


def evaluate_assignment(instance: SlotInstance, uav_index, steps) -> float:
    """The spec's objective of one slot, ``U - sum_r rho_r``, for n(r) and steps S~_r.

    Args:
        instance: the slot. uav_index: ``[R]`` ints, n(r) (C1 with equality).
        steps: ``[R]`` S~_r, taken as given (C3 is not checked).

    >>> inst = SlotInstance([[1e5, 1e5]], [1e5, 1e5], [100.0], [500.0] * 2, [100.0] * 2)
    >>> evaluate_assignment(inst, [0, 0], [100.0, 0.0])  # F = 20 + 0; D = 1+1+1 for both
    -10.0
    """
    idx, s = np.asarray(uav_index), np.asarray(steps, dtype=np.float64)
    if idx.shape != (instance.num_sensors,) or s.shape != idx.shape or not np.issubdtype(
            idx.dtype, np.integer) or np.any((idx < 0) | (idx >= instance.num_uavs)):
        raise ValueError(f"uav_index must be {instance.num_sensors} ints in [0, "
                         f"{instance.num_uavs}) and steps as many floats, got {idx} and {s}")
    return float(_terms(instance, idx, np.arange(idx.size), s).sum())


def _fill(segments, start: np.ndarray, budget: float, must_use: bool):
    """Greedy continuous knapsack over (task, length, slope) pieces, best slope first."""
    steps, left = start.copy(), budget
    for task, length, slope in sorted(segments, key=lambda seg: -seg[2]):  # stable sort
        if left <= 0.0 or (slope <= 0.0 and not must_use):
            break
        steps[task], left = steps[task] + min(length, left), left - min(length, left)
    return None if budget < 0 or must_use and left > 1e-9 * max(1.0, budget) else steps


def _uav_best(inst: SlotInstance, n: int, tasks: np.ndarray):
    """(value, steps) of UAV n's optimal steps for its task set, None if C3 fails (docs)."""
    k, f, phi1, phi2, dmax = tasks.size, inst.frequency[n], *inst._weights
    t, norm = inst.transmit_time[n, tasks], inst.allocation == "normalized"
    start = np.full(k, 0.0 if norm else inst.s_min)
    budget, segments = inst.step_budget - start.sum(), []  # < 0: C3 fails, _fill says None
    for j, r in enumerate(tasks):  # each task's value is concave piecewise linear in S
        lo, hi, s_late = start[j], np.inf if norm else inst.s_max[r], f * (dmax - t[j])
        s_fid = inst.s_min + inst.f_min / inst.slope[r] if inst.slope[r] > 0 else np.inf
        points = np.unique(np.clip([lo, s_fid, inst.s_max[r], s_late, hi], lo, hi))
        for a, b in itertools.pairwise(points):
            mid = a + 1.0 if b == np.inf else 0.5 * (a + b)
            gain = inst.slope[r] * (phi1 + (mid < s_fid)) if mid < inst.s_max[r] else 0.0
            segments.append((j, b - a, gain - (phi2 + (mid > s_late)) / f
                             if inst.delay == "per_task" else gain))
    if inst.delay == "per_task" or norm:
        steps = _fill(segments, start, budget, must_use=norm)
    else:  # makespan, clipped: V(sigma) = G(sigma) - k h(T0 + sigma / f) peaks at a kink
        order = sorted(segments, key=lambda seg: -seg[2])
        ends = np.r_[0.0, np.cumsum([seg[1] for seg in order])]
        gains = np.r_[0.0, np.cumsum([seg[1] * seg[2] for seg in order])]
        cap, t0 = min(budget, ends[-1]), t.sum() + start.sum() / f
        cand = np.unique(np.clip(np.r_[ends, cap, f * (dmax - t0)], 0.0, cap))
        delay = t0 + cand / f
        value = np.interp(cand, ends, gains) - k * (phi2 * delay + np.maximum(delay - dmax, 0))
        steps = _fill(segments, start, float(cand[np.argmax(value)]), must_use=True)
    return steps if steps is None else (_terms(inst, np.full(k, n), tasks, steps).sum(), steps)


def best_steps(instance: SlotInstance, uav_index) -> np.ndarray | None:
    """The analytic optimal steps for a fixed n(r) (None if C3 cannot hold; see the docs).

    >>> inst = SlotInstance([[1e5, 1e5]], [0.0, 0.0], [100.0], [500.0] * 2, [100.0, 200.0])
    >>> best_steps(inst, [0, 0]).tolist()  # marginal cost 2 * 5 / 100 = 0.1 < 0.2, 0.4
    [500.0, 500.0]
    """
    idx, steps = np.asarray(uav_index), np.zeros(instance.num_sensors)
    for n in np.unique(idx):
        best = _uav_best(instance, n, np.flatnonzero(idx == n))
        if best is None:
            return None
        steps[idx == n] = best[1]
    return steps


def enumerate_slot(instance: SlotInstance) -> SlotSolution:
    """The optimum by brute force over all N^R assignments (ValueError above
    ``MAX_ASSIGNMENTS``), each (UAV, task set) with its analytic steps; independent of the MILP.

    >>> inst = SlotInstance([[1e5] * 2] * 2, [0.0] * 2, [100.0] * 2, [500.0] * 2, [100.0] * 2)
    >>> sol = enumerate_slot(inst)  # one task per UAV: 2 * (100 - 5 * 500 / 100)
    >>> sol.uav_index.tolist(), sol.objective
    ([0, 1], 150.0)
    """
    n_uav, n_sen, start = instance.num_uavs, instance.num_sensors, time.perf_counter()
    if n_uav**n_sen > MAX_ASSIGNMENTS:
        raise ValueError(f"N^R = {n_uav}^{n_sen} assignments exceed {MAX_ASSIGNMENTS}")
    cache, best = {}, (-np.inf, np.full(n_sen, -1))
    for idx in map(np.array, itertools.product(range(n_uav), repeat=n_sen)):
        value = 0.0
        for n in np.unique(idx):
            key = (n, tuple(np.flatnonzero(idx == n)))
            cache[key] = cache[key] if key in cache else _uav_best(instance, n, np.array(key[1]))
            value += -np.inf if cache[key] is None else cache[key][0]
        best = (value, idx) if value > best[0] else best
    ok = best[0] > -np.inf
    return SlotSolution(best[1], best_steps(instance, best[1]) if ok else np.full(n_sen, np.nan),
                        float(best[0]), "optimal" if ok else "infeasible",
                        time.perf_counter() - start, float(best[0]))


class _Program:
    """A MILP ``min c.x`` assembled from blocks of variables and rows (sparse, vectorised)."""

    def __init__(self) -> None:
        self.size, self.rows, self.cols, self.entries = 0, 0, [[], [], [], []], [[], [], [], [], []]

    def var(self, shape, lb, ub, cost=0.0, integer=False) -> np.ndarray:
        for store, value in zip(self.cols, (lb, ub, cost, float(integer))):
            store.append(np.broadcast_to(np.asarray(value, np.float64), shape).ravel())
        self.size += int(np.prod(shape))
        return np.arange(self.size - int(np.prod(shape)), self.size).reshape(shape)

    def add(self, terms, lb, ub, reduce: bool = False) -> None:
        """Rows ``lb <= sum coef var[idx] <= ub`` per element of idx (``reduce``: last axis)."""
        count = int(np.prod(np.shape(terms[0][0])[:-1] if reduce else np.shape(terms[0][0])))
        for idx, coef in terms:
            coef = np.broadcast_to(np.asarray(coef, np.float64), np.shape(idx)).reshape(count, -1)
            self.entries[0].append(np.repeat(np.arange(count) + self.rows, coef.shape[1]))
            self.entries[1].append(np.asarray(idx).ravel())
            self.entries[2].append(coef.ravel())
        for store, value in zip(self.entries[3:], (lb, ub)):
            store.append(np.broadcast_to(np.asarray(value, np.float64), (count,)))
        self.rows += count

    def arrays(self):
        """(lb, ub, cost, integrality) per column and (row, col, value, lb, ub) in coordinates."""
        return (tuple(np.concatenate(c) for c in self.cols),
                tuple(np.concatenate(e) for e in self.entries))

    def solve(self, options: dict):
        (lb, ub, cost, integ), (row, col, val, rlb, rub) = self.arrays()
        return milp(cost, integrality=integ, bounds=Bounds(lb, ub), options=options,
                    constraints=LinearConstraint(csr_array((val, (row, col)), shape=(
                        self.rows, self.size)), rlb, rub))


def _build(inst: SlotInstance, keep: np.ndarray) -> tuple[_Program, np.ndarray, np.ndarray]:
    """The MILP of ``docs/optimum.md`` (min -objective, counts k_n = m only where keep)."""
    n_uav, n_sen, inf, shape = inst.num_uavs, inst.num_sensors, np.inf, inst.rate.shape
    t, f, slope, budget = inst.transmit_time, inst.frequency[:, None], inst.slope, inst.step_budget
    (phi1, phi2, dmax), s_min, prog = inst._weights, inst.s_min, _Program()
    norm, span = inst.allocation == "normalized", inst.delay == "makespan"
    x = prog.var(shape, 0, 1, (0 if span else phi2 * t) + (0 if norm else phi1 * slope * s_min), 1)
    prog.add([(x.T, 1.0)], 1, 1, reduce=True)  # C1: each task offloaded to exactly one UAV
    if span:  # one-hot count u[n, m]; copy x3[n, l, r] = x[n, r] u[n, lev[n, l]] per level
        width = max(1, keep[:, 1:].sum(1).max())  # levels per UAV, padded with dummies 0
        lev = np.array([np.r_[np.flatnonzero(k) + 1, [0] * (width - k.sum())] for k in keep[:, 1:]],
                       dtype=int)
        u = prog.var(keep.shape, 0, keep, np.arange(n_sen + 1) * phi2 * budget / f * norm, 1)
        prog.add([(u, 1.0)], 1, 1, reduce=True)
        ul, real = u[np.arange(n_uav)[:, None], lev][..., None], (lev > 0)[..., None]
        x3 = prog.var(lev.shape + (n_sen,), 0, real, lev[..., None] * phi2 * t[:, None, :])
        prog.add([(x3.transpose(0, 2, 1), 1.0), (x[..., None], -1.0)], 0, 0, reduce=True)
        prog.add([(x3, 1.0), (ul, -lev[..., None])], 0, 0, reduce=True)  # m copies at level m
        prog.add([(x3, 1.0), (np.broadcast_to(ul, x3.shape), -1.0)], -inf, 0)  # x3 <= u
        late = prog.var(lev.shape, 0, inf, lev)  # e >= D_{n,m} - D^max u
        delay = [(late[..., None], 1), (x3, -t[:, None]), (ul, dmax - budget / f[..., None] * norm)]
    else:
        x3, lev, real = x[:, None, :], np.ones((n_uav, 1)), True
        late = prog.var(shape, 0, inf, 1.0)  # e >= t x + S / f - D^max x
        delay = [(late, 1.0), (x, dmax - t)]
    if norm:  # eq. 20: a UAV with tasks spends exactly S_n; F <= F_max x, F <= slope S
        steps, fid = prog.var(shape, 0, budget, phi2 / f * (not span)), prog.var(
            shape, 0, inst.f_max, -phi1)
        prog.add([(steps, 1.0), (x, -budget)], -inf, 0)
        prog.add([(fid, 1.0), (steps, -slope)], -inf, 0)
        if span:  # sum_r S = S_n (1 - u[n, 0])
            prog.add([(steps, 1.0), (u[:, :1], budget)], budget, budget, reduce=True)
        else:  # sum_r S = S_n y_n with x <= y_n: y_n = 1 iff UAV n has a task (else S = 0)
            active = prog.var((n_uav, 1), 0, 1)
            prog.add([(x, 1.0), (np.broadcast_to(active, shape), -1.0)], -inf, 0)
            prog.add([(steps, 1.0), (active, -budget)], 0, 0, reduce=True)
            delay.append((steps, -1.0 / f))
        fid_terms, steps = [(fid.T, 1.0)], steps[:, None, :]
    else:  # S_min x3 <= S <= S_max x3 per copy; F = slope (S - S_min) is linear
        steps = prog.var(x3.shape, 0, real * inst.s_max, lev[..., None] * phi2 / f[..., None]
                         - phi1 * slope)
        prog.add([(steps, 1.0), (x3, -inst.s_max)], -inf, 0)
        prog.add([(steps, 1.0), (x3, -s_min)], 0, inf)
        prog.add([(steps.reshape(n_uav, -1), 1.0)], -inf, budget, reduce=True)  # C3
        delay.append((steps if span else steps[:, 0], -1.0 / (f[..., None] if span else f)))
        fid_terms = [(steps.transpose(2, 0, 1).reshape(n_sen, -1), slope[:, None]),
                     (x.T, -(slope * s_min)[:, None])]
    prog.add(delay, 0, inf, reduce=span)
    if inst.f_min > 0:  # p_r >= F_min - F_r
        prog.add([(prog.var((n_sen, 1), 0, inf, 1.0), 1.0)] + fid_terms, inst.f_min, inf, True)
    return prog, x, steps
