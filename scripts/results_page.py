"""Computes the statistics of docs/results.md from the per-run records and fills its tables.

Reads the records that ``scripts/results_runs.py`` writes (``docs/results/<figure>/runs/
*.json``, one per training run and seed; ``docs/results/<figure>/references/*.json``, one
per reference policy and grid point), computes every statistic of the page, writes them
next to the records (``docs/results/<figure>/summary.json`` and ``summary.csv``), and
replaces each block of the page between ``<!-- results:NAME -->`` and
``<!-- /results:NAME -->`` with its table. Rerun it after any new record or any change of
the learner; the rest of the page is left as it is.

The statistics (every mean over training seeds unless said otherwise):

- utility per slot: mean and 95% CI (Student t over seeds); the optimality score
  ``(J - J_random) / (J_optimum - J_random)`` of the mean; fidelity and delay likewise;
- the paper's percentages (SU-HATD3 over X by p%): ``100 (m_A - m_B) / |m_B|`` on the
  utility above random's, ``J - J_random`` (positive for any policy better than random,
  so a ratio of it means something even where returns are negative), and on the utility
  itself where both means are positive; a seeded percentile bootstrap over the seeds
  (each algorithm's seeds resampled on their own, :data:`BOOTSTRAP` resamples) gives
  the 95% CI; Welch's t test (two-sided) compares the seeds;
- convergence, from each run's evaluation curve (the 16 scoring episodes every 10
  iterations): the first evaluation at or above greedy's utility, and the first at or
  above 95% of the run's final level measured from random's,
  ``J_random + 0.95 (J_final - J_random)``, in frames and in training minutes; a run that
  never reaches a level is counted and left out of that mean;
- the verdict of a comparison (:func:`verdict`): with fewer than 2 seeds on either side
  "n too small"; else "reproduced" if the difference is in the paper's direction with
  Welch p < 0.05, "refuted" if it is against it with p < 0.05, and "not significant at
  n=a/b" otherwise.

Usage::

    python scripts/results_page.py                 # fill docs/results.md from docs/results/
    python scripts/results_page.py --check         # exit 1 if the page is out of date
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from statistics import mean

import numpy as np
from scipy import stats

from itdt_rl.plotting.aggregate import mean_ci
from itdt_rl.utils.markdown import markdown_table as table

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results_runs import WARM_START, ZERO_SHOT  # the writer's markers

ROOT = Path(__file__).resolve().parents[1]
ALGOS = ("su_hatd3", "haddpg", "matd3", "maddpg", "hasac", "masac")
LABELS = {"su_hatd3": "SU-HATD3", "haddpg": "HADDPG", "matd3": "MATD3", "maddpg": "MADDPG",
          "hasac": "HASAC", "masac": "MASAC"}
#: The paper's Fig. 4a: SU-HATD3's advantage over each baseline, in percent.
PAPER_PERCENT = {"maddpg": 39.0, "matd3": 12.56, "haddpg": 11.8}
REFERENCES = ("random", "greedy", "optimum")
BOOTSTRAP = 10_000
ALPHA = 0.05
SEED = 0


# ----------------------------------------------------------------------------- statistics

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


#: The end of a run whose evaluations :func:`end_stability` reads: its last 40% of frames
#: (iterations 150-250 of the headline's 250).
END_WINDOW = 0.4
#: The pairs that differ in the update order alone (sequential, simultaneous), for the
#: paper's claim that the sequential update learns more stably (Sec. I and V-A).
ORDER_PAIRS = (("su_hatd3", "matd3"), ("haddpg", "maddpg"))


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


# ----------------------------------------------------------------------------- records

def load_records(folder: Path) -> list[dict]:
    """The JSON records of ``folder`` (empty if it does not exist), by name."""
    if not folder.is_dir():
        return []
    return [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]


def env_point(record: dict) -> tuple[str, ...]:
    """A record's grid point: its ``env.*`` overrides, sorted.

    Examples:
        >>> env_point({"overrides": ["env.num_uavs=3", "seed=1", "env.delay=per_task"]})
        ('env.delay=per_task', 'env.num_uavs=3')
    """
    return tuple(sorted(o for o in record.get("overrides", []) if o.startswith("env.")))


def setting(record: dict) -> tuple[str, ...]:
    """A record's training setting: its overrides other than ``env.*``, sorted."""
    return tuple(sorted(o for o in record.get("overrides", []) if not o.startswith("env.")))


def references_by_point(records: list[dict]) -> dict[tuple[str, ...], dict[str, dict]]:
    """``{grid point: {policy: record}}`` of reference records."""
    out: dict = {}
    for r in records:
        out.setdefault(env_point(r), {})[r["policy"]] = r
    return out


def ref_value(refs: dict[str, dict], policy: str, metric: str = "utility") -> float | None:
    rec = refs.get(policy)
    return rec["score"].get(f"{metric}_mean") if rec else None


# ----------------------------------------------------------------------------- formatting

def fmt(value: float | None, digits: int = 0, sign: bool = True) -> str:
    """A number for a table: thousands separated, signed; "" for None or NaN.

    Examples:
        >>> fmt(1234.5), fmt(-0.123, 2, sign=False), fmt(None)
        ('+1,234', '-0.12', '')
    """
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return f"{value:{'+' if sign else ''},.{digits}f}"


def fmt_ci(s: dict, digits: int = 0, sign: bool = True) -> str:
    """``mean +- ci`` of :func:`summary_stats` (the mean alone for n = 1).

    Examples:
        >>> fmt_ci({"mean": 200.0, "ci95": 248.4, "n": 3}), fmt_ci({"mean": 5.0, "ci95": None, "n": 1})
        ('+200 +- 248', '+5 (n=1)')
    """
    if s["mean"] is None:
        return ""
    if s["ci95"] is None:
        return f"{fmt(s['mean'], digits, sign)} (n=1)"
    return f"{fmt(s['mean'], digits, sign)} +- {fmt(s['ci95'], digits, sign=False)}"


def fmt_p(p: float | None) -> str:
    return "" if p is None else (f"{p:.3f}" if p >= 0.001 else "<0.001")


# ----------------------------------------------------------------------------- fig4a / fig5

def by_algo(records: list[dict]) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for r in sorted(records, key=lambda r: r["seed"]):
        out.setdefault(r["algo"], []).append(r)
    return {a: out[a] for a in [*ALGOS, *sorted(set(out) - set(ALGOS))] if a in out}


def metric_values(runs: list[dict], metric: str) -> list[float]:
    return [r["score"][f"{metric}_mean"] for r in runs]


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


