"""The results page's first screen: the headline table (every algorithm at N=5, R=40
against the references and the paper's percentages) and one short line per claim of the
paper (claim, paper, ours, verdict), from the same statistics as the figures' sections."""
from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from statistics import mean

from itdt_rl.reporting.aggregates import point_cells, ranking_cells, series_of, warm_cells
from itdt_rl.reporting.claims import pairwise_rises
from itdt_rl.reporting.constants import (
    LABELS,
    OUTPERFORMS,
    PAPER_PERCENT,
    PAPER_PERCENT_F2000,
    PAPER_TRENDS,
    REFERENCES,
    WARM_START,
)
from itdt_rl.reporting.formatting import fmt, fmt_ci, kilo
from itdt_rl.reporting.records import rate_of
from itdt_rl.reporting.statistics import compare, optimality, trend_verdict, verdict, welch
from itdt_rl.utils.markdown import markdown_table as table

#: The headline table's header (README.md shows the same table).
HEADLINE_HEADER = ["algorithm", "seeds", "utility per slot (95% CI)", "score",
                   "SU-HATD3 above it (95% CI)", "paper", "verdict"]
#: The short claims' header.
CLAIMS_HEADER = ["claim", "paper", "ours", "verdict"]
#: The column whose trend stands for a scale figure: SU-HATD3 warm-started from Fig. 4a.
MAIN_COLUMN = ("su_hatd3", (WARM_START,), "makespan")
NOT_RUN = "not yet run"


def overall(verdicts: Sequence[str]) -> str:
    """One verdict for a claim tested several times (against each baseline, at each point).

    Examples:
        >>> overall(["reproduced", "reproduced"]), overall(["refuted", "not significant at n=5/5"])
        ('reproduced', 'refuted in 1 of 2 tests, the rest not significant')
        >>> overall(["reproduced", "not significant at n=5/5", "not significant at n=5/5"])
        'reproduced in 1 of 3 tests, the rest not significant'
        >>> overall(["not significant at n=5/5"] * 2), overall([])
        ('not significant at n=5/5', 'not yet run')
    """
    if not verdicts:
        return NOT_RUN
    if len(set(verdicts)) == 1:
        return verdicts[0]
    n, good, bad = len(verdicts), verdicts.count("reproduced"), verdicts.count("refuted")
    if bad:
        text = f"refuted in {bad} of {n} tests"
        if good:
            return text + f", reproduced in {good}"
        return text + (", the rest not significant" if bad < n else "")
    if good:
        return f"reproduced in {good} of {n} tests, the rest not significant"
    return "not significant"


def percent_text(c: dict) -> str:
    """SU-HATD3's lead in percent of the utility above random, with its bootstrap CI.

    Examples:
        >>> percent_text({"percent_above_random": 19.14, "percent_above_random_ci95": (10.6, 33.5)})
        '+19.1% [+10.6, +33.5]'
    """
    lo, hi = c["percent_above_random_ci95"]
    return f"{fmt(c['percent_above_random'], 1)}% [{fmt(lo, 1)}, {fmt(hi, 1)}]"


def headline_table(h: dict) -> str:
    """Every algorithm's utility per slot and score at N=5, R=40, SU-HATD3's lead over it
    (on the utility above random) against the paper's, the verdict, and the references.

    Examples:
        >>> h = {"references": {"random": -800.0, "greedy": 400.0, "optimum": 1200.0},
        ...      "algos": {"su_hatd3": {"utility": {"mean": 200.0, "ci95": 248.4, "n": 3},
        ...                             "score": 0.5}}, "comparisons": {}}
        >>> print(headline_table(h).splitlines()[2])
        | SU-HATD3 | 3 | +200 +- 248 | 0.50 |  |  |  |
    """
    refs, rows = h["references"], []
    for algo, e in h["algos"].items():
        c = h["comparisons"].get(algo)
        paper = PAPER_PERCENT.get(algo)
        rows.append([LABELS.get(algo, algo), str(e["utility"]["n"]), fmt_ci(e["utility"]),
                     f"{e['score']:.2f}", percent_text(c) if c else "",
                     "" if c is None else f"+{paper:g}%" if paper else "(not in the paper)",
                     c["verdict"] if c else ""])
    for p in REFERENCES:
        if refs.get(p) is not None:
            score = optimality(refs[p], refs["random"], refs["optimum"])
            rows.append([f"{p} (reference)", "", fmt(refs[p], 1), f"{score:.2f}", "", "", ""])
    return table(HEADLINE_HEADER, rows)


