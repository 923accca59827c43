"""The paper's figures (Section VI) drawn from sweep runs, with their numbers as CSV.

Five kinds of figure, each written as ``<name>.png`` plus ``<name>.csv`` (columns
``kind, label, metric, [x], mean, ci95, n``; ``kind`` is ``train`` or ``reference``):

- ``curves`` (Figs. 4a-c): evaluation return against frames, one line per group with its
  95% confidence band over seeds; reference policies as horizontal dashed lines;
- ``bars`` (Fig. 5): the final evaluation metrics per group, with 95% error bars;
- ``sweep`` (Figs. 6a-c): the final evaluation utility against the swept parameter, one
  line per algorithm, the reference policies dashed;
- ``trajectories`` (Fig. 10): one evaluation episode of the first trained run (lowest
  seed) from its checkpoint, by :mod:`itdt_rl.plotting.trajectories`; its CSV holds the
  positions (``kind, index, slot, x_m, y_m``);
- ``diagnostics``: the behaviour and evaluation policies' return and decision metrics
  against frames, a panel each, by :mod:`itdt_rl.plotting.diagnostics`.
"""
from __future__ import annotations

import csv
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib.util import find_spec
from pathlib import Path
from typing import Literal, NamedTuple

from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from itdt_rl.plotting.aggregate import (
    Run,
    aggregate_final,
    curve,
    format_value,
    group_runs,
    label_keys,
    scalar_value,
    short_name,
    varying_keys,
)
from itdt_rl.plotting.diagnostics import draw_diagnostics

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class FigureSpec:
    """What one figure shows.

    Args:
        kind: ``curves``, ``bars``, ``sweep``, ``trajectories`` or ``diagnostics``.
        title: the figure's title.
        metrics: the evaluation metrics drawn (``return``, ``utility``, ``fidelity``,
            ``delay``, ``penalty``, ``violations``); training runs log them as ``eval_<m>``.
        param: the swept config key of a ``sweep`` (``None``: the one that varies).

    Examples:
        >>> spec = FIGURES["fig6a"]
        >>> spec.kind, spec.metrics, spec.param
        ('sweep', ('utility',), 'env.num_uavs')
    """

    kind: Literal["curves", "bars", "sweep", "trajectories", "diagnostics"]
    title: str
    metrics: tuple[str, ...] = ("return",)
    param: str | None = None


FIGURES: dict[str, FigureSpec] = {
    "fig4a": FigureSpec("curves", "Fig. 4a: return under different algorithms"),
    "fig4b": FigureSpec("curves", "Fig. 4b: return under different learning rates"),
    "fig4c": FigureSpec("curves", "Fig. 4c: return at different scenario scales"),
    "fig5": FigureSpec("bars", "Fig. 5: mean fidelity and delay", ("fidelity", "delay")),
    "fig6a": FigureSpec("sweep", "Fig. 6a: system utility vs number of UAVs", ("utility",),
                        "env.num_uavs"),
    "fig6b": FigureSpec("sweep", "Fig. 6b: system utility vs number of roadside sensors",
                        ("utility",), "env.num_sensors"),
    "fig6c": FigureSpec("sweep", "Fig. 6c: system utility vs UAV compute frequency",
                        ("utility",), "env.uav_frequency"),
    "fig10": FigureSpec("trajectories", "Fig. 10: UAV trajectories"),
    "diagnostics": FigureSpec("diagnostics", "Training diagnostics"),
    # generic figures, for sweeps that are not the paper's
    "convergence": FigureSpec("curves", "Convergence"),
    "metrics": FigureSpec("bars", "Final evaluation", ("utility", "fidelity", "delay")),
    "utility": FigureSpec("sweep", "System utility", ("utility",)),
}

#: Algorithms, then reference policies, in the order of legends and bars.
ORDER = ("su_hatd3", "haddpg", "matd3", "maddpg", "hasac", "masac", "random", "greedy",
         "optimum", "upper_bound")
NAMES = {"su_hatd3": "SU-HATD3", "haddpg": "HADDPG", "matd3": "MATD3", "maddpg": "MADDPG",
         "hasac": "HASAC", "masac": "MASAC", "upper_bound": "upper bound",
         "optimum": "optimum (per slot)"}
COLORS = {"su_hatd3": "C3", "haddpg": "C0", "matd3": "C2", "maddpg": "C1", "hasac": "C6",
          "masac": "C8", "random": "0.55", "greedy": "C4", "optimum": "C5", "upper_bound": "0.2"}
