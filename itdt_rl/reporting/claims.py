"""The results page's summary: one row per claim of the paper (claim, paper, ours,
learner, budget, seeds, episodes, verdict)."""
from __future__ import annotations

import json
from pathlib import Path
from statistics import mean

from itdt_rl.reporting.aggregates import (
    column_runs,
    columns_of,
    one_policy,
    point_cells,
    ranking_cells,
    series_of,
    warm_cells,
)
from itdt_rl.reporting.constants import (
    COST,
    LABELS,
    ONE_POLICY,
    OUTPERFORMS,
    PAPER_PERCENT,
    PAPER_PERCENT_F2000,
    PAPER_TRENDS,
    RANKING_POINT,
    WARM_START,  # noqa: F401 (doctests)
    ZERO_SHOT,
)
from itdt_rl.reporting.formatting import (
    budget_of,
    column_name,
    fmt,
    fmt_ci,
    kilo,
    learner,
    point_label,
    short,
)
from itdt_rl.reporting.records import point_order, rate_of, reading, setting, warm_records
from itdt_rl.reporting.statistics import (  # noqa: F401 (doctests)
    compare,
    summary_stats,
    trend_verdict,
    verdict,
    welch,
    welch_from_stats,
)


def summary_row(claim: str, paper: str, ours: str, runs: list[dict], seeds: str,
                verdict_: str, episodes: str = "16") -> list[str]:
    """A summary row: the claim, the paper's and our numbers, who produced them, the
    budget, the seeds, the scoring episodes and the verdict.

    Examples:
        >>> run = {"commit": "abc1234ff", "frames": 800000, "updates": 15680, "wall_minutes": 29.6}
        >>> summary_row("Fig. 4a: SU-HATD3 beats MADDPG", "+39%", "+17.6%", [run], "3/3",
        ...             "reproduced")[3:]
        ['structured defaults @ abc1234', '800k / 15,680 / 30', '3/3', '16', 'reproduced']
    """
    return [claim, paper, ours, learner(runs), budget_of(runs), seeds, episodes, verdict_]



def not_run(claim: str, paper: str, figure: str) -> list[str]:
    """A summary row of a claim without records: what running it costs.

    Examples:
        >>> not_run("Fig. 10: the UAVs move toward the sensors", "yes", "fig10")[-1]
        'not yet run (a fig4a SU-HATD3 policy file, then ~5 core-minutes)'
    """
    return [claim, paper, "not yet run", "", "", "", "", f"not yet run ({COST[figure]})"]



def references_rows(claim: str, columns: dict[str, tuple[str, str]]) -> list[list[str]]:
    """A scale figure's rows of the references (no training), one per reference column
    ``{name: (its values along the grid, its verdict)}``.

    Examples:
        >>> row = references_rows("Fig. 6a: utility rises with N",
        ...                       {"greedy": ("+300 -> +500", "reproduced")})[0]
        >>> row[0]
        'Fig. 6a: utility rises with N (greedy, reference)'
        >>> row[2:4], row[-2:]
        (['+300 -> +500', 'reference (no training)'], ['16', 'reproduced'])
    """
    return [[f"{claim} ({name}, reference)", "rises", ours, "reference (no training)", "", "",
             "16", verdict_] for name, (ours, verdict_) in columns.items()]



def not_trained_row(claim: str, figure: str) -> list[str]:
    """A scale figure's row of the runs trained at each point, before any has run.

    Examples:
        >>> not_trained_row("Fig. 6a: utility rises with N", "fig6a")[:3]
        ['Fig. 6a: utility rises with N (trained at each point)', 'rises', 'not yet run']
    """
    return not_run(f"{claim} (trained at each point)", "rises", figure)



def fig4a_summary(h: dict, runs: list[dict]) -> list[list[str]]:
    """The summary table's rows of Fig. 4a (the percentages, the convergence) and Fig. 5.

    Examples:
        >>> fig4a_summary({"algos": {}, "comparisons": {}}, [])[0][:3]
        ['Fig. 4a: SU-HATD3 beats MADDPG', '+39%', 'not yet run']
    """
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
            claim, "fastest", f"{fmt_ci(kilo(su['to_greedy_frames']), 0, sign=False)}k against "
            f"{fmt_ci(kilo(o['to_greedy_frames']), 0, sign=False)}k frames to greedy's level "
            f"(reached by {su['to_greedy_reached']}/{su['utility']['n']} and "
            f"{o['to_greedy_reached']}/{o['utility']['n']}); "
            f"{fmt_ci(kilo(su['to_final95_frames']), 0, sign=False)}k against "
            f"{fmt_ci(kilo(o['to_final95_frames']), 0, sign=False)}k to 95% of the final level",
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