def answer_line(h: dict) -> str:
    """The page's answer in one sentence, from the headline's means.

    Examples:
        >>> h = {"references": {"random": -880.0, "greedy": 424.0, "optimum": 950.0},
        ...      "algos": {"su_hatd3": {"utility": {"mean": 667.0}, "score": 0.85},
        ...                "matd3": {"utility": {"mean": 431.0}, "score": 0.72}}}
        >>> head, rest = answer_line(h).split(": ", 1)
        >>> head
        '**SU-HATD3 ends highest** of the 2 learners at N=5, R=40'
        >>> rest.split("; ")
        ['+667 per slot (score 0.85), against MATD3 +431', 'greedy +424, the exact per-slot optimum +950.']
    """
    algos, refs = h["algos"], h["references"]
    su = algos.get("su_hatd3")
    if su is None:
        return "*No SU-HATD3 records yet.*"
    best = max(e["utility"]["mean"] for e in algos.values())
    lead = ("**SU-HATD3 ends highest**" if su["utility"]["mean"] == best
            else "SU-HATD3 does not end highest")
    others = ", ".join(f"{LABELS.get(a, a)} {fmt(e['utility']['mean'])}"
                       for a, e in algos.items() if a != "su_hatd3")
    return (f"{lead} of the {len(algos)} learners at N=5, R=40: {fmt(su['utility']['mean'])} "
            f"per slot (score {su['score']:.2f}), against {others}; greedy "
            f"{fmt(refs['greedy'])}, the exact per-slot optimum {fmt(refs['optimum'])}.")


def fig4a_claims(h: dict) -> list[list[str]]:
    """The short lines of Fig. 4a (the percentages, convergence), Sec. V-A and Fig. 5.

    Examples:
        >>> fig4a_claims({"algos": {}, "comparisons": {}})[0]
        ['Fig. 4a: SU-HATD3 beats MADDPG', '+39%', 'not yet run', 'not yet run']
    """
    comps, algos = h["comparisons"], h["algos"]
    rows = [[f"Fig. 4a: SU-HATD3 beats {LABELS[o]}", f"+{p:g}%",
             percent_text(comps[o]) if o in comps else NOT_RUN,
             comps[o]["verdict"] if o in comps else NOT_RUN] for o, p in PAPER_PERCENT.items()]
    present = [o for o in PAPER_PERCENT if o in comps]
    if not present:
        return rows
    frames = lambda a: fmt(kilo(algos[a]["to_greedy_frames"])["mean"], 0, sign=False) + "k"  # noqa: E731
    rows.append(["Fig. 4a: SU-HATD3 converges fastest", "fastest",
                 f"{frames('su_hatd3')} frames to greedy's level; "
                 + ", ".join(f"{LABELS[o]} {frames(o)}" for o in present),
                 overall([comps[o][f"{k}_frames_verdict"] for o in present
                          for k in ("greedy", "final95")])])
    order = list(h.get("update_order", {}).values())
    if order:
        band = lambda a: fmt(algos[a]["end_band"]["mean"], 0, sign=False)  # noqa: E731
        rows.append(["Sec. V-A: the sequential update learns more stably", "more stable",
                     "late band " + "; ".join(f"{LABELS[c['sequential']]} {band(c['sequential'])} "
                                              f"against {LABELS[c['simultaneous']]} "
                                              f"{band(c['simultaneous'])}" for c in order),
                     overall([c["verdict"] for c in order])])
    for metric, word, digits in (("fidelity", "highest fidelity", 1), ("delay", "lowest delay", 2)):
        value = lambda a: fmt(algos[a][metric]["mean"], digits, sign=False)  # noqa: E731
        rows.append([f"Fig. 5: SU-HATD3 has the {word}", "yes",
                     f"{value('su_hatd3')} (" + ", ".join(f"{LABELS[o]} {value(o)}"
                                                          for o in present) + ")",
                     overall([comps[o][f"{metric}_verdict"] for o in present])])
    return rows


