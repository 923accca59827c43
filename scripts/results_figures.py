"""Draws the results page's figures from the per-run records (:mod:`itdt_rl.reporting.figures`):
``docs/results/<figure>/<figure>[_per_task].png`` and the plotted numbers beside them.

Usage::

    python scripts/results_figures.py
"""
import argparse
from pathlib import Path

from itdt_rl.reporting.figures import draw_all

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args(argv)
    for path in draw_all(args.results):
        print(path)


if __name__ == "__main__":
    main()
