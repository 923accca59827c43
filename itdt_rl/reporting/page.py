"""Builds the results page: every figure's statistics from the records under
``docs/results/``, their ``summary.json``/``summary.csv`` beside the records, and the
page's blocks between ``<!-- results:NAME -->`` and ``<!-- /results:NAME -->``."""
from __future__ import annotations

import argparse
import csv
import json
import re
import sys
from collections.abc import Sequence
from pathlib import Path

from itdt_rl.reporting.aggregates import grid, headline
from itdt_rl.reporting.answer import answer_line, claims_table, headline_table
from itdt_rl.reporting.claims import (
    fig4a_summary,
    fig4b_summary,
    fig4c_summary,
    fig10_summary,
    not_run,
    outperforms_summary,
    ranking_summary,
    trend_summary,
)
from itdt_rl.reporting.constants import (
    ALGOS,
    BLOCK_FOLDERS,
    FIGURE_FILES,
    ON_POLICY_CAMPAIGNS,
    OUTPERFORMS,
    PAPER_TRENDS,
    REFERENCES,
    SHARED_POINT,
    SUMMARY_HEADER,
    TABLE_BLOCKS,
)
from itdt_rl.reporting.coordination import coordination_table
from itdt_rl.reporting.coordination import summarize as coordination_summary
from itdt_rl.reporting.formatting import point_label
from itdt_rl.reporting.on_policy import (
    campaign_summary,
    campaign_table,
    greedy_validation,
    sweep_summary,
    sweep_table,
    verdict_table,
)
from itdt_rl.reporting.on_policy_diagnostics import diagnostics_table
from itdt_rl.reporting.records import load_records, references_by_point, with_shared_point
from itdt_rl.reporting.scale_references import reference_module
from itdt_rl.reporting.tables import fig4a_tables, fig4b_table, grid_table
from itdt_rl.utils.markdown import markdown_table as table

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
    """A figure's statistics as ``summary.json`` and its rows as ``summary.csv``.

    Examples:
        >>> import tempfile
        >>> with tempfile.TemporaryDirectory() as folder:
        ...     write_summary(Path(folder), {"n": 3}, [[1, 2]], ["a", "b"])
        ...     print((Path(folder) / "summary.csv").read_text().split())
        ['a,b', '1,2']
    """
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "summary.json").write_text(json.dumps(summary, indent=1, default=list) + "\n")
    with open(folder / "summary.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)



def build(results: Path) -> dict[str, str]:
    """Computes every figure's statistics from ``results`` (``docs/results``), writes
    their summary files, and returns the page's blocks (the summary table included).

    Examples:
        >>> build(Path("no/such/results"))["fig4a"]
        '*No records yet* (`docs/results/fig4a/runs/`).'
    """
    blocks: dict[str, str] = {}
    details: dict[str, list[list[str]]] = {}  # each figure's section: its claims in full
    grids: dict[str, dict] = {}
    fig4a_refs = load_records(results / "fig4a" / "references")
    refs0 = references_by_point(fig4a_refs).get((), {})
    fig4a_runs = load_records(results / "fig4a" / "runs")
    runs = [r for r in fig4a_runs if not r.get("overrides")]  # the headline: the defaults
    h = {"algos": {}, "comparisons": {}}
    if runs and all(p in refs0 for p in REFERENCES):
        h = headline(runs, refs0)
        blocks.update(fig4a_tables(h))
        blocks["answer"], blocks["headline"] = answer_line(h), headline_table(h)
        order = sorted(runs, key=lambda r: (ALGOS.index(r["algo"]) if r["algo"] in ALGOS
                                            else len(ALGOS), r["seed"]))
        rows = [[r["algo"], r["seed"], r["frames"], r["updates"], r["wall_minutes"],
                 *(r["score"][f"{m}_mean"] for m in ("utility", "return", "fidelity", "delay"))]
                for r in order]
        write_summary(results / "fig4a", h, rows, ["algo", "seed", "frames", "updates",
                                                   "wall_minutes", "utility", "return",
                                                   "fidelity", "delay"])
    details["fig4a"] = fig4a_summary(h, runs)
    for name in ("fig4b", "fig4c", "fig6a", "fig6b", "fig6c"):
        refs = fig4a_refs if name == "fig4b" else load_records(results / name / "references")
        runs = load_records(results / name / "runs") + load_records(results / name / "zero_shot")
        if name in SHARED_POINT:
            runs, refs = with_shared_point(name, runs, refs, fig4a_runs, fig4a_refs)
        g = grids[name] = grid(runs, refs, point_label)
        if name == "fig4b":
            details[name] = [fig4b_summary(g, runs)]
        elif name == "fig4c":
            details[name] = fig4c_summary(g, runs)
        elif g["points"]:
            details[name] = trend_summary(name, g, runs)
            if name in OUTPERFORMS:
                details[name] += outperforms_summary(name, g, runs)
            if name == "fig6c":
                details[name].append(ranking_summary(g, runs))
        else:
            details[name] = [not_run(f"Fig. {name[3:]}: {PAPER_TRENDS[name]}", "rises", name)]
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
    coordination = load_records(results / "coordination" / "runs")
    if coordination and all(p in refs0 for p in REFERENCES):
        c = coordination_summary(coordination, refs0)
        blocks["coordination"] = coordination_table(c)
        rows = [[name, seed, u, score, f, up, m] for name, e in c.items()
                for seed, u, score, f, up, m in zip(e["seeds"], e["utilities"], e["scores"],
                                                    e["frames"], e["updates"], e["minutes"])]
        write_summary(results / "coordination", c, rows, ["learner", "seed", "utility",
                                                          "score", "frames", "updates",
                                                          "wall_minutes"])
    if all(p in refs0 for p in REFERENCES):
        blocks.update(on_policy_blocks(results, refs0))
    details["fig10"] = [fig10_summary(results)]
    blocks["summary"] = claims_table(h, grids, results)
    for name, rows in details.items():
        blocks[f"{name}_claims"] = table(SUMMARY_HEADER, rows)
    for name, paths in FIGURE_FILES.items():  # the figures that exist (scripts/results_figures.py)
        have = [p for p in paths if (results / p).is_file()]
        blocks[name] = "\n".join(f"![{Path(p).stem}](results/{p})" for p in have)
    for name in TABLE_BLOCKS:  # a table without records says so
        folder = BLOCK_FOLDERS.get(name) or (
            name if name.startswith(("fig4b", "fig4c", "fig6", "coordination", "on_policy"))
            else "fig4a")
        blocks.setdefault(name, f"*No records yet* (`docs/results/{folder}/runs/`).")
    return blocks



def on_policy_blocks(results: Path, refs0: dict[str, dict]) -> dict[str, str]:
    """The on-policy section's tables from the records under ``results`` (the batch
    sweep's, and each campaign's of :data:`ON_POLICY_CAMPAIGNS` with its verdicts and
    diagnostics; those without records left out) and their summary files; ``refs0``: the references at N=5, R=40 on the scoring episodes.

    Examples:
        >>> on_policy_blocks(Path("no/such/results"), {})
        {}
    """
    blocks = {}
    sweep = load_records(results / "on_policy_batch" / "runs")
    if sweep:
        s = sweep_summary(sweep, refs0)
        blocks["on_policy_batch"] = sweep_table(s)
        columns = ["name", "algo", "seed", "B", "T", "E", "K", "target_kl", "minutes", "frames",
                   "frames_per_second", "iterations", "actor_steps", "utility", "score",
                   "best_validation"]
        write_summary(results / "on_policy_batch", s,
                      [[e[k] for k in columns] for e in s["runs"]], columns)
    greedy = greedy_validation(results)
    for folder in ON_POLICY_CAMPAIGNS:
        campaign = load_records(results / folder / "runs")
        if not campaign or greedy is None:
            continue
        c = campaign_summary(campaign, refs0, greedy)
        blocks[folder], blocks[f"{folder}_verdicts"] = campaign_table(c), verdict_table(c)
        blocks[f"{folder}_diagnostics"] = diagnostics_table(c)
        rows = [[algo, e["setting"], *seed] for algo, e in c["learners"].items()
                for seed in zip(e["seeds"], e["utilities"], e["scores"], e["frames"],
                                e["frames_per_second"], e["minutes"], e["minutes_to_greedy"])]
        write_summary(results / folder, c, rows,
                      ["learner", "setting", "seed", "utility", "score", "frames",
                       "frames_per_second", "wall_minutes", "minutes_to_greedy"])
    return blocks



def main(argv: Sequence[str] | None = None, *, root: Path | None = None) -> int:
    """The command line: fill (or, with ``--check``, check) the results page and the
    README's copy of its headline table (``root``'s, by default).

    Examples:
        >>> main(["--page", "no/such/page.md"])
        Traceback (most recent call last):
        ...
        SystemExit: 2
    """
    base = root or Path(".")
    parser = argparse.ArgumentParser(description="Fills docs/results.md's tables (and the "
                                     "README's headline table) from the records under "
                                     "docs/results/.")
    parser.add_argument("--results", type=Path, default=base / "docs" / "results")
    parser.add_argument("--page", type=Path, default=base / "docs" / "results.md")
    parser.add_argument("--readme", type=Path, default=root / "README.md" if root else None,
                        help="a page whose headline block is filled too (default: the README)")
    parser.add_argument("--references-module", type=Path,
                        default=root / "itdt_rl" / "reporting" / "_reference_values.py"
                        if root else None,
                        help="the references' table that evaluate reads (default: the package's)")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if a page differs from what the records give")
    args = parser.parse_args(argv)
    pages = [args.page, *([args.readme] if args.readme else [])]
    for path in pages:
        if not path.is_file():
            parser.error(f"no page at {str(path)!r}")
    blocks = build(args.results)
    stale = []
    for path in pages:
        text = path.read_text()
        new = fill(text, blocks)
        if args.check:
            stale += [path] if new != text else []
        else:
            path.write_text(new)
    if args.references_module:
        text = reference_module(args.results)
        if not args.check:
            args.references_module.write_text(text)
        elif args.references_module.read_text() != text:
            stale.append(args.references_module)
    if stale:
        print(f"{', '.join(map(str, stale))} out of date: run python scripts/results_page.py",
              file=sys.stderr)
        return 1
    if not args.check:
        print(f"{', '.join(map(str, pages))}: {len(blocks)} blocks from {args.results}")
    return 0