def fig4b_claim(g: dict) -> list[str]:
    """Fig. 4b's short line: is 0.005 the best of the three rates?

    Examples:
        >>> fig4b_claim({"points": []})[2:]
        ['not yet run', 'not yet run']
    """
    claim = ["Fig. 4b: learning rate 0.005 is the best", "0.005"]
    by_rate = {rate_of(r["setting"]): r for e in g["points"] for r in e["runs"]}
    if "0.005" not in by_rate or len(by_rate) < 2:
        return [*claim, NOT_RUN, NOT_RUN]
    best = by_rate["0.005"]
    verdicts = [verdict(best["utility"]["mean"] - r["utility"]["mean"],
                        welch(best["utility_per_seed"], r["utility_per_seed"]),
                        (best["utility"]["n"], r["utility"]["n"]))
                for rate, r in sorted(by_rate.items()) if rate != "0.005"]
    ours = ", ".join(f"{rate}: {fmt(r['utility']['mean'])}" for rate, r in sorted(by_rate.items()))
    return [*claim, ours, overall(verdicts)]


def _main_series(g: dict) -> list[tuple[float, float | None, int]]:
    return series_of(g, MAIN_COLUMN) if g["points"] else []


def trend_claim(figure: str, g: dict) -> list[str]:
    """A scale figure's short line: does SU-HATD3's utility (warm-started at each point
    from its N=5, R=40 policy) rise along the grid?

    Examples:
        >>> trend_claim("fig6a", {"points": []})
        ['Fig. 6a: utility rises with N', 'rises', 'not yet run', 'not yet run']
    """
    claim = [f"Fig. {figure[3:]}: {PAPER_TRENDS[figure]}", "rises"]
    s = _main_series(g)
    if not s:
        return [*claim, NOT_RUN, NOT_RUN]
    labels = [e["point"] for e in g["points"]]
    ours = f"SU-HATD3, {labels[0]} to {labels[-1]}: " + " -> ".join(fmt(m) for m, _, _ in s)
    return [*claim, ours, trend_verdict(s) if len(s) == len(labels) else "incomplete grid"]


def fig4c_claim(g: dict) -> list[str]:
    """Fig. 4c's short line: SU-HATD3's steps R 20 -> 50 (same N) and N 5 -> 10 (same R).

    Examples:
        >>> fig4c_claim({"points": []})[2]
        'not yet run'
    """
    claim = ["Fig. 4c: utility rises with R and with N", "rises"]
    cells = point_cells(g, MAIN_COLUMN) if g["points"] else {}
    verdicts = [v.rsplit(": ", 1)[1] for lo, hi in (("env.num_sensors=20", "env.num_sensors=50"),
                                                   ("env.num_uavs=5", "env.num_uavs=10"))
                for v in pairwise_rises(cells, lo, hi)]
    if not verdicts:
        return [*claim, NOT_RUN, NOT_RUN]
    rises = sum(v == "reproduced" for v in verdicts)
    return [*claim, f"SU-HATD3: {rises} of {len(verdicts)} steps rise significantly",
            overall(verdicts)]


