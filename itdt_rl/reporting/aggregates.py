"""Every figure's statistics from its records: Fig. 4a's and Fig. 5's per algorithm and
comparison (:func:`headline`), and the per-point grids of Fig. 4b, 4c and 6a-c
(:func:`grid`) with their columns and series."""
from __future__ import annotations

import math
from collections.abc import Callable
from statistics import mean

from itdt_rl.reporting.constants import (
    ORDER_PAIRS,
    PAPER_PERCENT,
    RANKING_POINT,
    REFERENCES,
    WARM_START,
)
from itdt_rl.reporting.records import (
    by_algo,
    grid_point,
    metric_values,
    point_order,
    reading,
    ref_value,
    setting,
)
from itdt_rl.reporting.statistics import (
    censored_frames,
    compare,
    convergence,
    end_stability,
    optimality,
    summary_stats,
    verdict,
    welch,
)


def headline(records: list[dict], refs: dict[str, dict]) -> dict:
    """Every statistic of Fig. 4a and Fig. 5 from the runs of one budget and the references.

    Examples:
        >>> refs = {p: {"score": {"utility_mean": v, "fidelity_mean": 50.0, "delay_mean": 9.0}}
        ...         for p, v in (("random", -800.0), ("greedy", 400.0), ("optimum", 1200.0))}
        >>> rec = lambda algo, seed, u: {"algo": algo, "seed": seed, "frames": 800, "updates": 10,
        ...     "wall_minutes": 1.0, "commit": "abc1234", "curve": [],
        ...     "score": {"utility_mean": u, "fidelity_mean": 50.0, "delay_mean": 8.0}}
        >>> h = headline([rec("su_hatd3", 0, 100.0), rec("su_hatd3", 1, 300.0),
        ...               rec("maddpg", 0, 0.0), rec("maddpg", 1, 100.0)], refs)
        >>> h["algos"]["su_hatd3"]["score"]  # (200 + 800) / (1200 + 800)
        0.5
        >>> c = h["comparisons"]["maddpg"]  # 1000 above random against 850: +17.6%
        >>> c["difference"], round(c["percent_above_random"], 1)
        (150.0, 17.6)
    """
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



def grid(records: list[dict], refs: list[dict], label: Callable[[tuple], str]) -> dict:
    """Per grid point: each (algorithm, setting, reading)'s utility statistics and score,
    and the references at that point and reading; for Fig. 4b, 4c and 6a-c.

    Examples:
        >>> runs = [{"algo": "su_hatd3", "seed": s, "overrides": [f"env.num_uavs={n}"], "frames": 8,
        ...          "updates": 1, "commit": "abc1234", "score": {"utility_mean": u}}
        ...         for n, s, u in ((3, 0, 1.0), (3, 1, 3.0), (7, 0, 5.0), (7, 1, 7.0))]
        >>> g = grid(runs, [], lambda point: ", ".join(point))
        >>> [(e["point"], e["runs"][0]["utility"]["mean"]) for e in g["points"]]
        [('env.num_uavs=3', 2.0), ('env.num_uavs=7', 6.0)]
    """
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



def columns_of(g: dict) -> tuple[list[tuple], list[tuple]]:
    """The learned columns ``(algo, setting, reading)`` and the reference columns
    ``(policy, reading)`` of a grid, in order of appearance (references: random,
    greedy, optimum).

    Examples:
        >>> runs = [{"algo": "su_hatd3", "seed": s, "overrides": [f"env.num_uavs={n}"], "frames": 8,
        ...          "updates": 1, "commit": "abc1234", "score": {"utility_mean": u}}
        ...         for n, s, u in ((3, 0, 1.0), (3, 1, 3.0), (7, 0, 5.0), (7, 1, 7.0))]
        >>> g = grid(runs, [], lambda point: ", ".join(point))
        >>> columns_of(g)
        ([('su_hatd3', (), 'makespan')], [])
    """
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
    """The learned column ``(algo, setting, reading)`` of a grid's run entry.

    Examples:
        >>> column_key({"algo": "matd3", "setting": [], "reading": "makespan"})
        ('matd3', (), 'makespan')
    """
    return run["algo"], tuple(run["setting"]), run["reading"]



def reference_key(reference: dict) -> tuple:
    """The reference column ``(policy, reading)`` of a grid's reference entry.

    Examples:
        >>> reference_key({"policy": "greedy", "reading": "per_task"})
        ('greedy', 'per_task')
    """
    return reference["policy"], reference["reading"]



def column_runs(g: dict, column: tuple) -> list[dict]:
    """A learned column's run entries, in the grid's point order.

    Examples:
        >>> runs = [{"algo": "su_hatd3", "seed": s, "overrides": [f"env.num_uavs={n}"], "frames": 8,
        ...          "updates": 1, "commit": "abc1234", "score": {"utility_mean": u}}
        ...         for n, s, u in ((3, 0, 1.0), (3, 1, 3.0), (7, 0, 5.0), (7, 1, 7.0))]
        >>> g = grid(runs, [], lambda point: ", ".join(point))
        >>> [r["seeds"] for r in column_runs(g, ("su_hatd3", (), "makespan"))]
        [[0, 1], [0, 1]]
    """
    return [r for e in g["points"] for r in e["runs"] if column_key(r) == column]



