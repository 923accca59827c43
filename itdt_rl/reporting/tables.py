"""The results page's per-figure tables, from :mod:`itdt_rl.reporting.aggregates`."""
from __future__ import annotations

from statistics import mean

from itdt_rl.reporting.aggregates import column_key, columns_of, reference_key, series_of
from itdt_rl.reporting.constants import DEFAULT_RATES, LABELS, REFERENCES
from itdt_rl.reporting.formatting import budget_text, column_name, fmt, fmt_ci, fmt_p, kilo, learner
from itdt_rl.reporting.records import metric_values, rate_of, ref_value, setting
from itdt_rl.reporting.statistics import optimality, summary_stats, trend_verdict, welch
from itdt_rl.utils.markdown import markdown_table as table


def fig4a_tables(h: dict) -> dict[str, str]:
    """The page's blocks for Fig. 4a and Fig. 5 from :func:`headline`.

    Examples:
        >>> h = {"references": {"random": -800.0, "greedy": 400.0, "optimum": 1200.0},
        ...      "algos": {}, "comparisons": {}}
        >>> fig4a_tables(h)["fig4a"].splitlines()[3]  # greedy: (400 + 800) / 2000
        '| greedy (reference) |  | +400.0 |  | 0.60 |  |  |'
    """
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
                     fmt_ci(kilo(e["to_greedy_frames"]), 0, sign=False),
                     fmt_ci(e["to_greedy_minutes"], 1, sign=False),
                     f"{e['to_final95_reached']}/{n}",
                     fmt_ci(kilo(e["to_final95_frames"]), 0, sign=False),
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



def grid_table(g: dict, *, trend: bool) -> str:
    """One row per grid point: each learned column's utility (mean +- 95% CI, seeds) and
    score, and the references; with ``trend``, a last row of verdicts on "rises".

    Examples:
        >>> ref = {"policy": "greedy", "reading": "makespan", "utility": 400.0}
        >>> print(grid_table({"points": [{"point": "N=3", "runs": [], "references": [ref]}]},
        ...                  trend=False))
        | point | greedy |
        | --- | --- |
        | N=3 | +400 |
    """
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