def outperforms_claim(figure: str, g: dict) -> list[str]:
    """Fig. 6a's or 6b's short line: SU-HATD3 above every baseline at every point (both
    warm-started), counted over the (point, baseline) pairs.

    Examples:
        >>> outperforms_claim("fig6b", {"points": []})[2]
        'not yet run'
    """
    claim = [f"Fig. {figure[3:]}: SU-HATD3 above the baselines at every {OUTPERFORMS[figure]}",
             "above"]
    verdicts, above = [], 0
    for e in g["points"]:
        cells = warm_cells(e)
        for other in sorted(cells.keys() - {"su_hatd3"}):
            if "su_hatd3" not in cells:
                continue
            a, b = cells["su_hatd3"]["utility_per_seed"], cells[other]["utility_per_seed"]
            above += mean(a) > mean(b)
            verdicts.append(verdict(mean(a) - mean(b), welch(a, b), (len(a), len(b))))
    if not verdicts:
        return [*claim, NOT_RUN, NOT_RUN]
    return [*claim, f"above in {above} of {len(verdicts)} (point, baseline) pairs",
            overall(verdicts)]


def ranking_claim(g: dict) -> list[str]:
    """Fig. 6c's short line at f=2000: SU-HATD3 over each baseline, warm-started there.

    Examples:
        >>> ranking_claim({"points": []})[1:3]
        ['+150%, +33%, +8%', 'not yet run']
    """
    claim = ["Fig. 6c: at f=2000, SU-HATD3 beats the baselines",
             ", ".join(f"+{v:g}%" for v in PAPER_PERCENT_F2000.values())]
    cells, rnd = ranking_cells(g)
    present = [o for o in PAPER_PERCENT_F2000 if o in cells]
    if "su_hatd3" not in cells or not present or rnd is None:
        return [*claim, NOT_RUN, NOT_RUN]
    comps = {o: compare(cells["su_hatd3"]["utility_per_seed"], cells[o]["utility_per_seed"], rnd)
             for o in present}
    return [*claim, ", ".join(f"{LABELS[o]} {fmt(c['percent_above_random'], 1)}%"
                              for o, c in comps.items()),
            overall([c["verdict"] for c in comps.values()])]


def fig10_claim(results: Path) -> list[str]:
    """Fig. 10's short line, from ``fig10/summary.json``.

    Examples:
        >>> fig10_claim(Path("no/such/results"))[2]
        'not yet run'
    """
    claim = ["Fig. 10: the UAVs move toward the sensor-dense regions", "yes"]
    path = results / "fig10" / "summary.json"
    if not path.is_file():
        return [*claim, NOT_RUN, NOT_RUN]
    s = json.loads(path.read_text())
    t, pol = s["policies"]["trained"], s["policies"]
    ours = f"coverage distance {t['start_mean']:.0f} m -> {t['end_mean']:.0f} m"
    if "greedy" in pol:
        ours += f" (greedy {pol['greedy']['end_mean']:.0f} m)"
    return [*claim, ours, s["verdict"]]


def claims_table(h: dict, grids: dict[str, dict], results: Path) -> str:
    """One short line per claim of the paper, in the page's order.

    Examples:
        >>> empty = {"points": []}
        >>> rows = claims_table({"algos": {}, "comparisons": {}},
        ...                     {n: empty for n in ("fig4b", "fig4c", "fig6a", "fig6b", "fig6c")},
        ...                     Path("no/such/results")).splitlines()
        >>> len(rows) - 2, rows[2]  # 12 claims before any record: 3 + 9 one-line figures
        (12, '| Fig. 4a: SU-HATD3 beats MADDPG | +39% | not yet run | not yet run |')
    """
    rows = fig4a_claims(h) + [fig4b_claim(grids["fig4b"]), fig4c_claim(grids["fig4c"])]
    for name in ("fig6a", "fig6b", "fig6c"):
        rows.append(trend_claim(name, grids[name]))
        if name in OUTPERFORMS:
            rows.append(outperforms_claim(name, grids[name]))
    rows += [ranking_claim(grids["fig6c"]), fig10_claim(results)]
    return table(CLAIMS_HEADER, rows)