def headline(records: list[dict], refs: dict[str, dict]) -> dict:
    """Every statistic of Fig. 4a and Fig. 5 from the runs of one budget and the references."""
    rnd, greedy, opt = (ref_value(refs, p) for p in REFERENCES)
    groups = by_algo(records)
    algos: dict[str, dict] = {}
    for algo, runs in groups.items():
        util = metric_values(runs, "utility")
        conv = [convergence(r, rnd, greedy) for r in runs]
        entry = {
            "seeds": [r["seed"] for r in runs], "utility_per_seed": util,
            "utility": summary_stats(util),
            "score": optimality(mean(util), rnd, opt),
            "fidelity": summary_stats(metric_values(runs, "fidelity")),
            "delay": summary_stats(metric_values(runs, "delay")),
            "frames": summary_stats([r["frames"] for r in runs]),
            "updates": summary_stats([r["updates"] for r in runs]),
            "wall_minutes": summary_stats([r["wall_minutes"] for r in runs]),
            "commits": sorted({r["commit"][:7] for r in runs}),
        }
        for key in ("greedy", "final95"):
            for unit in ("frames", "minutes"):
                vals = [c[f"{key}_{unit}"] for c in conv if c[f"{key}_{unit}"] is not None]
                entry[f"to_{key}_{unit}"] = summary_stats(vals)
            entry[f"to_{key}_reached"] = sum(c[f"{key}_frames"] is not None for c in conv)
        ends = [end_stability(r) for r in runs]
        entry["end_band"] = summary_stats([e["band"] for e in ends if e["band"] is not None])
        entry["end_below_peak"] = summary_stats([e["below_peak"] for e in ends
                                                 if e["below_peak"] is not None])
        algos[algo] = entry
    comparisons = {}
    base = groups.get("su_hatd3", [])
    for other in ("maddpg", "matd3", "haddpg", "hasac", "masac"):
        if not base or other not in groups:
            continue
        comp = {**compare(metric_values(base, "utility"),
                          metric_values(groups[other], "utility"), rnd),
                "paper_percent": PAPER_PERCENT.get(other)}
        n = comp["n"]
        for metric, higher in (("fidelity", True), ("delay", False)):
            fa, fb = metric_values(base, metric), metric_values(groups[other], metric)
            pm = welch(fa, fb)
            comp[f"{metric}_welch_p"] = pm
            comp[f"{metric}_verdict"] = verdict(mean(fa) - mean(fb), pm, n,
                                                higher_is_claimed=higher)
        for key in ("greedy", "final95"):
            ca, cb = (censored_frames(runs, key, rnd, greedy) for runs in (base, groups[other]))
            pc = welch(ca, cb)
            comp[f"{key}_frames_welch_p"] = pc
            comp[f"{key}_frames_verdict"] = verdict(mean(ca) - mean(cb), pc, n,
                                                    higher_is_claimed=False)
        comparisons[other] = comp
    order = {}
    for sequential, simultaneous in ORDER_PAIRS:
        if sequential in groups and simultaneous in groups:
            a, b = ([band for r in groups[x] if (band := end_stability(r)["band"]) is not None]
                    for x in (sequential, simultaneous))
            if not a or not b:
                continue
            p = welch(a, b)
            order[f"{sequential}-{simultaneous}"] = {
                "sequential": sequential, "simultaneous": simultaneous, "n": (len(a), len(b)),
                "difference": mean(a) - mean(b), "welch_p": p,
                "verdict": verdict(mean(a) - mean(b), p, (len(a), len(b)),
                                   higher_is_claimed=False)}
    return {"references": {p: ref_value(refs, p) for p in REFERENCES},
            "update_order": order,
            "reference_metrics": {p: {m: ref_value(refs, p, m) for m in ("fidelity", "delay")}
                                  for p in REFERENCES},
            "algos": algos, "comparisons": comparisons}


def budget_text(entry: dict) -> str:
    f, u, m = entry["frames"], entry["updates"], entry["wall_minutes"]
    return f"{f['mean'] / 1000:,.0f}k / {u['mean']:,.0f} / {m['mean']:.0f}"


def fig4a_tables(h: dict) -> dict[str, str]:
    """The page's blocks for Fig. 4a and Fig. 5 from :func:`headline`."""
    refs = h["references"]
    rows = []
    for algo, e in h["algos"].items():
        rows.append([LABELS.get(algo, algo), str(e["utility"]["n"]), fmt_ci(e["utility"]),
                     ", ".join(fmt(v) for v in e["utility_per_seed"]), f"{e['score']:.2f}",
                     budget_text(e), ", ".join(e["commits"])])
    for p in REFERENCES:
        if refs[p] is not None:
            score = optimality(refs[p], refs["random"], refs["optimum"])
            rows.append([f"{p} (reference)", "", fmt(refs[p], 1), "", f"{score:.2f}", "", ""])
    main = table(["algorithm", "seeds", "utility per slot (mean +- 95% CI)", "per seed",
                  "score", "frames / updates / minutes per run", "commit"], rows)
    prow = []
    for other, c in h["comparisons"].items():
        lo, hi = c["percent_above_random_ci95"]
        util = (f"{fmt(c['percent_utility'], 1)}% [{fmt(c['percent_utility_ci95'][0], 1)}, "
                f"{fmt(c['percent_utility_ci95'][1], 1)}]" if "percent_utility" in c else
                "(a mean at or below 0)")
        paper = f"+{c['paper_percent']:g}%" if c["paper_percent"] is not None else "(not in the paper)"
        prow.append([f"SU-HATD3 over {LABELS[other]}", paper,
                     f"{fmt(c['percent_above_random'], 1)}% [{fmt(lo, 1)}, {fmt(hi, 1)}]", util,
                     fmt(c["difference"]), fmt_p(c["welch_p"]), c["verdict"]])
    pct = table(["claim", "paper", "ours, on utility above random (95% bootstrap CI)",
                 "ours, on utility (95% bootstrap CI)", "difference per slot",
                 "Welch p", "verdict"], prow)
    crow = []
    for algo, e in h["algos"].items():
        n = e["utility"]["n"]
        crow.append([LABELS.get(algo, algo), f"{e['to_greedy_reached']}/{n}",
                     fmt_ci(_kilo(e["to_greedy_frames"]), 0, sign=False),
                     fmt_ci(e["to_greedy_minutes"], 1, sign=False),
                     f"{e['to_final95_reached']}/{n}",
                     fmt_ci(_kilo(e["to_final95_frames"]), 0, sign=False),
                     fmt_ci(e["to_final95_minutes"], 1, sign=False)])
    conv = table(["algorithm", "reached greedy", "k frames to greedy", "minutes to greedy",
                  "reached 95%", "k frames to 95% of final", "minutes to 95% of final"], crow)
    frow = [[LABELS.get(a, a), fmt_ci(e["fidelity"], 1, sign=False),
             fmt_ci(e["delay"], 2, sign=False)] for a, e in h["algos"].items()]
    frow += [[f"{p} (reference, 16 episodes)", fmt(m["fidelity"], 1, sign=False),
              fmt(m["delay"], 2, sign=False)] for p, m in h.get("reference_metrics", {}).items()]
    fig5 = table(["algorithm", "fidelity (mean +- 95% CI)", "delay, s (mean +- 95% CI)"], frow)
    vrow = [[f"SU-HATD3 against {LABELS[o]}", fmt_p(c["fidelity_welch_p"]), c["fidelity_verdict"],
             fmt_p(c["delay_welch_p"]), c["delay_verdict"]] for o, c in h["comparisons"].items()]
    fig5v = table(["comparison", "fidelity: Welch p", "higher fidelity", "delay: Welch p",
                   "lower delay"], vrow)
    cvrow = [[f"SU-HATD3 against {LABELS[o]}", fmt_p(c["greedy_frames_welch_p"]),
              c["greedy_frames_verdict"], fmt_p(c["final95_frames_welch_p"]),
              c["final95_frames_verdict"]] for o, c in h["comparisons"].items()]
    convv = table(["comparison", "frames to greedy: Welch p", "reaches greedy sooner",
                   "frames to 95%: Welch p", "reaches 95% of its final level sooner"], cvrow)
    srow = [[LABELS.get(a, a), fmt_ci(e["end_band"], 0, sign=False),
             fmt_ci(e["end_below_peak"], 0, sign=False)] for a, e in h["algos"].items()]
    still = table(["algorithm", "band of the last 40% of evaluations (mean +- 95% CI)",
                   "last evaluation below their highest"], srow)
    orow = [[f"{LABELS[c['sequential']]} (sequential) against {LABELS[c['simultaneous']]} "
             "(simultaneous)", fmt(c["difference"], 0), fmt_p(c["welch_p"]), c["verdict"]]
            for c in h.get("update_order", {}).values()]
    still += "\n\n" + table(["comparison", "difference of the bands", "Welch p",
                              "the sequential band is narrower"], orow)
    return {"fig4a": main, "fig4a_percent": pct, "fig4a_convergence": conv + "\n\n" + convv,
            "fig4a_stability": still,
            "fig5": fig5 + "\n\n" + fig5v}