def one_policy(g: dict, column: tuple) -> bool:
    """Whether every cell of a learned column is one seed's policy: its trend is then
    tested over that policy's scoring episodes, as a reference's is, not over seeds.

    Examples:
        >>> runs = [{"algo": "su_hatd3", "seed": s, "overrides": [f"env.num_uavs={n}"], "frames": 8,
        ...          "updates": 1, "commit": "abc1234", "score": {"utility_mean": u}}
        ...         for n, s, u in ((3, 0, 1.0), (3, 1, 3.0), (7, 0, 5.0), (7, 1, 7.0))]
        >>> g = grid(runs, [], lambda point: ", ".join(point))
        >>> one_policy(g, ("su_hatd3", (), "makespan"))  # two seeds a point
        False
    """
    cells = column_runs(g, column) if len(column) == 3 else []
    return bool(cells) and all(r["utility"]["n"] == 1 and r.get("episode_std") is not None
                               for r in cells)



def _run_stats(r: dict, episodes: bool) -> tuple[float, float | None, int]:
    """``(mean, std, n)`` of a learned cell: over its seeds, or over its one policy's
    scoring episodes (``episodes``)."""
    if episodes:
        return r["utility"]["mean"], r["episode_std"], r["episodes"]
    return r["utility"]["mean"], r["std"], r["utility"]["n"]



def series_of(g: dict, column: tuple) -> list[tuple[float, float | None, int]]:
    """``(mean, std, n)`` of a column at each grid point that has it (a learned column of
    one seed per point: over the policy's episodes, see :func:`one_policy`).

    Examples:
        >>> runs = [{"algo": "su_hatd3", "seed": s, "overrides": [f"env.num_uavs={n}"], "frames": 8,
        ...          "updates": 1, "commit": "abc1234", "score": {"utility_mean": u}}
        ...         for n, s, u in ((3, 0, 1.0), (3, 1, 3.0), (7, 0, 5.0), (7, 1, 7.0))]
        >>> g = grid(runs, [], lambda point: ", ".join(point))
        >>> [(m, round(s, 3), n) for m, s, n in series_of(g, ("su_hatd3", (), "makespan"))]
        [(2.0, 1.414, 2), (6.0, 1.414, 2)]
    """
    if len(column) == 3:
        episodes = one_policy(g, column)
        return [_run_stats(r, episodes) for r in column_runs(g, column)]
    return [(r["utility"], r["std"], r["episodes"]) for e in g["points"]
            for r in e["references"] if reference_key(r) == column]



def warm_cells(entry: dict) -> dict[str, dict]:
    """``{algorithm: run entry}`` of a grid point's warm-started columns under the makespan.

    Examples:
        >>> warm_cells({"runs": [{"algo": "matd3", "setting": [WARM_START], "reading": "makespan"},
        ...                     {"algo": "maddpg", "setting": [], "reading": "makespan"}]}).keys()
        dict_keys(['matd3'])
    """
    return {r["algo"]: r for r in entry["runs"]
            if r["setting"] == [WARM_START] and r["reading"] == "makespan"}



def point_cells(g: dict, column: tuple) -> dict[tuple, tuple[float, float | None, int]]:
    """``{grid point: (mean, std, n)}`` of one learned or reference column.

    Examples:
        >>> runs = [{"algo": "su_hatd3", "seed": s, "overrides": [f"env.num_uavs={n}"], "frames": 8,
        ...          "updates": 1, "commit": "abc1234", "score": {"utility_mean": u}}
        ...         for n, s, u in ((3, 0, 1.0), (3, 1, 3.0), (7, 0, 5.0), (7, 1, 7.0))]
        >>> g = grid(runs, [], lambda point: ", ".join(point))
        >>> {k: m for k, (m, _, _) in point_cells(g, ("su_hatd3", (), "makespan")).items()}
        {('env.num_uavs=3',): 2.0, ('env.num_uavs=7',): 6.0}
    """
    out = {}
    episodes = one_policy(g, column)
    for e in g["points"]:
        for r in (e["runs"] if len(column) == 3 else e["references"]):
            key = column_key(r) if len(column) == 3 else reference_key(r)
            if key == column:
                out[tuple(e["overrides"])] = (_run_stats(r, episodes) if len(column) == 3 else
                                              (r["utility"], r["std"], r["episodes"]))
    return out


def ranking_cells(g: dict) -> tuple[dict[str, dict], float | None]:
    """Fig. 6c's ranking point (f=2000): its warm-started cells by algorithm and random's
    utility there (None where the point or its reference is missing).

    Examples:
        >>> ranking_cells({"points": []})
        ({}, None)
    """
    entry = next((e for e in g["points"] if tuple(e["overrides"]) == RANKING_POINT), None)
    cells = warm_cells(entry) if entry else {}
    rnd = next((r["utility"] for r in (entry or {}).get("references", [])
                if r["policy"] == "random" and r["reading"] == "makespan"), None)
    return cells, rnd
