"""Fills docs/results.md's tables from the per-run records under docs/results/.

Computes every statistic of the page (:mod:`itdt_rl.reporting`), writes them next to the
records (``docs/results/<figure>/summary.json`` and ``summary.csv``), and replaces each
block of the page between ``<!-- results:NAME -->`` and ``<!-- /results:NAME -->`` with
its table; the rest of the page is left as it is. Rerun it after any new record or any
change of the learner.

Usage::

    python scripts/results_page.py                 # fill docs/results.md from docs/results/
    python scripts/results_page.py --check         # exit 1 if the page is out of date
"""
import sys
from pathlib import Path

from itdt_rl.reporting.page import main

if __name__ == "__main__":
    sys.exit(main(root=Path(__file__).resolve().parents[1]))