def _kilo(s: dict) -> dict:
    return {k: (v / 1000 if isinstance(v, (int, float)) and k != "n" else v) for k, v in s.items()}


# ----------------------------------------------------------------------------- grids

def reading(record: dict) -> str:
    """The reading of eq. 12 a record was run under: its ``env.delay``, else the default.

    Examples:
        >>> reading({"overrides": ["env.delay=per_task"]}), reading({"overrides": []})
        ('per_task', 'makespan')
    """
    for o in record.get("overrides", []):
        if o.startswith("env.delay="):
            return o.split("=", 1)[1]
    return "makespan"


def grid_point(record: dict) -> tuple[str, ...]:
    """A record's grid point: its ``env.*`` overrides but ``env.delay``, in numeric order.

    Examples:
        >>> grid_point({"overrides": ["env.num_uavs=3", "env.delay=per_task", "seed=1"]})
        ('env.num_uavs=3',)
    """
    return tuple(o for o in env_point(record) if not o.startswith("env.delay="))


def point_order(point: tuple[str, ...]) -> tuple:
    """Sorts grid points by their numbers: ``num_uavs=3`` before ``num_uavs=10``.

    Examples:
        >>> sorted([("env.num_uavs=10",), ("env.num_uavs=3",)], key=point_order)
        [('env.num_uavs=3',), ('env.num_uavs=10',)]
    """
    return tuple((o.split("=")[0], [float(x) for x in re.findall(r"[\d.]+", o.split("=", 1)[-1])])
                 for o in point)


def grid(records: list[dict], refs: list[dict], label: Callable[[tuple], str]) -> dict:
    """Per grid point: each (algorithm, setting, reading)'s utility statistics and score,
    and the references at that point and reading; for Fig. 4b, 4c and 6a-c."""
    cells: dict = {}
    for r in records:
        cells.setdefault((grid_point(r), r["algo"], setting(r), reading(r)), []).append(r)
    ref_cells = {(grid_point(r), r["policy"], reading(r)): r for r in refs}
    points = sorted({k[0] for k in cells} | {k[0] for k in ref_cells}, key=point_order)
    out = []
    for point in points:
        entry = {"point": label(point), "overrides": list(point), "references": [], "runs": []}
        for (pt, policy, read), rec in sorted(ref_cells.items()):
            if pt == point:
                entry["references"].append({
                    "policy": policy, "reading": read, "utility": rec["score"]["utility_mean"],
                    "std": rec["score"].get("utility_std"), "episodes": rec["episodes"],
                    "wall_seconds": rec.get("wall_seconds")})
        for (pt, algo, sett, read), runs in sorted(cells.items()):
            if pt != point:
                continue
            util = metric_values(runs, "utility")
            s = summary_stats(util)
            rnd, opt = (ref_cells.get((point, p, read)) for p in ("random", "optimum"))
            entry["runs"].append({
                "algo": algo, "setting": list(sett), "reading": read,
                "seeds": [r["seed"] for r in runs], "utility": s, "utility_per_seed": util,
                "std": (math.sqrt(sum((v - s["mean"]) ** 2 for v in util) / (len(util) - 1))
                        if len(util) > 1 else None),
                "score": (optimality(s["mean"], rnd["score"]["utility_mean"],
                                     opt["score"]["utility_mean"]) if rnd and opt else None),
                "frames": runs[0]["frames"], "updates": runs[0]["updates"],
                "commits": sorted({r["commit"][:7] for r in runs}),
                # one policy's spread over its scoring episodes (for a one-seed column)
                "episode_std": (runs[0]["score"].get("utility_std") if len(runs) == 1 else None),
                "episodes": runs[0].get("episodes", 16)})
        out.append(entry)
    return {"points": out}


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


def columns_of(g: dict) -> tuple[list[tuple], list[tuple]]:
    """The learned columns ``(algo, setting, reading)`` and the reference columns
    ``(policy, reading)`` of a grid, in order of appearance (references: random,
    greedy, optimum)."""
    learned, refs = [], []
    for e in g["points"]:
        for r in e["runs"]:
            key = column_key(r)
            if key not in learned:
                learned.append(key)
        for r in e["references"]:
            key = reference_key(r)
            if key not in refs and r["policy"] in REFERENCES:
                refs.append(key)
    refs.sort(key=lambda k: (k[1] != "makespan", k[1], REFERENCES.index(k[0])))
    return learned, refs


def column_key(run: dict) -> tuple:
    """The learned column ``(algo, setting, reading)`` of a grid's run entry."""
    return run["algo"], tuple(run["setting"]), run["reading"]


def reference_key(reference: dict) -> tuple:
    """The reference column ``(policy, reading)`` of a grid's reference entry."""
    return reference["policy"], reference["reading"]


def _column_runs(g: dict, column: tuple) -> list[dict]:
    """A learned column's run entries, in the grid's point order."""
    return [r for e in g["points"] for r in e["runs"] if column_key(r) == column]


def one_policy(g: dict, column: tuple) -> bool:
    """Whether every cell of a learned column is one seed's policy: its trend is then
    tested over that policy's scoring episodes, as a reference's is, not over seeds."""
    cells = _column_runs(g, column) if len(column) == 3 else []
    return bool(cells) and all(r["utility"]["n"] == 1 and r.get("episode_std") is not None
                               for r in cells)


def run_stats(r: dict, episodes: bool) -> tuple[float, float | None, int]:
    """``(mean, std, n)`` of a learned cell: over its seeds, or over its one policy's
    scoring episodes (``episodes``)."""
    if episodes:
        return r["utility"]["mean"], r["episode_std"], r["episodes"]
    return r["utility"]["mean"], r["std"], r["utility"]["n"]


ONE_POLICY = " (one policy each: over its 16 episodes, not over seeds)"


def series_of(g: dict, column: tuple) -> list[tuple[float, float | None, int]]:
    """``(mean, std, n)`` of a column at each grid point that has it (a learned column of
    one seed per point: over the policy's episodes, see :func:`one_policy`)."""
    if len(column) == 3:
        episodes = one_policy(g, column)
        return [run_stats(r, episodes) for r in _column_runs(g, column)]
    return [(r["utility"], r["std"], r["episodes"]) for e in g["points"]
            for r in e["references"] if reference_key(r) == column]


