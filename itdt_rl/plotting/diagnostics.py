"""The ``diagnostics`` figure: what the policies do during training, against frames.

A grid of panels, one per metric of :data:`PANELS` (the evaluation return first, then the
offloading and step diagnostics of :data:`itdt_rl.metrics.METRICS`). Each panel shows, per
group of runs (everything that varies but the seed), the behaviour policy's curve (the
collected episodes, logged every iteration as ``<metric>``; solid) and the deterministic
evaluation policy's (logged every ``train.eval_every`` iterations as ``eval_<metric>``;
dotted, with markers), each the mean over seeds with its 95% band. The ``load_max`` panel
has a dashed line at the even split R / N (``env.num_sensors / env.num_uavs``).

A metric a run did not log (an older run) leaves its line out; nothing fails. The CSV
rows name the logged scalar in ``metric`` (``load_max``, ``eval_load_max``); the even split
is a ``reference`` row of ``load_max`` with an empty ``frames``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from itdt_rl.plotting.aggregate import Run, curve, format_value

#: The panels, in order: the return curve, then the diagnostics (keys of ``METRICS``).
PANELS = ("return", "load_max", "load_imbalance", "nearest_share", "step_fraction",
          "delay_share", "utility")

#: Short axis labels, from the meanings in :data:`itdt_rl.metrics.METRICS`.
LABELS = {
    "return": "return (sum of rewards per episode)",
    "load_max": "tasks of the most loaded UAV",
    "load_imbalance": "share of tasks to move\nfor an even split",
    "nearest_share": "share of tasks sent\nto the nearest UAV",
    "step_fraction": "requested step weight in [0, 1]",
    "delay_share": "utility lost to delay\n" r"$\varphi_2 \sum D \,/\, \varphi_1 \sum F$",
    "utility": "system utility per slot (eq. 13)",
}

#: The two policies of a panel: (prefix of the logged scalar, legend, line style).
POLICIES = (
    ("", "behaviour policy (collected episodes)", {"linestyle": "-", "linewidth": 1.4}),
    ("eval_", "evaluation policy (deterministic)",
     {"linestyle": ":", "linewidth": 1.2, "marker": "o", "markersize": 3}),
)


def even_split(runs: Sequence[Run]) -> float | None:
    """The even split R / N of ``runs`` (``None`` unless every run has the same one).

    Examples:
        >>> from pathlib import Path
        >>> runs = [Run(Path(str(s)), {"env.num_uavs": 4, "env.num_sensors": 10, "seed": s})
        ...         for s in (0, 1)]
        >>> even_split(runs), even_split([Run(Path("old"), {})])
        (2.5, None)
    """
    values = set()
    for run in runs:
        n, r = run.config.get("env.num_uavs"), run.config.get("env.num_sensors")
        if not isinstance(n, (int, float)) or not isinstance(r, (int, float)) or not n:
            return None
        values.add(r / n)
    return values.pop() if len(values) == 1 else None


def _band(ax, points, color: str, style: dict, label: str | None = None) -> None:
    xs, ms = [p[0] for p in points], [p[1] for p in points]
    cis = [0.0 if math.isnan(p[2]) else p[2] for p in points]
    ax.plot(xs, ms, color=color, label=label, **style)
    ax.fill_between(xs, [m - c for m, c in zip(ms, cis)], [m + c for m, c in zip(ms, cis)],
                    color=color, alpha=0.15, linewidth=0)


def draw_diagnostics(
    fig: Figure, groups: Sequence[tuple[str, str, Sequence[Run], str | None]]
) -> list[dict]:
    """Draws the panels into ``fig`` for ``groups`` of training runs; returns the CSV rows.

    Args:
        fig: an empty figure (2 x 4 panels: the 7 of :data:`PANELS` and the legend).
        groups: ``(label, legend, runs, colour)`` per group, as the other figures group
            them (:mod:`itdt_rl.plotting.figures`); a colour of ``None`` takes ``C<i>``.

    Returns:
        Rows ``kind, label, metric, frames, mean, ci95, n`` (``metric``: the logged scalar).

    Examples:
        >>> from pathlib import Path
        >>> runs = [Run(Path(str(s)), {"env.num_uavs": 2, "env.num_sensors": 3, "seed": s},
        ...             scalars={"frames": ([1, 2], [20.0, 40.0]),
        ...                      "load_max": ([1, 2], [2.0 + s, 3.0]),
        ...                      "eval_load_max": ([2], [1.5 + s])}) for s in (0, 1)]
        >>> rows = draw_diagnostics(Figure(), [("su_hatd3", "SU-HATD3", runs, "C3")])
        >>> [(r["metric"], r["frames"], r["mean"], r["n"]) for r in rows]
        [('load_max', 20.0, 2.5, 2), ('load_max', 40.0, 3.0, 2), ('eval_load_max', 40.0, 2.0, 2), ('load_max', '', 1.5, 2)]
        >>> rows[-1]["kind"], rows[-1]["label"]
        ('reference', 'even split R/N')
    """
    axes = fig.subplots(2, 4, squeeze=False).ravel()
    rows: list[dict] = []
    colors = [color or f"C{i % 10}" for i, (_, _, _, color) in enumerate(groups)]
    splits: list[tuple[str, float, int, str]] = []
    for ax, metric in zip(axes, PANELS):
        drawn = False
        for (label, _, runs, _), color in zip(groups, colors):
            for prefix, _, style in POLICIES:
                points = curve(runs, f"{prefix}{metric}")
                if not points:  # not logged by these runs (older ones): no line
                    continue
                _band(ax, points, color, style)
                drawn = True
                rows += [{"kind": "train", "label": label, "metric": f"{prefix}{metric}",
                          "frames": x, "mean": m, "ci95": c, "n": n} for x, m, c, n in points]
        if metric == "load_max":
            splits = [(label, value, len(runs), color)
                      for (label, _, runs, _), color in zip(groups, colors)
                      if (value := even_split(runs)) is not None]
            if len({value for _, value, _, _ in splits}) == 1:  # one line for all groups
                splits = [("", splits[0][1], sum(s[2] for s in splits), "0.3")]
            for label, value, n, color in splits:
                ax.axhline(value, color=color, linestyle="--", linewidth=1.0)
                rows.append({"kind": "reference", "metric": metric, "frames": "",
                             "label": ", ".join(["even split R/N", *([label] if label else [])]),
                             "mean": value, "ci95": 0.0, "n": n})
        if not drawn:
            ax.text(0.5, 0.5, "not logged", transform=ax.transAxes, ha="center",
                    va="center", color="0.5")
        ax.set_title(metric, fontsize="small")
        ax.set_xlabel("frames", fontsize="small")
        ax.set_ylabel(LABELS[metric], fontsize="small")
        ax.tick_params(labelsize="x-small")
    _legend(axes[-1], groups, colors, splits)
    return rows


def _legend(ax, groups, colors, splits) -> None:
    ax.axis("off")
    handles = [Line2D([], [], color="0.2", label=legend, **style)
               for _, legend, style in POLICIES]
    if splits:
        values = sorted({format_value(value) for _, value, _, _ in splits})
        handles.append(Line2D([], [], color="0.3", linestyle="--",
                              label=f"even split R/N = {', '.join(values)}"))
    if len(groups) > 1 or any(legend for _, legend, _, _ in groups):
        handles += [Line2D([], [], color=color, linewidth=4, label=legend or label)
                    for (label, legend, _, _), color in zip(groups, colors)]
    ax.legend(handles=handles, loc="center", fontsize="small", frameon=False)
