"""Plots sweeps: ``python -m itdt_rl.plot DIR [DIR...] [--out DIR] [--figure NAME]``.

Scans the folders for training runs (``config.yaml`` + ``csv/scalars``) and evaluate runs
(``summary.json`` with a ``"policy"``), groups them by every config value that varies but
the seed, and draws each figure as ``<out>/<name>.png`` with its numbers in
``<out>/<name>.csv`` (see :mod:`itdt_rl.plotting.figures`).

Without ``--figure``, the figures come from the ``+experiment=NAME`` the runs were launched
with (``fig4a`` also gives ``fig5``, which reuses its runs), or else from what varies: one
environment parameter gives ``utility`` (final utility against it), anything else gives
``convergence`` (or ``metrics`` bars for evaluate runs alone). A single training run also
gets ``diagnostics`` (its behaviour and evaluation policies' decision metrics).

Examples (shell)::

    python -m itdt_rl.plot multirun/fig4a/2026-12-14/10-00-00 multirun/fig4a_references/...
    python -m itdt_rl.plot multirun/fig6a/... multirun/fig6a_references/... --out docs/results
    python -m itdt_rl.plot multirun/fig4a/... --figure fig5
    python -m itdt_rl.plot outputs/2026-12-14/10-00-00     # one run: convergence, diagnostics
"""
from __future__ import annotations

import argparse
import logging
from collections.abc import Sequence
from pathlib import Path

from itdt_rl.plotting.aggregate import Run, find_runs, label_keys, varying_keys
from itdt_rl.plotting.figures import FIGURES, draw

logger = logging.getLogger(__name__)

#: Figures drawn from the runs of one experiment (Fig. 5 reuses the Fig. 4a runs).
EXPERIMENT_FIGURES = {"fig4a": ("fig4a", "fig5"), "fig5": ("fig5",)}
REFERENCES_SUFFIX = "_references"


def figure_of_experiment(experiment: str | None) -> str | None:
    """The figure an experiment belongs to: ``fig6a_references`` -> ``fig6a``.

    Examples:
        >>> figure_of_experiment("fig6a_references"), figure_of_experiment("mine")
        ('fig6a', None)
    """
    if experiment is None:
        return None
    base = experiment.removesuffix(REFERENCES_SUFFIX)
    return base if base in FIGURES else None


def infer_figures(runs: Sequence[Run]) -> list[tuple[str, list[Run]]]:
    """``(figure name, its runs)`` for the runs, from their experiments or what varies.

    One training run (with or without references) also gets ``diagnostics``.

    Examples:
        >>> from pathlib import Path
        >>> runs = [Run(Path(f"{n}{s}"), {"algo.name": "matd3", "env.num_uavs": n, "seed": s})
        ...         for n in (3, 5) for s in (0, 1)]
        >>> [name for name, _ in infer_figures(runs)]
        ['utility']
        >>> [name for name, _ in infer_figures(runs[:1])]
        ['convergence', 'diagnostics']
    """
    figures = _infer(runs)
    train = [r for r in runs if r.kind == "train"]
    if len(train) == 1 and "diagnostics" not in {name for name, _ in figures}:
        figures.append(("diagnostics", train))
    return figures


def _infer(runs: Sequence[Run]) -> list[tuple[str, list[Run]]]:
    by_figure: dict[str, list[Run]] = {}
    for run in runs:
        figure = figure_of_experiment(run.experiment)
        if figure is not None:
            by_figure.setdefault(figure, []).append(run)
    if by_figure:
        out = []
        for figure, members in by_figure.items():
            out += [(name, members) for name in EXPERIMENT_FIGURES.get(figure, (figure,))]
        unnamed = [r for r in runs if figure_of_experiment(r.experiment) is None]
        if unnamed:
            logger.warning("%d runs without a paper experiment are left out", len(unnamed))
        return out
    train = [r for r in runs if r.kind == "train"]
    base = train or list(runs)
    configs = [r.config for r in base]
    params = [g for g in label_keys(configs, varying_keys(configs))
              if g[0] not in ("algo.name", "policy")]
    if len(params) == 1 and params[0][0].startswith("env."):
        return [("utility", list(runs))]
    return [("convergence" if train else "metrics", list(runs))]


def plot(argv: Sequence[str] | None = None) -> list[Path]:
    """Parses the command line ``argv`` and draws; returns the files written.

    Examples:
        >>> import tempfile
        >>> plot([tempfile.mkdtemp()])
        Traceback (most recent call last):
        ...
        SystemExit: no training or evaluate runs found under the given folders
    """
    parser = argparse.ArgumentParser(
        prog="python -m itdt_rl.plot", description=__doc__.split("\n")[0]
    )
    parser.add_argument("dirs", nargs="+", type=Path, help="multirun folders or run folders")
    parser.add_argument("--out", type=Path, default=None,
                        help="where the PNGs and CSVs go (default: <first dir>/plots)")
    parser.add_argument("--figure", action="append", choices=sorted(FIGURES), default=None,
                        help="the figure to draw (repeatable; default: inferred)")
    args = parser.parse_args(argv)
    runs = find_runs(*args.dirs)
    if not runs:
        raise SystemExit("no training or evaluate runs found under the given folders")
    out = args.out or args.dirs[0] / "plots"
    jobs = [(name, runs) for name in args.figure] if args.figure else infer_figures(runs)
    written: list[Path] = []
    for name, members in jobs:
        paths = draw(name, members, out)
        if paths is not None:
            written += list(paths)
    return written


def main(argv: Sequence[str] | None = None) -> None:
    """The CLI (``python -m itdt_rl.plot``, ``itdt-plot``): prints the files written."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    for path in plot(argv):
        print(path)


if __name__ == "__main__":
    main()