def column_name(column: tuple) -> str:
    """A column's label: the algorithm or reference, its settings, a reading other than
    the default.

    Examples:
        >>> column_name(("su_hatd3", (ZERO_SHOT,), "makespan")), column_name(("greedy", "per_task"))
        ('SU-HATD3 (zero-shot from N=5, R=40)', 'greedy (per_task)')
    """
    name = LABELS.get(column[0], column[0])
    extra = [SETTING_LABELS.get(o, o) for o in column[1]] if len(column) == 3 else []
    extra += [] if column[-1] == "makespan" else [column[-1]]
    return name + (f" ({', '.join(extra)})" if extra else "")


def grid_table(g: dict, *, trend: bool) -> str:
    """One row per grid point: each learned column's utility (mean +- 95% CI, seeds) and
    score, and the references; with ``trend``, a last row of verdicts on "rises"."""
    learned, refs = columns_of(g)
    header = ["point"]
    for c in learned:
        header += [f"{column_name(c)}: utility (seeds)", "score"]
    header += [column_name(c) for c in refs]
    rows = []
    for e in g["points"]:
        row = [e["point"]]
        runs = {column_key(r): r for r in e["runs"]}
        for c in learned:
            r = runs.get(c)
            row += (["not yet run", ""] if r is None else
                    [f"{fmt_ci(r['utility']) if r['utility']['n'] > 1 else fmt(r['utility']['mean'])}"
                     f" ({r['utility']['n']})",
                     "" if r["score"] is None else f"{r['score']:.2f}"])
        have = {reference_key(r): r for r in e["references"]}
        row += [fmt(have[c]["utility"]) if c in have else "not yet run" for c in refs]
        rows.append(row)
    if trend and len(g["points"]) > 1:
        n = len(g["points"])
        last = ["rises along the grid?"]
        for c in learned:
            s = series_of(g, c)
            last += [trend_verdict(s) if len(s) == n else "incomplete", ""]
        for c in refs:
            s = series_of(g, c)
            last.append(trend_verdict(s) if len(s) == n else "incomplete")
        rows.append(last)
    return table(header, rows)


def point_label(point: tuple[str, ...]) -> str:
    """A grid point's label in the paper's symbols, or "N=5, R=40" for the defaults.

    Examples:
        >>> point_label(("env.num_uavs=3",)), point_label(())
        ('N=3', 'N=5, R=40')
    """
    return ", ".join(short(o) for o in point) or "N=5, R=40"


# ----------------------------------------------------------------------------- page

MARKER = re.compile(r"(<!-- results:(?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- /results:(?P=name) -->)",
                    re.S)


def fill(page: str, blocks: dict[str, str]) -> str:
    """``page`` with each marked block replaced by ``blocks[name]`` (others untouched).

    Examples:
        >>> fill("a\\n<!-- results:x -->\\nold\\n<!-- /results:x -->\\nb", {"x": "new"})
        'a\\n<!-- results:x -->\\nnew\\n<!-- /results:x -->\\nb'
    """
    def sub(m: re.Match) -> str:
        name = m.group("name")
        if name not in blocks:
            return m.group(0)
        return f"{m.group(1)}{blocks[name].rstrip()}\n{m.group(4)}"
    return MARKER.sub(sub, page)


