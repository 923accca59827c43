"""The results page's statistics: means with 95% CIs, the optimality score, percentages
with bootstrap CIs, Welch's tests and their verdicts, convergence and end stability."""
from __future__ import annotations

import math
from collections.abc import Sequence
from statistics import mean

import numpy as np
from scipy import stats

from itdt_rl.plotting.aggregate import mean_ci
from itdt_rl.reporting.constants import ALPHA, BOOTSTRAP, END_WINDOW, SEED


def optimality(value: float, rnd: float, opt: float) -> float:
    """The optimality score ``(J - J_random) / (J_optimum - J_random)``.

    Examples:
        >>> optimality(200.0, -800.0, 1200.0)
        0.5
    """
    return (value - rnd) / (opt - rnd)



def percent(a: float, b: float) -> float:
    """``100 (a - b) / |b|``: how much ``a`` is above ``b``, in percent of ``b``.

    Examples:
        >>> percent(150.0, 100.0), percent(-50.0, -100.0)
        (50.0, 50.0)
    """
    if b == 0:
        return math.nan
    return 100.0 * (a - b) / abs(b)



def bootstrap_percent(a: Sequence[float], b: Sequence[float], *, resamples: int = BOOTSTRAP,
                      seed: int = SEED) -> tuple[float, float]:
    """95% percentile-bootstrap CI of ``percent(mean(a), mean(b))``.

    Each sample is resampled on its own, with replacement; resamples whose ``mean(b)``
    is 0 are dropped.

    Examples:
        >>> bootstrap_percent([2.0, 2.0], [1.0, 1.0])
        (100.0, 100.0)
    """
    rng = np.random.default_rng(seed)
    xa, xb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ma = xa[rng.integers(0, len(xa), (resamples, len(xa)))].mean(axis=1)
    mb = xb[rng.integers(0, len(xb), (resamples, len(xb)))].mean(axis=1)
    keep = mb != 0
    values = list(100.0 * (ma[keep] - mb[keep]) / np.abs(mb[keep]))
    values.sort()
    lo = values[int(math.floor(0.025 * (len(values) - 1)))]
    hi = values[int(math.ceil(0.975 * (len(values) - 1)))]
    return float(lo), float(hi)



def welch(a: Sequence[float], b: Sequence[float]) -> float | None:
    """Welch's two-sided t test p-value of ``a`` against ``b``; None below 2 values each.

    Examples:
        >>> round(welch([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]), 4)
        0.0213
        >>> welch([1.0], [2.0, 3.0]) is None
        True
    """
    if len(a) < 2 or len(b) < 2:
        return None
    if max(a) == min(a) and max(b) == min(b):
        return 0.0 if a[0] != b[0] else 1.0
    return float(stats.ttest_ind(a, b, equal_var=False).pvalue)



def welch_from_stats(m1: float, s1: float, n1: int, m2: float, s2: float, n2: int) -> float | None:
    """Welch's p-value from means, sample standard deviations and counts.

    Examples:
        >>> round(welch_from_stats(2.0, 1.0, 3, 5.0, 1.0, 3), 4)
        0.0213
    """
    if n1 < 2 or n2 < 2 or s1 is None or s2 is None:
        return None
    if s1 == 0 and s2 == 0:
        return 0.0 if m1 != m2 else 1.0
    return float(stats.ttest_ind_from_stats(m1, s1, n1, m2, s2, n2, equal_var=False).pvalue)



def verdict(diff: float, p: float | None, n: tuple[int, int], *, higher_is_claimed: bool = True,
            alpha: float = ALPHA) -> str:
    """The verdict on a claimed difference ``diff`` (claimed positive, or negative if not
    ``higher_is_claimed``) given Welch's ``p`` and the counts ``n``.

    Examples:
        >>> verdict(5.0, 0.01, (5, 5)), verdict(-5.0, 0.01, (5, 5)), verdict(5.0, 0.2, (5, 3))
        ('reproduced', 'refuted', 'not significant at n=5/3')
        >>> verdict(5.0, None, (1, 5))
        'n too small (n=1/5)'
    """
    if p is None or min(n) < 2:
        return f"n too small (n={n[0]}/{n[1]})"
    if p >= alpha:
        return f"not significant at n={n[0]}/{n[1]}"
    agrees = diff > 0 if higher_is_claimed else diff < 0
    return "reproduced" if agrees else "refuted"



def first_reaching(curve: Sequence[dict], level: float) -> dict | None:
    """The first point of an evaluation curve whose utility is at least ``level``.

    Examples:
        >>> first_reaching([{"frames": 10, "utility": -5.0}, {"frames": 20, "utility": 3.0}], 0.0)
        {'frames': 20, 'utility': 3.0}
        >>> first_reaching([{"frames": 10, "utility": -5.0}], 0.0) is None
        True
    """
    return next((point for point in curve if point["utility"] >= level), None)



def convergence(record: dict, rnd: float, greedy: float) -> dict:
    """Frames and training minutes to greedy's level and to 95% of the run's final level.

    The final level is the record's scored utility; 95% of it is measured from random's,
    ``rnd + 0.95 (final - rnd)``, so that it works for negative utilities.

    Examples:
        >>> rec = {"score": {"utility_mean": 100.0}, "curve": [
        ...     {"frames": 10, "train_seconds": 60.0, "utility": -50.0},
        ...     {"frames": 20, "train_seconds": 120.0, "utility": 96.0}]}
        >>> c = convergence(rec, -100.0, 0.0)
        >>> c["greedy_frames"], c["greedy_minutes"], c["final95_frames"], c["final95_level"]
        (20, 2.0, 20, 90.0)
    """
    final = record["score"]["utility_mean"]
    level = rnd + 0.95 * (final - rnd)
    out: dict = {"final95_level": level}
    for key, target in (("greedy", greedy), ("final95", level)):
        point = first_reaching(record["curve"], target)
        out[f"{key}_frames"] = point["frames"] if point else None
        out[f"{key}_minutes"] = point["train_seconds"] / 60.0 if point else None
    return out



