"""The on-policy section's figures: validation utility against wall-clock minutes.

``on_policy.png``: every campaign learner's runs, a thin line per seed and a bold line for
the mean over its seeds (a learner of one seed: its curve, bold) (each seed's curve interpolated linearly on a common grid of
minutes, over the minutes that all its seeds cover), greedy's validation level dashed.
``on_policy_batch.png``: the batch sweep, a line per setting. Each figure's plotted numbers
are written beside it as CSV (``kind, label, seed, minutes, utility``).
"""
from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from itdt_rl.reporting.constants import LABELS, ON_POLICY_ALGOS, ON_POLICY_CAMPAIGN
from itdt_rl.reporting.on_policy import check_record, setting_label, sweep_order

#: Points of the common grid on which a learner's mean curve is drawn.
GRID_POINTS = 100
#: The learners' colours (SU-HATD3's as in the paper's figures).
COLORS = {"mappo": "C0", "happo": "C1", "ippo": "C2", "su_hatd3": "C3"}


def minutes_and_utility(record: dict) -> tuple[np.ndarray, np.ndarray]:
    """A record's validation curve as training minutes and utilities.

    Examples:
        >>> minutes_and_utility({"curve": [{"train_seconds": 30.0, "utility": 1.0},
        ...                                {"train_seconds": 90.0, "utility": 4.0}]})
        (array([0.5, 1.5]), array([1., 4.]))
    """
    curve = record["curve"]
    return (np.array([p["train_seconds"] / 60.0 for p in curve]),
            np.array([p["utility"] for p in curve], dtype=float))


def mean_curve(curves: Sequence[tuple[np.ndarray, np.ndarray]],
               points: int = GRID_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """The mean of curves ``(minutes, utility)``, each interpolated linearly on ``points``
    minutes from the latest first minute to the earliest last one (empty where they
    share no minutes).

    Examples:
        >>> a = (np.array([0.0, 2.0]), np.array([0.0, 2.0]))
        >>> b = (np.array([1.0, 3.0]), np.array([10.0, 30.0]))
        >>> minutes, utility = mean_curve([a, b], points=2)  # minutes 1 and 2
        >>> minutes.tolist(), utility.tolist()
        ([1.0, 2.0], [5.5, 11.0])
    """
    curves = [c for c in curves if len(c[0])]
    if not curves:
        return np.array([]), np.array([])
    start, end = max(m[0] for m, _ in curves), min(m[-1] for m, _ in curves)
    if start > end:
        return np.array([]), np.array([])
    grid = np.linspace(start, end, points)
    return grid, np.mean([np.interp(grid, m, u) for m, u in curves], axis=0)


def _figure(title: str) -> tuple[Figure, object]:
    fig = Figure(figsize=(7.2, 4.6), layout="constrained")
    ax = fig.add_subplot()
    ax.set_xlabel("wall-clock minutes of training")
    ax.set_ylabel("utility per slot, 16 validation episodes")
    ax.set_title(title, fontsize="medium")
    ax.grid(alpha=0.3)
    return fig, ax


def _save(fig: Figure, ax, rows: list[list], png: Path) -> Path:
    ax.legend(fontsize="small", loc="best")
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=150)
    with png.with_suffix(".csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["kind", "label", "seed", "minutes", "utility"])
        writer.writerows(rows)
    return png


def draw_campaign(records: Sequence[dict], greedy_validation: float | None, png: Path) -> Path:
    """The campaign's figure at ``png`` (and its CSV): per learner its seeds' curves and
    their mean, greedy's validation level dashed.

    Examples:
        >>> import tempfile
        >>> rec = {"name": "mappo_seed0", "algo": "mappo", "seed": 0, "frames": 10,
        ...        "iterations": 1, "wall_minutes": 1.0, "score": {"utility_mean": 1.0},
        ...        "curve": [{"train_seconds": 30.0, "utility": 1.0}]}
        >>> draw_campaign([rec], 381.4, Path(tempfile.mkdtemp()) / "on_policy.png").name
        'on_policy.png'
    """
    fig, ax = _figure("On-policy learners and SU-HATD3 at one wall clock (N=5, R=40)")
    rows: list[list] = []
    for r in records:
        check_record(r, ON_POLICY_CAMPAIGN)
    for algo in ON_POLICY_CAMPAIGN:
        runs = sorted((r for r in records if r["algo"] == algo), key=lambda r: r["seed"])
        if not runs:
            continue
        label, color = LABELS.get(algo, algo), COLORS.get(algo)
        curves = [minutes_and_utility(r) for r in runs]
        for r, (m, u) in zip(runs, curves):
            ax.plot(m, u, color=color, linewidth=0.8, alpha=0.45)
            rows += [["seed", algo, r["seed"], x, y] for x, y in zip(m.tolist(), u.tolist())]
        m, u = mean_curve(curves)
        ax.plot(m, u, color=color, linewidth=2.4, label=f"{label} (mean of {len(runs)} seeds)"
                if len(runs) > 1 else f"{label} (seed {runs[0]['seed']})")
        rows += [["mean", algo, "", x, y] for x, y in zip(m.tolist(), u.tolist())]
    if greedy_validation is not None:
        ax.axhline(greedy_validation, color="C4", linestyle="--", linewidth=1.2,
                   label="greedy (validation)")
        rows.append(["reference", "greedy", "", "", greedy_validation])
    return _save(fig, ax, rows, png)


def draw_sweep(records: Sequence[dict], png: Path) -> Path:
    """The batch sweep's figure at ``png`` (and its CSV): one line per run, labelled by
    its setting.

    Examples:
        >>> import tempfile
        >>> rec = {"name": "mappo_seed0_B512", "algo": "mappo", "seed": 0, "frames": 10,
        ...        "iterations": 1, "wall_minutes": 1.0, "score": {"utility_mean": 1.0},
        ...        "overrides": ["train.num_envs=512"],
        ...        "curve": [{"train_seconds": 30.0, "utility": 1.0}]}
        >>> draw_sweep([rec], Path(tempfile.mkdtemp()) / "on_policy_batch.png").name
        'on_policy_batch.png'
    """
    fig, ax = _figure("The batch sweep at one wall clock (N=5, R=40)")
    rows: list[list] = []
    for r in records:
        check_record(r, ON_POLICY_ALGOS)
    for i, r in enumerate(sorted(records, key=sweep_order)):
        label = setting_label(r)
        m, u = minutes_and_utility(r)
        name = f"{LABELS.get(r['algo'], r['algo'])} {label}, seed {r['seed']}"
        ax.plot(m, u, color=f"C{i % 10}", linestyle="-" if i < 10 else ":", label=name)
        rows += [["run", f"{r['algo']} {label}", r["seed"], x, y]
                 for x, y in zip(m.tolist(), u.tolist())]
    return _save(fig, ax, rows, png)