def write_summary(folder: Path, summary: dict, rows: list[list], header: list[str]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "summary.json").write_text(json.dumps(summary, indent=1, default=list) + "\n")
    with open(folder / "summary.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


#: The settings whose policies come from a Fig. 4a run (at N=5, R=40: that run itself).
FROM_FIG4A = (ZERO_SHOT, WARM_START)
#: How a setting reads in a column's label.
SETTING_LABELS = {ZERO_SHOT: "zero-shot from N=5, R=40",
                  WARM_START: "warm-started from N=5, R=40"}
#: What a figure costs, by the records' wall clock (two runs at once, one core each):
#: runs of 800k frames (55-90 minutes on session 14's 2-core machine, 13-15 on session
#: 15's), or warm starts of 96k frames from Fig. 4a's policies (4.3-7.9 minutes of
#: training on session 14's machine, 2.0-2.3 at N=10 on session 15's).
WARM_COST = "warm-started runs of 96k frames, 2-8 core-minutes each"
COST = {
    "fig4a": "20 runs of 800k frames, 13-90 core-minutes each",
    "fig4b": "3 rates x 3 seeds = 9 runs of 800k frames, 13-90 core-minutes each",
    "fig4c": f"4 points x (2 algorithms x 3 seeds + 3 per_task) = 36 {WARM_COST}, after "
             "Fig. 4a's 3 per_task runs",
    "fig6a": f"3 new points x 9 = 27 {WARM_COST}, after Fig. 4a's 3 per_task runs",
    "fig6b": f"3 new points x 9 = 27 {WARM_COST}, after Fig. 4a's 3 per_task runs",
    "fig6c": f"4 points x 9 = 36 {WARM_COST}, after Fig. 4a's 3 per_task runs",
    "fig6c_ranking": "3 seeds each of SU-HATD3, MADDPG, MATD3 and HADDPG warm-started at "
                     f"f=2000: 6 {WARM_COST} beside the figure's own",
    "fig10": "a fig4a SU-HATD3 policy file, then ~5 core-minutes",
}
PAPER_TRENDS = {"fig6a": "utility rises with N", "fig6b": "utility rises with R",
                "fig6c": "utility rises with f"}
#: The page's image blocks and the files they show, under docs/results/.
FIGURE_FILES = {
    "fig4a_figure": ["fig4a/fig4a.png"], "fig5_figure": ["fig4a/fig5.png"],
    "fig4b_figure": ["fig4b/fig4b.png"],
    **{f"{n}_figure": [f"{n}/{n}_makespan.png", f"{n}/{n}_per_task.png"]
       for n in ("fig6a", "fig6b", "fig6c")},
    "fig10_figure": [f"fig10/{p}.png" for p in ("trained", "greedy", "optimum")],
}
#: The page's table blocks.
TABLE_BLOCKS = ("fig4a", "fig4a_percent", "fig4a_convergence", "fig4a_stability", "fig5",
                "fig4b", "fig4c",
                "fig6a", "fig6b", "fig6c")
SUMMARY_HEADER = ["claim", "paper", "ours (95% CI)", "learner",
                  "budget: frames / updates / minutes per run", "seeds", "episodes", "verdict"]


def learner(runs: list[dict]) -> str:
    """Who produced a number: the structured defaults at the records' commits; for
    warm-started runs, at theirs (not their sources', which are added at the source
    point), and the learner of the Fig. 4a policies they started from.

    Examples:
        >>> learner([{"commit": "0c8dbb1abc"}, {"commit": "0c8dbb1abc"}])
        'structured defaults @ 0c8dbb1'
        >>> learner([{"commit": "1234567ff", "init_from": "p", "source_commit": "23fa7f8aa"},
        ...          {"commit": "23fa7f8aa"}])
        "structured defaults @ 1234567, warm-started from Fig. 4a's policies (@ 23fa7f8)"
    """
    warm = [r for r in runs if "init_from" in r]
    commits = sorted({r["commit"][:7] for r in warm or runs})
    text = f"structured defaults @ {', '.join(commits)}"
    if warm:
        sources = sorted({r["source_commit"][:7] for r in warm})
        text += f", warm-started from Fig. 4a's policies (@ {', '.join(sources)})"
    return text


def budget_of(runs: list[dict]) -> str:
    """Mean frames (k), updates and wall minutes per run; of warm-started runs, theirs
    after their sources' frames.

    Examples:
        >>> budget_of([{"frames": 800000, "updates": 15680, "wall_minutes": 29.6}])
        '800k / 15,680 / 30'
        >>> budget_of([{"frames": 96000, "updates": 1472, "wall_minutes": 12.2,
        ...             "init_from": "p", "source_frames": 800000}])
        "96k / 1,472 / 12 after the source's 800k"
    """
    warm = [r for r in runs if "init_from" in r]
    these = warm or runs
    frames = mean(r["frames"] for r in these)
    updates = mean(r["updates"] for r in these)
    minutes = mean(r["wall_minutes"] for r in these)
    text = f"{frames / 1000:,.0f}k / {updates:,.0f} / {minutes:.0f}"
    if warm:
        text += f" after the source's {mean(r['source_frames'] for r in warm) / 1000:,.0f}k"
    return text


def summary_row(claim: str, paper: str, ours: str, runs: list[dict], seeds: str,
                verdict_: str, episodes: str = "16") -> list[str]:
    return [claim, paper, ours, learner(runs), budget_of(runs), seeds, episodes, verdict_]


def not_run(claim: str, paper: str, figure: str) -> list[str]:
    return [claim, paper, "not yet run", "", "", "", "", f"not yet run ({COST[figure]})"]


def references_row(claim: str, verdicts: str) -> list[str]:
    """A scale figure's row of the references (no training): each one's verdict."""
    return [f"{claim} (references)", "rises", f"references only: {verdicts}",
            "references (no training)", "", "", "16", "per reference, in the column before"]


def not_trained_row(claim: str, figure: str) -> list[str]:
    """A scale figure's row of the runs trained at each point, before any has run."""
    return not_run(f"{claim} (trained at each point)", "rises", figure)


def fig4a_summary(h: dict, runs: list[dict]) -> list[list[str]]:
    """The summary table's rows of Fig. 4a (the percentages, the convergence) and Fig. 5."""
    su = h["algos"].get("su_hatd3")
    rows = []
    for other in PAPER_PERCENT:
        c = h["comparisons"].get(other)
        claim, paper = f"Fig. 4a: SU-HATD3 beats {LABELS[other]}", f"+{PAPER_PERCENT[other]:g}%"
        if c is None:
            rows.append(not_run(claim, paper, "fig4a"))
            continue
        lo, hi = c["percent_above_random_ci95"]
        pair = [r for r in runs if r["algo"] in ("su_hatd3", other)]
        rows.append(summary_row(
            claim, paper, f"{fmt(c['percent_above_random'], 1)}% [{fmt(lo, 1)}, {fmt(hi, 1)}] "
            "of the utility above random", pair, f"{c['n'][0]}/{c['n'][1]}", c["verdict"]))
    for other in PAPER_PERCENT:
        c = h["comparisons"].get(other)
        claim = f"Fig. 4a: SU-HATD3 converges faster than {LABELS[other]}"
        if c is None:
            rows.append(not_run(claim, "fastest", "fig4a"))
            continue
        o = h["algos"][other]
        pair = [r for r in runs if r["algo"] in ("su_hatd3", other)]
        rows.append(summary_row(
            claim, "fastest", f"{fmt_ci(_kilo(su['to_greedy_frames']), 0, sign=False)}k against "
            f"{fmt_ci(_kilo(o['to_greedy_frames']), 0, sign=False)}k frames to greedy's level "
            f"(reached by {su['to_greedy_reached']}/{su['utility']['n']} and "
            f"{o['to_greedy_reached']}/{o['utility']['n']}); "
            f"{fmt_ci(_kilo(su['to_final95_frames']), 0, sign=False)}k against "
            f"{fmt_ci(_kilo(o['to_final95_frames']), 0, sign=False)}k to 95% of the final level",
            pair, f"{c['n'][0]}/{c['n'][1]}",
            f"to greedy: {c['greedy_frames_verdict']}; to 95%: {c['final95_frames_verdict']}"))
    for c in h.get("update_order", {}).values():
        seq, sim = (h["algos"][c[k]] for k in ("sequential", "simultaneous"))
        pair = [r for r in runs if r["algo"] in (c["sequential"], c["simultaneous"])]
        rows.append(summary_row(
            f"Sec. V-A: the sequential update learns more stably ({LABELS[c['sequential']]} "
            f"against {LABELS[c['simultaneous']]})", "more stable",
            f"band of the last 40% of evaluations {fmt_ci(seq['end_band'], 0, sign=False)} "
            f"against {fmt_ci(sim['end_band'], 0, sign=False)} per slot", pair,
            f"{c['n'][0]}/{c['n'][1]}", c["verdict"]))
    for metric, word, digits in (("fidelity", "highest fidelity", 1), ("delay", "lowest delay", 2)):
        claim = f"Fig. 5: SU-HATD3 has the {word}"
        if su is None:
            rows.append(not_run(claim, "yes", "fig4a"))
            continue
        verdicts = [f"vs {LABELS[o]}: {c[f'{metric}_verdict']}"
                    for o, c in h["comparisons"].items() if o in PAPER_PERCENT]
        others = ", ".join(f"{LABELS[o]} {fmt(h['algos'][o][metric]['mean'], digits, sign=False)}"
                           for o in PAPER_PERCENT if o in h["algos"])
        four = [r for r in runs if r["algo"] in ("su_hatd3", *PAPER_PERCENT)]
        rows.append(summary_row(claim, "yes", f"{fmt_ci(su[metric], digits, sign=False)} "
                                f"({others})", four, str(su["utility"]["n"]),
                                "; ".join(verdicts) or "no baseline run"))
    return rows


def rate_of(sett: Sequence[str]) -> str:
    """The actor rate of a Fig. 4b setting.

    Examples:
        >>> rate_of(["algo.updater.actor_lr=0.005", "algo.updater.critic_lr=0.005"])
        '0.005'
    """
    return next((o.split("=")[1] for o in sett if o.startswith("algo.updater.actor_lr=")), "?")


def fig4b_summary(g: dict, runs: list[dict]) -> list[str]:
    """The row of Fig. 4b: is 0.005 the best of the three rates (SU-HATD3, N=5, R=40)?"""
    claim, paper = "Fig. 4b: learning rate 0.005 is the best of 0.05, 0.005, 0.0005", "0.005"
    by_rate = {rate_of(r["setting"]): r for e in g["points"] for r in e["runs"]}
    if "0.005" not in by_rate or len(by_rate) < 2:
        return not_run(claim, paper, "fig4b")
    best = by_rate["0.005"]
    verdicts = []
    for rate, other in sorted(by_rate.items()):
        if rate != "0.005":
            p = welch(best["utility_per_seed"], other["utility_per_seed"])
            verdicts.append(f"vs {rate}: " + verdict(
                best["utility"]["mean"] - other["utility"]["mean"], p,
                (best["utility"]["n"], other["utility"]["n"])))
    ours = ", ".join(f"{rate}: {fmt_ci(c['utility'])}" for rate, c in sorted(by_rate.items()))
    n = "/".join(str(c["utility"]["n"]) for _, c in sorted(by_rate.items()))
    return summary_row(claim, paper, ours, runs, n, "; ".join(verdicts))


#: The structured defaults' three rates (UAV actors, sensor actors, critics): Fig. 4b's context row.
DEFAULT_RATES = ("1e-4", "3e-4", "1e-3")


def fig4b_table(records: list[dict], defaults: list[dict], refs: dict[str, dict]) -> str:
    """Fig. 4b's table: one row per swept rate (set on all three optimizers), then the
    defaults' own three rates (Fig. 4a's SU-HATD3 runs) for context; utility with its 95%
    CI over seeds, score, fidelity and delay, and 0.005's Welch p against each row.

    Examples:
        >>> rec = lambda lr, u: {"overrides": [f"algo.updater.actor_lr={lr}"], "commit": "abc1234",
        ...     "score": {"utility_mean": u, "fidelity_mean": 50.0, "delay_mean": 9.0}}
        >>> refs = {p: {"score": {"utility_mean": v}} for p, v in
        ...         (("random", -900.0), ("greedy", 400.0), ("optimum", 1000.0))}
        >>> table_ = fig4b_table([rec("0.005", 600.0), rec("0.005", 700.0), rec("0.05", -700.0),
        ...                       rec("0.05", -800.0)], [], refs)
        >>> table_.splitlines()[2].split(" | ")[:3]
        ['| 0.05 / 0.05 / 0.05', 'structured defaults @ abc1234', '-750 +- 635']
    """
    rnd, opt = ref_value(refs, "random"), ref_value(refs, "optimum")
    by_rate: dict[str, list[dict]] = {}
    for r in records:
        by_rate.setdefault(rate_of(setting(r)), []).append(r)
    rows_of = [(" / ".join([rate] * 3), rate, by_rate[rate])
               for rate in sorted(by_rate, key=lambda rate: -float(rate))]
    if defaults:
        rows_of.append((" / ".join(DEFAULT_RATES) + " (the defaults: Fig. 4a's SU-HATD3)",
                        None, defaults))
    best = metric_values(by_rate.get("0.005", []), "utility")
    rows = []
    for label, rate, runs in rows_of:
        util = summary_stats(metric_values(runs, "utility"))
        p = welch(best, metric_values(runs, "utility")) if rate != "0.005" and best else None
        rows.append([label, learner(runs), fmt_ci(util), util["n"],
                     f"{optimality(util['mean'], rnd, opt):.2f}" if rnd is not None and opt else "",
                     fmt(mean(metric_values(runs, "fidelity")), 1, sign=False),
                     fmt(mean(metric_values(runs, "delay")), 2, sign=False), fmt_p(p)])
    return table(["rates: UAV actors / sensor actors / critics", "learner",
                  "utility per slot (95% CI)", "seeds", "score", "fidelity", "delay",
                  "0.005 against it: Welch p"], rows)


def trend_summary(figure: str, g: dict, runs: list[dict]) -> list[list[str]]:
    """The rows of Fig. 6a-c: does utility rise along the grid, per learned column (or,
    before any training, per reference)?"""
    claim = f"Fig. {figure[3:]}: {PAPER_TRENDS[figure]}"
    learned, refs = columns_of(g)
    n = len(g["points"])
    verdicts = [f"{column_name(c)}: {trend_verdict(series_of(g, c))}" for c in refs
                if len(series_of(g, c)) == n]
    rows = [references_row(claim, "; ".join(verdicts) or "incomplete")]
    if not any(ZERO_SHOT not in c[1] for c in learned):
        rows.append(not_trained_row(claim, figure))
    for c in learned:
        s = series_of(g, c)
        if len(s) == 1 < n:
            continue  # a column at one point (Fig. 6c's ranking at f=2000) has no trend
        these = [r for r in runs if (r["algo"], setting(r), reading(r)) == c]
        seeds = [r["utility"]["n"] for r in _column_runs(g, c)]
        rows.append(summary_row(f"{claim} ({column_name(c)})", "rises",
                                " -> ".join(fmt(m) for m, _, _ in s), these,
                                "/".join(map(str, seeds)),
                                (trend_verdict(s) + (ONE_POLICY if one_policy(g, c) else ""))
                                if len(s) == n else "incomplete grid"))
    return rows


#: The paper's Fig. 6c at f=2000: SU-HATD3's advantage over each baseline, in percent.
PAPER_PERCENT_F2000 = {"maddpg": 150.0, "matd3": 33.0, "haddpg": 8.0}
RANKING_POINT = ("env.uav_frequency=[2000,2000]",)
#: The scale figures whose text claims SU-HATD3 above every baseline at every point.
OUTPERFORMS = {"fig6a": "N", "fig6b": "R"}


def warm_cells(entry: dict) -> dict[str, dict]:
    """``{algorithm: run entry}`` of a grid point's warm-started columns under the makespan."""
    return {r["algo"]: r for r in entry["runs"]
            if r["setting"] == [WARM_START] and r["reading"] == "makespan"}


def warm_records(runs: list[dict], algos: Sequence[str], point: Sequence[str] | None = None
                 ) -> list[dict]:
    """The warm-started makespan records of ``algos`` (at ``point``, if given)."""
    return [r for r in runs if r["algo"] in algos and setting(r) == (WARM_START,)
            and reading(r) == "makespan" and (point is None or grid_point(r) == tuple(point))]


def outperforms_summary(figure: str, g: dict, runs: list[dict]) -> list[list[str]]:
    """Fig. 6a's and 6b's "SU-HATD3 outperforms the baselines" at every grid point: per
    warm-started baseline column, Welch's test of SU-HATD3's seeds against its seeds at
    each point that has both.

    Examples:
        >>> run = lambda a, u: {"algo": a, "setting": [WARM_START], "reading": "makespan",
        ...                     "utility_per_seed": u, "utility": summary_stats(u)}
        >>> g = {"points": [{"point": "N=3", "runs": [run("su_hatd3", [3.0, 3.2, 3.1]),
        ...                                           run("matd3", [1.0, 1.1, 0.9])]}]}
        >>> rec = {"algo": "su_hatd3", "overrides": [WARM_START], "commit": "abc1234",
        ...        "frames": 96000, "updates": 1536, "wall_minutes": 2.0, "init_from": "p",
        ...        "source_commit": "23fa7f8", "source_frames": 800000}
        >>> row = outperforms_summary("fig6a", g, [rec])[0]
        >>> row[2], row[-1]
        ('N=3: +3 against +1', 'N=3: reproduced')
    """
    claim = f"Fig. {figure[3:]}: SU-HATD3 outperforms the baselines at every {OUTPERFORMS[figure]}"
    cells = [(e["point"], warm_cells(e)) for e in g["points"]]
    others = sorted({a for _, c in cells for a in c if a != "su_hatd3"})
    rows = []
    for other in others:
        ours, verdicts = [], []
        for label, c in cells:
            if "su_hatd3" not in c or other not in c:
                continue
            a, b = c["su_hatd3"]["utility_per_seed"], c[other]["utility_per_seed"]
            ours.append(f"{label}: {fmt(mean(a))} against {fmt(mean(b))}")
            p = welch(a, b)
            verdicts.append(f"{label}: {verdict(mean(a) - mean(b), p, (len(a), len(b)))}")
        if not ours:
            continue
        these = warm_records(runs, ("su_hatd3", other))
        seeds = ", ".join(f"{c['su_hatd3']['utility']['n']}/{c[other]['utility']['n']}"
                          for _, c in cells if "su_hatd3" in c and other in c)
        rows.append(summary_row(f"{claim} (against {LABELS.get(other, other)}, both "
                                "warm-started from N=5, R=40)", "above at every point",
                                "; ".join(ours), these, seeds, "; ".join(verdicts)))
    return rows


def ranking_summary(g: dict, runs: list[dict]) -> list[str]:
    """Fig. 6c's ranking at f=2000 (SU-HATD3 over MADDPG, MATD3 and HADDPG by 150%, 33%
    and 8%): each warm-started baseline's percentage, on the utility above that point's
    random, with its bootstrap 95% CI, and Welch's verdict."""
    claim = "Fig. 6c: at f=2000, SU-HATD3 beats MADDPG, MATD3 and HADDPG"
    paper = ", ".join(f"+{v:g}%" for v in PAPER_PERCENT_F2000.values())
    entry = next((e for e in g["points"] if tuple(e["overrides"]) == RANKING_POINT), None)
    cells = warm_cells(entry) if entry else {}
    rnd = next((r["utility"] for r in (entry or {}).get("references", [])
                if r["policy"] == "random" and r["reading"] == "makespan"), None)
    present = [o for o in PAPER_PERCENT_F2000 if o in cells]
    if "su_hatd3" not in cells or not present or rnd is None:
        return not_run(claim, paper, "fig6c_ranking")
    ours, verdicts = [], []
    for other in PAPER_PERCENT_F2000:
        if other not in cells:
            verdicts.append(f"vs {LABELS[other]}: not yet run")
            continue
        c = compare(cells["su_hatd3"]["utility_per_seed"], cells[other]["utility_per_seed"], rnd)
        lo, hi = c["percent_above_random_ci95"]
        ours.append(f"{LABELS[other]}: {fmt(c['percent_above_random'], 1)}% "
                    f"[{fmt(lo, 1)}, {fmt(hi, 1)}]")
        verdicts.append(f"vs {LABELS[other]}: {c['verdict']}")
    seeds = "/".join(str(cells[a]["utility"]["n"]) for a in ("su_hatd3", *present))
    return summary_row(claim, paper, ", ".join(ours) + " of the utility above random",
                       warm_records(runs, ("su_hatd3", *present), RANKING_POINT), seeds,
                       "; ".join(verdicts))


def point_cells(g: dict, column: tuple) -> dict[tuple, tuple[float, float | None, int]]:
    """``{grid point: (mean, std, n)}`` of one learned or reference column."""
    out = {}
    episodes = one_policy(g, column)
    for e in g["points"]:
        for r in (e["runs"] if len(column) == 3 else e["references"]):
            key = column_key(r) if len(column) == 3 else reference_key(r)
            if key == column:
                out[tuple(e["overrides"])] = (run_stats(r, episodes) if len(column) == 3 else
                                              (r["utility"], r["std"], r["episodes"]))
    return out


def short(override: str) -> str:
    """An override in the paper's symbols: ``env.num_uavs=5`` -> ``N=5``.

    Examples:
        >>> short("env.num_sensors=40"), short("env.uav_frequency=[250,250]")
        ('R=40', 'f=[250,250]')
    """
    key, _, value = override.removeprefix("env.").partition("=")
    return f"{SYMBOLS.get(key, key)}={value}"


SYMBOLS = {"num_uavs": "N", "num_sensors": "R", "uav_frequency": "f"}


def pairwise_rises(cells: dict[tuple, tuple], lo: str, hi: str) -> list[str]:
    """Verdicts on "utility rises from ``lo`` to ``hi``" at every point that has both.

    Examples:
        >>> cells = {("env.num_sensors=20", "env.num_uavs=5"): (1.0, 0.1, 3),
        ...          ("env.num_sensors=50", "env.num_uavs=5"): (2.0, 0.1, 3)}
        >>> pairwise_rises(cells, "env.num_sensors=20", "env.num_sensors=50")
        ['R 20->50 at N=5: reproduced']
    """
    out = []
    for key, (m1, s1, n1) in sorted(cells.items(), key=lambda kv: point_order(kv[0])):
        other = tuple(sorted(hi if o == lo else o for o in key))
        if lo not in key or other not in cells:
            continue
        m2, s2, n2 = cells[other]
        fixed = ", ".join(short(o) for o in key if o != lo)
        name, a = short(lo).split("=")
        out.append(f"{name} {a}->{hi.split('=')[1]} at {fixed}: "
                   + verdict(m2 - m1, welch_from_stats(m2, s2, n2, m1, s1, n1), (n2, n1)))
    return out


def fig4c_summary(g: dict, runs: list[dict]) -> list[list[str]]:
    """Fig. 4c's rows: utility rises with R at each N and with N at each R, per learned
    column (or, before any training, per reference)."""
    claim = "Fig. 4c: utility rises with R (same N) and with N (same R)"
    learned, refs = columns_of(g)
    if not learned and not refs:
        return [not_run(claim, "rises", "fig4c")]
    pairs = (("env.num_sensors=20", "env.num_sensors=50"), ("env.num_uavs=5", "env.num_uavs=10"))

    def verdicts(column):
        cells = point_cells(g, column)
        return "; ".join(v for lo, hi in pairs for v in pairwise_rises(cells, lo, hi)) or \
            "incomplete grid"
    rows = [references_row(claim, " / ".join(f"{column_name(c)}: {verdicts(c)}" for c in refs))]
    if not any(ZERO_SHOT not in c[1] for c in learned):
        rows.append(not_trained_row(claim, "fig4c"))
    for c in learned:
        cells = point_cells(g, c)
        these = [r for r in runs if (r["algo"], setting(r), reading(r)) == c]
        ours = ", ".join(f"{point_label(k)}: {fmt(v[0])}"
                         for k, v in sorted(cells.items(), key=lambda kv: point_order(kv[0])))
        seeds = [r["utility"]["n"] for r in _column_runs(g, c)]
        rows.append(summary_row(f"{claim} ({column_name(c)})", "rises", ours, these,
                                "/".join(map(str, seeds)),
                                verdicts(c) + (ONE_POLICY if one_policy(g, c) else "")))
    return rows


def fig10_summary(results: Path) -> list[str]:
    """Fig. 10's row, from ``fig10/summary.json`` (``scripts/fig10_trajectories.py``)."""
    claim = "Fig. 10: the UAVs move toward the sensor-dense regions"
    path = results / "fig10" / "summary.json"
    if not path.is_file():
        return not_run(claim, "yes", "fig10")
    s = json.loads(path.read_text())
    t, pol = s["policies"]["trained"], s["policies"]
    ours = (f"coverage distance (sensor to nearest UAV) {t['start_mean']:.0f} m -> "
            f"{t['end_mean']:.0f} m "
            f"(greedy {pol['greedy']['end_mean']:.0f} m, optimum "
            f"{pol['optimum']['end_mean']:.0f} m)" if "optimum" in pol else "")
    return [claim, "yes", ours, s["learner"], s.get("budget", ""), "1", str(s["episodes"]),
            s["verdict"]]


#: The grid point of Fig. 6a and 6b that is Fig. 4a's (N=5, R=40).
SHARED_POINT = {"fig6a": "env.num_uavs=5", "fig6b": "env.num_sensors=40"}




def from_fig4a(record: dict) -> str | None:
    """The setting (zero-shot or warm start) by which a record's policy comes from a Fig.
    4a run, or None.

    Examples:
        >>> from_fig4a({"overrides": ["env.num_uavs=3", WARM_START]}) == WARM_START
        True
        >>> from_fig4a({"overrides": ["env.num_uavs=3"]}) is None
        True
    """
    return next((s for s in FROM_FIG4A if s in setting(record)), None)


def source_name(record: dict) -> str:
    """The name of the Fig. 4a run whose policy file a zero-shot or warm-started record
    started from (its ``init_from`` or ``source``; else its algorithm's run of its seed).

    Examples:
        >>> source_name({"init_from": "docs/results/fig4a/runs/su_hatd3_seed2_per_task.policy.pt"})
        'su_hatd3_seed2_per_task'
        >>> source_name({"algo": "maddpg", "seed": 1})
        'maddpg_seed1'
    """
    path = record.get("init_from") or record.get("source")
    if path is None:
        return f"{record['algo']}_seed{record['seed']}"
    return Path(path).name.removesuffix(".policy.pt")


def source_runs(runs: list[dict], fig4a_runs: list[dict], override: str) -> list[dict]:
    """The Fig. 4a runs that the zero-shot and warm-started columns of ``runs`` come from,
    placed at their own point (``override``) in those columns: at N=5, R=40 such a column's
    value is its source run itself (same algorithm, seed and reading of eq. 12)."""
    by_name = {r["name"]: r for r in fig4a_runs if not grid_point(r) and not setting(r)}
    wanted = {(source_name(r), reading(r), from_fig4a(r)) for r in runs if from_fig4a(r)}
    return [at_point(by_name[name], override, how) for name, read, how in sorted(wanted)
            if name in by_name and reading(by_name[name]) == read]


def with_shared_point(figure: str, runs: list[dict], refs: list[dict], fig4a_runs: list[dict],
                      fig4a_refs: list[dict]) -> tuple[list[dict], list[dict]]:
    """Fig. 6a's or 6b's records with Fig. 4a's at N=5, R=40 (its point in their grid):
    Fig. 4a's references; its runs of the algorithms trained from scratch in ``runs``;
    the source runs of the zero-shot and warm-started columns (:func:`source_runs`)."""
    override = SHARED_POINT[figure]
    algos = {r["algo"] for r in runs if not from_fig4a(r)}
    runs = runs + [at_point(r, override) for r in fig4a_runs if r["algo"] in algos]
    runs = runs + source_runs(runs, fig4a_runs, override)
    return runs, refs + [at_point(r, override) for r in fig4a_refs]


def at_point(record: dict, override: str, *extra: str) -> dict:
    """A Fig. 4a record placed at a grid point of another figure (its overrides + one),
    with ``extra`` settings (``ZERO_SHOT``: the source of that point's zero-shot column).

    Examples:
        >>> at_point({"overrides": ["env.delay=per_task"]}, "env.num_uavs=5")["overrides"]
        ['env.num_uavs=5', 'env.delay=per_task']
        >>> at_point({"overrides": []}, "env.num_uavs=5", ZERO_SHOT)["overrides"]
        ['env.num_uavs=5', 'zero_shot_from=fig4a']
    """
    return {**record, "overrides": [override, *record.get("overrides", []), *extra]}


def build(results: Path) -> dict[str, str]:
    """Computes every figure's statistics from ``results`` (``docs/results``), writes
    their summary files, and returns the page's blocks (the summary table included)."""
    blocks: dict[str, str] = {}
    summary: list[list[str]] = []
    fig4a_refs = load_records(results / "fig4a" / "references")
    refs0 = references_by_point(fig4a_refs).get((), {})
    fig4a_runs = load_records(results / "fig4a" / "runs")
    runs = [r for r in fig4a_runs if not r.get("overrides")]  # the headline: the defaults
    if runs and all(p in refs0 for p in REFERENCES):
        h = headline(runs, refs0)
        blocks.update(fig4a_tables(h))
        order = sorted(runs, key=lambda r: (ALGOS.index(r["algo"]) if r["algo"] in ALGOS
                                            else len(ALGOS), r["seed"]))
        rows = [[r["algo"], r["seed"], r["frames"], r["updates"], r["wall_minutes"],
                 *(r["score"][f"{m}_mean"] for m in ("utility", "return", "fidelity", "delay"))]
                for r in order]
        write_summary(results / "fig4a", h, rows, ["algo", "seed", "frames", "updates",
                                                   "wall_minutes", "utility", "return",
                                                   "fidelity", "delay"])
        summary += fig4a_summary(h, runs)
    else:
        summary += fig4a_summary({"algos": {}, "comparisons": {}}, [])
    for name in ("fig4b", "fig4c", "fig6a", "fig6b", "fig6c"):
        refs = fig4a_refs if name == "fig4b" else load_records(results / name / "references")
        runs = load_records(results / name / "runs") + load_records(results / name / "zero_shot")
        if name in SHARED_POINT:
            runs, refs = with_shared_point(name, runs, refs, fig4a_runs, fig4a_refs)
        g = grid(runs, refs, point_label)
        if name == "fig4b":
            summary.append(fig4b_summary(g, runs))
        elif name == "fig4c":
            summary += fig4c_summary(g, runs)
        elif g["points"]:
            summary += trend_summary(name, g, runs)
            if name in OUTPERFORMS:
                summary += outperforms_summary(name, g, runs)
            if name == "fig6c":
                summary.append(ranking_summary(g, runs))
        else:
            summary.append(not_run(f"Fig. {name[3:]}: {PAPER_TRENDS[name]}", "rises", name))
        if not runs and (name == "fig4b" or not refs):
            continue
        blocks[name] = (fig4b_table(runs, [r for r in fig4a_runs if r["algo"] == "su_hatd3"
                                           and not r.get("overrides")], refs0)
                        if name == "fig4b" else grid_table(g, trend=name != "fig4c"))
        rows = [[e["point"], r["algo"], " ".join(r["setting"]), r["reading"],
                 r["utility"]["mean"], r["utility"]["ci95"], r["utility"]["n"], r["score"]]
                for e in g["points"] for r in e["runs"]]
        rows += [[e["point"], r["policy"], "reference", r["reading"], r["utility"], None,
                  r["episodes"], None] for e in g["points"] for r in e["references"]]
        write_summary(results / name, g, rows, ["point", "policy", "setting", "reading",
                                                "utility_mean", "utility_ci95", "n", "score"])
    summary.append(fig10_summary(results))
    blocks["summary"] = table(SUMMARY_HEADER, summary)
    for name, paths in FIGURE_FILES.items():  # the figures that exist (scripts/results_figures.py)
        have = [p for p in paths if (results / p).is_file()]
        blocks[name] = "\n".join(f"![{Path(p).stem}](results/{p})" for p in have)
    for name in TABLE_BLOCKS:  # a table without records says so
        folder = "fig4a" if name.startswith(("fig4a", "fig5")) else name
        blocks.setdefault(name, f"*No records yet* (`docs/results/{folder}/runs/`).")
    return blocks


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=ROOT / "docs" / "results")
    parser.add_argument("--page", type=Path, default=ROOT / "docs" / "results.md")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if the page differs from what the records give")
    args = parser.parse_args(argv)
    if not args.page.is_file():
        parser.error(f"no page at {str(args.page)!r}")
    blocks = build(args.results)
    page = args.page.read_text()
    new = fill(page, blocks)
    if args.check:
        if new != page:
            print(f"{args.page} is out of date: run python scripts/results_page.py", file=sys.stderr)
            return 1
        return 0
    args.page.write_text(new)
    print(f"{args.page}: {len(blocks)} blocks from {args.results}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