AXES = {
    "return": "evaluation return (sum of rewards per episode)",
    "utility": "system utility per slot (eq. 13)",
    "fidelity": "mean fidelity per task",
    "delay": "mean delay per task (s)",
    "penalty": "penalty per slot",
    "violations": "fraction of tasks violating C2/C4",
    "env.num_uavs": "number of UAVs N",
    "env.num_sensors": "number of roadside sensors R",
    "env.uav_frequency": "UAV compute frequency f (steps/s)",
}


def setting(runs: Sequence[Run]) -> str:
    """What all ``runs`` share, for a title: ``SU-HATD3, N=5, R=40``.

    Examples:
        >>> setting([Run(Path("a"), {"algo.name": "su_hatd3", "env.num_uavs": 5,
        ...                          "env.num_sensors": n}) for n in (20, 40)])
        'SU-HATD3, N=5'
    """
    algos = {r.config.get("algo.name") for r in runs if r.kind == "train"}
    parts = [NAMES.get(a, a) for a in algos if a is not None and len(algos) == 1]
    for key in ("env.num_uavs", "env.num_sensors", "env.uav_frequency"):
        values = {repr(r.config.get(key)) for r in runs if key in r.config}
        if len(values) == 1:
            value = next(r.config[key] for r in runs if key in r.config)
            parts.append(f"{short_name([key])}={format_value(value)}")
    return ", ".join(parts)


def _split(runs: Sequence[Run]) -> tuple[list[Run], list[Run]]:
    return [r for r in runs if r.kind == "train"], [r for r in runs if r.kind == "reference"]


class _Group(NamedTuple):
    label: str            # for the CSV: algorithm/policy and any other varying value
    legend: str           # the same, with the algorithms' display names
    runs: list[Run]
    color: str | None     # the algorithm's or policy's colour where the label names it


def _value_order(value) -> tuple:
    if value in ORDER:
        return (0, ORDER.index(value), "")
    number = scalar_value(value)
    if isinstance(number, (int, float)) and not isinstance(number, bool):
        return (1, number, "")
    return (2, 0, str(value))


def _groups(runs: Sequence[Run], exclude: Sequence[str] = ()) -> list[_Group]:
    """One group per value of everything that varies but the seed (and ``exclude``)."""
    if not runs:
        return []
    configs = [r.config for r in runs]
    keys = [k for k in varying_keys(configs) if k not in exclude]
    named = label_keys(configs, keys)
    out = []
    groups = group_runs(runs, keys)
    for values in sorted(groups, key=lambda vs: [_value_order(v) for v in vs]):
        members = groups[values]
        head = members[0]
        own = ("algo.name",) if head.kind == "train" else ("policy",)
        rest = [f"{short_name(g)}={format_value(head.config.get(g[0]))}" for g in named if g != own]
        name = head.label_value
        first = [] if rest and own not in named else [name]  # a constant algorithm: in the title
        out.append(_Group(", ".join([*first, *rest]),
                          ", ".join([*(NAMES.get(n, n) for n in first), *rest]),
                          members, COLORS.get(name) if first else None))
    return out


def _sweep_param(spec: FigureSpec, runs: Sequence[Run]) -> str:
    if spec.param is not None:
        return spec.param
    train, refs = _split(runs)
    base = train or refs
    configs = [r.config for r in base]
    params = [g[0] for g in label_keys(configs, varying_keys(configs))
              if g[0] not in ("algo.name", "policy")]
    if not params:
        raise ValueError(
            "no swept parameter varies among the runs; use --figure convergence or metrics"
        )
    return params[0]


def check_references(runs: Sequence[Run]) -> list[str]:
    """The ``env.*`` keys where reference runs take values no training run has (logged).

    References are only comparable where they score the trained policies' scenarios.

    Examples:
        >>> train = Run(Path("t"), {"env.num_uavs": 5, "env.episode_length": 50})
        >>> ref = Run(Path("r"), {"env.num_uavs": 5, "env.episode_length": 20}, "reference")
        >>> check_references([train, ref])
        ['env.episode_length']
    """
    train, refs = _split(runs)
    if not train or not refs:
        return []
    keys = sorted({k for r in refs for k in r.config if k.startswith("env.")})
    bad = [k for k in keys
           if not {r.config.get(k) for r in refs} <= {r.config.get(k) for r in train}]
    if bad:
        logger.warning("the references were run in other scenarios than the training runs: %s",
                       ", ".join(f"{k} {sorted({format_value(r.config.get(k)) for r in refs})} vs "
                                 f"{sorted({format_value(r.config.get(k)) for r in train})}"
                                 for k in bad))
    return bad


