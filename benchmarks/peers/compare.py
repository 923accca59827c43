"""The peers' table and figure: peer runs beside ours, on the same scoring episodes.

Reads peer runs (directories with the ``summary.json`` and ``curve.csv`` of
``benchmarks/peers/run_*.py``) and our run records (``docs/results/<figure>/runs/*.json``
of ``scripts/results_runs.py``), groups them by learner and prints a markdown table:
utility per slot on the 16 scoring episodes (mean over seeds, with the 95% t interval
over the seeds), the score ``(J - J_random) / (J_optimum - J_random)``, frames and
updates per second, and the wall clock to greedy's level (the first validation at or
above greedy's validation utility; median over seeds, "not reached" if a seed never
gets there). A peer is scored as delivered by the same rule as ours (``deliver=best``:
the best-validation policy); its final policy's utility is the last column. With
``--figure``, the validation curves (utility per slot against wall-clock minutes) on one
axis, greedy's and the optimum's validation levels dashed.

    python benchmarks/peers/compare.py outputs/peers/*/* docs/results/peers/runs/*.json \\
        --references docs/results/fig4a/references \\
        --validation-references docs/results/fig4a/references_validation --figure peers.png
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
from collections import defaultdict
from pathlib import Path

from scipy import stats


def load_run(path: Path) -> dict:
    """One run as ``learner, version, seed, utility, final, frames_per_second,
    updates_per_second, curve [(minutes, utility)]``."""
    if path.is_dir():
        summary = json.loads((path / "summary.json").read_text())
        with (path / "curve.csv").open() as f:
            curve = [(float(r["minutes"]), float(r["utility"])) for r in csv.DictReader(f)]
        delivered = summary.get("best_validation_utility_mean", summary["final_utility_mean"])
        return {"learner": summary["peer"], "version": summary["version"],
                "seed": summary["seed"], "utility": delivered,
                "final": summary["final_utility_mean"],
                "frames_per_second": summary["frames_per_second"],
                "updates_per_second": summary["updates_per_second"], "curve": curve}
    record = json.loads(path.read_text())
    seconds = record["wall_minutes"] * 60.0
    return {"learner": record["algo"], "version": "itdt_rl " + record["commit"][:7],
            "seed": record["seed"], "utility": record["score"]["utility_mean"], "final": None,
            "frames_per_second": record["frames"] / seconds,
            "updates_per_second": record["updates"] / seconds,
            "curve": [(c["train_seconds"] / 60.0, c["utility"]) for c in record["curve"]]}


def minutes_to(curve: list[tuple[float, float]], level: float) -> float:
    """The first minute at which the curve reaches ``level`` (inf if never)."""
    return next((minute for minute, utility in curve if utility >= level), math.inf)


def _reference(directory: Path | None, name: str) -> float | None:
    if directory is None:
        return None
    return json.loads((directory / f"{name}.json").read_text())["score"]["utility_mean"]


def _ci95(values: list[float]) -> float:
    if len(values) < 2:
        return math.nan
    return float(stats.t.ppf(0.975, len(values) - 1)) * statistics.stdev(values) / math.sqrt(
        len(values))


def table(runs: list[dict], references: Path | None, validation: Path | None) -> str:
    random, optimum = _reference(references, "random"), _reference(references, "optimum")
    greedy_validation = _reference(validation, "greedy")
    groups = defaultdict(list)
    for run in runs:
        groups[run["learner"]].append(run)
    lines = [("| learner | version | seeds | utility per slot (95% CI) | score | frames/s | "
              "updates/s | minutes to greedy | final policy |"),
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for learner, group in groups.items():
        utilities = [r["utility"] for r in group]
        mean = statistics.fmean(utilities)
        score = (mean - random) / (optimum - random) if random is not None else math.nan
        to_greedy = "n/a"
        if greedy_validation is not None:
            times = sorted(minutes_to(r["curve"], greedy_validation) for r in group)
            median = statistics.median(times)
            to_greedy = "not reached" if math.isinf(median) else f"{median:.1f}"
        finals = [r["final"] for r in group if r["final"] is not None]
        final = f"{statistics.fmean(finals):+.1f}" if finals else "(delivered)"
        band = _ci95(utilities)
        band = "n/a" if math.isnan(band) else f"+-{band:.1f}"
        lines.append(
            f"| {learner} | {group[0]['version']} | {len(group)} | {mean:+.1f} "
            f"({band}) | {score:.2f} | "
            f"{statistics.fmean(r['frames_per_second'] for r in group):,.0f} | "
            f"{statistics.fmean(r['updates_per_second'] for r in group):.2f} | {to_greedy} | "
            f"{final} |")
    return "\n".join(lines)


def figure(runs: list[dict], validation: Path | None, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    colors: dict[str, str] = {}
    for run in runs:
        first = run["learner"] not in colors
        color = colors.setdefault(run["learner"], f"C{len(colors)}")
        minutes, utility = zip(*run["curve"]) if run["curve"] else ((), ())
        ax.plot(minutes, utility, color=color, alpha=0.8, label=run["learner"] if first else None)
    for name, style in (("greedy", "--"), ("optimum", ":")):
        level = _reference(validation, name)
        if level is not None:
            ax.axhline(level, color="k", linestyle=style, linewidth=1, label=name)
    ax.set_xlabel("wall-clock minutes")
    ax.set_ylabel("validation utility per slot")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--references", type=Path, default=None,
                        help="scoring references (random.json, optimum.json) for the score")
    parser.add_argument("--validation-references", type=Path, default=None,
                        help="validation references (greedy.json) for the wall clock to greedy")
    parser.add_argument("--figure", type=Path, default=None)
    args = parser.parse_args(argv)
    runs = [load_run(p) for p in args.runs]
    print(table(runs, args.references, args.validation_references))
    if args.figure:
        figure(runs, args.validation_references, args.figure)
        print(f"\nfigure: {args.figure}")


if __name__ == "__main__":
    main()
