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
    FIGURE_FILES,
    OUTPERFORMS,
    PAPER_TRENDS,
    REFERENCES,
    SHARED_POINT,
    SUMMARY_HEADER,
    TABLE_BLOCKS,
)
from itdt_rl.reporting.formatting import point_label
from itdt_rl.reporting.records import load_records, references_by_point, with_shared_point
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



def main(argv: Sequence[str] | None = None, *, root: Path = Path(".")) -> int:
    """The command line: fill (or, with ``--check``, check) ``root``'s results page.

    Examples:
        >>> main(["--page", "no/such/page.md"])
        Traceback (most recent call last):
        ...
        SystemExit: 2
    """
    parser = argparse.ArgumentParser(description="Fills docs/results.md's tables from the "
                                     "records under docs/results/.")
    parser.add_argument("--results", type=Path, default=root / "docs" / "results")
    parser.add_argument("--page", type=Path, default=root / "docs" / "results.md")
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