def _row(kind: str, label: str, metric: str, stat: tuple[float, float, int], **x) -> dict:
    mean, ci95, n = stat
    return {"kind": kind, "label": label, "metric": metric, **x, "mean": mean, "ci95": ci95, "n": n}


def _write_csv(path: Path, rows: list[dict], x: str | None) -> Path:
    fields = ["kind", "label", "metric", *([x] if x else []), "mean", "ci95", "n"]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    return path


def _style(color: str | None, reference: bool) -> dict:
    style = {"color": color}
    if reference:
        style.update(linestyle="--", linewidth=1.2)
    return style


def _draw_curves(spec: FigureSpec, runs: Sequence[Run], fig: Figure) -> tuple[list[dict], str]:
    """Evaluation ``spec.metrics[0]`` vs frames per group; references as horizontal lines."""
    metric = spec.metrics[0]
    train, refs = _split(runs)
    ax = fig.add_subplot()
    rows = []
    for label, legend, members, color in _groups(train):
        points = curve(members, f"eval_{metric}")
        xs, ms, cis = [p[0] for p in points], [p[1] for p in points], [p[2] for p in points]
        line, = ax.plot(xs, ms, label=legend, **_style(color, False))
        lo = [m - (0 if math.isnan(c) else c) for m, c in zip(ms, cis)]
        hi = [m + (0 if math.isnan(c) else c) for m, c in zip(ms, cis)]
        ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
        rows += [_row("train", label, metric, (m, c, n), frames=x) for x, m, c, n in points]
    for label, legend, members, color in _groups(refs):
        m, c, n = aggregate_final(members, metric)
        if math.isnan(m):  # not defined for this policy
            continue
        ax.axhline(m, label=legend, **_style(color, True))
        rows.append(_row("reference", label, metric, (m, c, n), frames=""))
    ax.set_xlabel("frames (environment slots collected)")
    ax.set_ylabel(AXES.get(metric, metric))
    return rows, "frames"


def _draw_bars(spec: FigureSpec, runs: Sequence[Run], fig: Figure) -> tuple[list[dict], None]:
    """The final evaluation metrics per group (training and reference) with 95% error bars."""
    train, refs = _split(runs)
    groups = [("train", *g) for g in _groups(train)] + [("reference", *g) for g in _groups(refs)]
    rows = []
    for i, metric in enumerate(spec.metrics):
        ax = fig.add_subplot(1, len(spec.metrics), i + 1)
        for j, (kind, label, legend, members, color) in enumerate(groups):
            m, c, n = aggregate_final(members, metric)
            if math.isnan(m):  # not defined for this policy (the upper bound's fidelity)
                continue
            ax.bar(j, m, yerr=None if math.isnan(c) else c, capsize=4,
                   hatch="//" if kind == "reference" else None, edgecolor="black", linewidth=0.5,
                   color=color or f"C{j % 10}")
            rows.append(_row(kind, label, metric, (m, c, n)))
        ax.set_xticks(range(len(groups)), [g[2] for g in groups], rotation=30, ha="right",
                      fontsize="small")
        ax.set_ylabel(AXES.get(metric, metric))
    return rows, None


def _draw_sweep(spec: FigureSpec, runs: Sequence[Run], fig: Figure) -> tuple[list[dict], str]:
    """Final evaluation ``spec.metrics[0]`` vs the swept parameter, one line per group."""
    metric = spec.metrics[0]
    param = _sweep_param(spec, runs)
    x = param  # the CSV column of the parameter: its config key
    ax = fig.add_subplot()
    rows = []
    for kind, members_of_kind in zip(("train", "reference"), _split(runs)):
        for label, legend, members, color in _groups(members_of_kind, exclude=[param]):
            points = sorted(
                ((scalar_value(v[0]), aggregate_final(rs, metric))
                 for v, rs in group_runs(members, [param]).items()),
                key=lambda p: (isinstance(p[0], str), p[0]),
            )
            points = [p for p in points if not math.isnan(p[1][0])]
            if not points:
                continue
            xs, ms = [p[0] for p in points], [p[1][0] for p in points]
            cis = [0 if math.isnan(p[1][1]) else p[1][1] for p in points]
            ax.errorbar(xs, ms, yerr=cis, capsize=3, label=legend,
                        marker="o" if kind == "train" else "s",
                        **_style(color, kind == "reference"))
            rows += [_row(kind, label, metric, stat, **{x: px}) for px, stat in points]
    if all(isinstance(r[x], int) for r in rows):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel(AXES.get(param, param))
    ax.set_ylabel(AXES.get(metric, metric))
    return rows, x