def fig4b_summary(g: dict, runs: list[dict]) -> list[str]:
    """The row of Fig. 4b: is 0.005 the best of the three rates (SU-HATD3, N=5, R=40)?

    Examples:
        >>> fig4b_summary({"points": []}, [])[1:3]
        ['0.005', 'not yet run']
    """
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



def trend_summary(figure: str, g: dict, runs: list[dict]) -> list[list[str]]:
    """The rows of Fig. 6a-c: does utility rise along the grid, per learned column (or,
    before any training, per reference)?

    Examples:
        >>> ref = lambda u: {"policy": "greedy", "reading": "makespan", "utility": u, "std": 10.0,
        ...                  "episodes": 16}
        >>> g = {"points": [{"point": "N=3", "runs": [], "references": [ref(300.0)]},
        ...                 {"point": "N=7", "runs": [], "references": [ref(500.0)]}]}
        >>> row = trend_summary("fig6a", g, [])[0]  # 16 episodes each, std 10: p << 0.05
        >>> row[0], row[2], row[-1]
        ('Fig. 6a: utility rises with N (greedy, reference)', '+300 -> +500', 'reproduced')
    """
    claim = f"Fig. {figure[3:]}: {PAPER_TRENDS[figure]}"
    learned, refs = columns_of(g)
    n = len(g["points"])
    rows = references_rows(claim, {
        column_name(c): (" -> ".join(fmt(m) for m, _, _ in series_of(g, c)),
                         trend_verdict(series_of(g, c)) if len(series_of(g, c)) == n
                         else "incomplete grid") for c in refs})
    if not any(ZERO_SHOT not in c[1] for c in learned):
        rows.append(not_trained_row(claim, figure))
    for c in learned:
        s = series_of(g, c)
        if len(s) == 1 < n:
            continue  # a column at one point (Fig. 6c's ranking at f=2000) has no trend
        these = [r for r in runs if (r["algo"], setting(r), reading(r)) == c]
        seeds = [r["utility"]["n"] for r in column_runs(g, c)]
        rows.append(summary_row(f"{claim} ({column_name(c)})", "rises",
                                " -> ".join(fmt(m) for m, _, _ in s), these,
                                "/".join(map(str, seeds)),
                                (trend_verdict(s) + (ONE_POLICY if one_policy(g, c) else ""))
                                if len(s) == n else "incomplete grid"))
    return rows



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
    random, with its bootstrap 95% CI, and Welch's verdict.

    Examples:
        >>> ranking_summary({"points": []}, [])[2]
        'not yet run'
    """
    claim = "Fig. 6c: at f=2000, SU-HATD3 beats MADDPG, MATD3 and HADDPG"
    paper = ", ".join(f"+{v:g}%" for v in PAPER_PERCENT_F2000.values())
    cells, rnd = ranking_cells(g)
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
    column (or, before any training, per reference).

    Examples:
        >>> fig4c_summary({"points": []}, [])[0][2]
        'not yet run'
    """
    claim = "Fig. 4c: utility rises with R (same N) and with N (same R)"
    learned, refs = columns_of(g)
    if not learned and not refs:
        return [not_run(claim, "rises", "fig4c")]
    pairs = (("env.num_sensors=20", "env.num_sensors=50"), ("env.num_uavs=5", "env.num_uavs=10"))

    def verdicts(column):
        cells = point_cells(g, column)
        return "; ".join(v for lo, hi in pairs for v in pairwise_rises(cells, lo, hi)) or \
            "incomplete grid"

    def values(column):
        return ", ".join(f"{point_label(k)}: {fmt(v[0])}" for k, v in
                         sorted(point_cells(g, column).items(), key=lambda kv: point_order(kv[0])))
    rows = references_rows(claim, {column_name(c): (values(c), verdicts(c)) for c in refs})
    if not any(ZERO_SHOT not in c[1] for c in learned):
        rows.append(not_trained_row(claim, "fig4c"))
    for c in learned:
        these = [r for r in runs if (r["algo"], setting(r), reading(r)) == c]
        ours = values(c)
        seeds = [r["utility"]["n"] for r in column_runs(g, c)]
        rows.append(summary_row(f"{claim} ({column_name(c)})", "rises", ours, these,
                                "/".join(map(str, seeds)),
                                verdicts(c) + (ONE_POLICY if one_policy(g, c) else "")))
    return rows



def fig10_summary(results: Path) -> list[str]:
    """Fig. 10's row, from ``fig10/summary.json`` (``scripts/fig10_trajectories.py``).

    Examples:
        >>> fig10_summary(Path("no/such/results"))[2]
        'not yet run'
    """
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