def end_stability(record: dict, window: float = END_WINDOW) -> dict:
    """How much a run's evaluation still moves at its end: over the evaluations of its
    last ``window`` of frames, the band (highest minus lowest utility) and how far the
    last one lies below the highest (what delivering the last iterate gives away);
    ``None`` for a run without evaluations there.

    Examples:
        >>> rec = {"frames": 100, "curve": [{"frames": f, "utility": u} for f, u in
        ...        [(20, -500.0), (60, 300.0), (70, 420.0), (80, 250.0), (100, 380.0)]]}
        >>> end_stability(rec)
        {'band': 170.0, 'below_peak': 40.0, 'evaluations': 4}
    """
    start = (1.0 - window) * record["frames"]
    late = [point["utility"] for point in record["curve"] if point["frames"] >= start]
    if not late:
        return {"band": None, "below_peak": None, "evaluations": 0}
    return {"band": max(late) - min(late), "below_peak": max(late) - late[-1],
            "evaluations": len(late)}



def censored_frames(runs: list[dict], key: str, rnd: float, greedy: float) -> list[float]:
    """Frames to a level (``key``: ``greedy`` or ``final95``) per run, for a test: a run
    that never reaches it counts at its whole budget (right-censored, which can only
    favour the runs that do reach it).

    Examples:
        >>> rec = {"frames": 800, "score": {"utility_mean": 10.0},
        ...        "curve": [{"frames": 100, "train_seconds": 1.0, "utility": 10.0}]}
        >>> censored_frames([rec], "greedy", -10.0, 5.0), censored_frames([rec], "greedy", -10.0, 50.0)
        ([100.0], [800.0])
    """
    out = []
    for r in runs:
        value = convergence(r, rnd, greedy)[f"{key}_frames"]
        out.append(float(r["frames"] if value is None else value))
    return out



def summary_stats(values: Sequence[float]) -> dict:
    """Mean, 95% half-width (None for one value) and n, for JSON.

    Examples:
        >>> s = summary_stats([100.0, 200.0, 300.0])
        >>> s["mean"], round(s["ci95"], 1), s["n"]
        (200.0, 248.4, 3)
    """
    if not values:
        return {"mean": None, "ci95": None, "n": 0}
    m, ci, n = mean_ci(values)
    return {"mean": m, "ci95": None if math.isnan(ci) else ci, "n": n}



def compare(a: Sequence[float], b: Sequence[float], rnd: float) -> dict:
    """``a``'s utilities (one per seed) against ``b``'s: the difference of the means, Welch's
    p and its verdict on "a is higher", and how much ``a`` is above ``b`` in percent of the
    utility above random's ``rnd`` (with its bootstrap 95% CI; on the utility itself too
    where both means are positive).

    Examples:
        >>> c = compare([300.0, 500.0], [100.0, 300.0], -100.0)
        >>> c["difference"], round(c["percent_above_random"], 2), c["percent_utility"]
        (200.0, 66.67, 100.0)
    """
    n = (len(a), len(b))
    above_a, above_b = [v - rnd for v in a], [v - rnd for v in b]
    p = welch(a, b)
    out = {"n": n, "difference": mean(a) - mean(b), "welch_p": p,
           "verdict": verdict(mean(a) - mean(b), p, n),
           "percent_above_random": percent(mean(above_a), mean(above_b)),
           "percent_above_random_ci95": bootstrap_percent(above_a, above_b)}
    if mean(a) > 0 and mean(b) > 0:
        out["percent_utility"] = percent(mean(a), mean(b))
        out["percent_utility_ci95"] = bootstrap_percent(a, b)
    return out



def trend_verdict(series: Sequence[tuple[float, float | None, int]]) -> str:
    """The verdict on "rises along the grid" for ``(mean, std, n)`` at each point in order:
    the last point against the first by Welch's test (n seeds, or the 16 episodes for a
    reference); "reproduced" needs p < 0.05 and every step rising.

    Examples:
        >>> trend_verdict([(1.0, 0.1, 3), (2.0, 0.1, 3), (3.0, 0.1, 3)])
        'reproduced'
        >>> trend_verdict([(3.0, 0.1, 3), (1.0, 0.1, 3)])
        'refuted'
        >>> trend_verdict([(1.0, 0.1, 3), (3.0, 0.1, 3), (2.0, 0.1, 3)])
        'not monotone (last above first, p<0.001)'
    """
    if len(series) < 2:
        return "one point"
    (m1, s1, n1), (m2, s2, n2) = series[0], series[-1]
    p = welch_from_stats(m2, s2, n2, m1, s1, n1)
    base = verdict(m2 - m1, p, (n2, n1))
    rising = all(b[0] > a[0] for a, b in zip(series, series[1:]))
    if base == "reproduced" and not rising:
        return f"not monotone (last above first, p{'<0.001' if p < 0.001 else f'={p:.3f}'})"
    return base