def _draw_diagnostics(spec: FigureSpec, runs: Sequence[Run], fig: Figure) -> tuple[list, str]:
    train, _ = _split(runs)
    if not train:
        raise ValueError("diagnostics: needs training runs (csv/scalars)")
    return draw_diagnostics(fig, _groups(train)), "frames"


def draw(name: str, runs: Sequence[Run], out_dir: Path | str,
         spec: FigureSpec | None = None) -> tuple[Path, Path] | None:
    """Draws figure ``name`` (a key of :data:`FIGURES`) from ``runs`` into ``out_dir``.

    Returns:
        The PNG and CSV paths, or ``None`` where the figure was skipped (Fig. 10 without
        :mod:`itdt_rl.plotting.trajectories`).

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from itdt_rl.plotting.aggregate import Run
        >>> runs = [Run(Path(f"{a}{s}"), {"algo.name": a, "seed": s},
        ...             scalars={"frames": ([1, 2], [100.0, 200.0]),
        ...                      "eval_return": ([1, 2], [1.0 + s, 2.0 + s])})
        ...         for a in ("su_hatd3", "matd3") for s in (0, 1)]
        >>> png, table = draw("fig4a", runs, tempfile.mkdtemp())
        >>> import csv
        >>> row = next(csv.DictReader(table.open()))
        >>> png.name, row["label"], row["frames"], row["mean"], row["n"]
        ('fig4a.png', 'su_hatd3', '100.0', '1.5', '2')
        >>> round(float(row["ci95"]), 3)  # t_{0.975,1} * stdev([1, 2]) / sqrt(2)
        6.353
    """
    spec = spec or FIGURES[name]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if spec.kind == "trajectories":
        return _trajectories(name, runs, out_dir)
    if not runs:
        raise ValueError(f"{name}: no runs to draw")
    check_references(runs)
    drawer = {"curves": _draw_curves, "bars": _draw_bars, "sweep": _draw_sweep,
              "diagnostics": _draw_diagnostics}[spec.kind]
    size = {"bars": (4.2 * max(1, len(spec.metrics)), 4.4), "diagnostics": (14.4, 6.8)}
    fig = Figure(figsize=size.get(spec.kind, (6.4, 4.4)), layout="constrained")
    rows, x = drawer(spec, runs, fig)
    scenario = setting(runs)
    fig.suptitle(f"{spec.title} ({scenario})" if scenario else spec.title, fontsize="medium")
    for ax in fig.axes:
        ax.grid(alpha=0.3)
    if spec.kind in ("curves", "sweep") and fig.axes[0].get_legend_handles_labels()[0]:
        fig.axes[0].legend(fontsize="small", loc="best")  # bars: the ticks name them;
        # diagnostics: its own legend panel
    png = out_dir / f"{name}.png"
    fig.savefig(png, dpi=150)
    return png, _write_csv(out_dir / f"{name}.csv", rows, x)


def _trajectories(name: str, runs: Sequence[Run], out_dir: Path) -> tuple[Path, Path] | None:
    """Fig. 10: one episode of the first trained run (lowest seed) with a checkpoint."""
    trained = sorted((r for r in runs if r.kind == "train" and (r.path / "checkpoints").is_dir()),
                     key=lambda r: (r.config.get("seed", 0), str(r.path)))
    if find_spec("itdt_rl.plotting.trajectories") is None or not trained:
        logger.warning("%s: skipped (needs itdt_rl.plotting.trajectories and a training run "
                       "with a checkpoint)", name)
        return None
    from itdt_rl.metrics import evaluate_policy
    from itdt_rl.plotting.trajectories import plot_trajectories, rollout_trajectories
    from itdt_rl.training.policy_file import load_policy

    run = trained[0]
    policy, env = load_policy(run.path)
    seed = int(run.config.get("train.eval_seed", 12345))
    _, rollout = evaluate_policy(policy, env, episodes=1, seed=seed)
    sensors, path = rollout_trajectories(rollout, 0)
    png = out_dir / f"{name}.png"
    algo = NAMES.get(run.label_value, run.label_value)
    plot_trajectories(sensors, path, env.area_size, png, title=(
        f"{FIGURES[name].title if name in FIGURES else name}: {algo} seed "
        f"{run.config.get('seed')} (N={env.num_uavs}, R={env.num_sensors})"))
    table = out_dir / f"{name}.csv"
    with table.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["kind", "index", "slot", "x_m", "y_m"])
        writer.writerows(("sensor", r, "", float(x), float(y)) for r, (x, y) in enumerate(sensors))
        writer.writerows(("uav", n, t, float(x), float(y))
                         for t, slot in enumerate(path) for n, (x, y) in enumerate(slot))
    return png, table
