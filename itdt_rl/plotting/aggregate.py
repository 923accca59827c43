"""Finding sweep runs on disk and aggregating their numbers across seeds.

Two kinds of run directory are recognised anywhere under the given folders:

- a **training run** (``python -m itdt_rl.train``): ``config.yaml`` (the resolved run
  config) and ``csv/scalars/*.csv`` (TorchRL CSVLogger rows ``step,value``);
- a **reference run** (``python -m itdt_rl.evaluate``): ``summary.json`` with a
  ``"policy"`` key and, for each metric ``m``, ``m_mean`` / ``m_ci95`` over its episodes.

Runs are grouped by every config value that varies among them except the seed; each group
is summarised by the mean over its runs and the 95% confidence half-width
``t_{0.975, n-1} * s / sqrt(n)`` (Student t, sample standard deviation ``s``).
"""
from __future__ import annotations

import json
import logging
import math
from collections.abc import Hashable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from statistics import mean, stdev
from typing import Any

import yaml
from scipy import stats

from itdt_rl.training.logs import read_scalars, scalar_dir

logger = logging.getLogger(__name__)

#: Config keys that never define a group: runs differing only there are replicates.
REPLICATE_KEYS = ("seed",)


@dataclass
class Run:
    """One job directory of a sweep.

    Args:
        path: the run directory.
        config: its flattened config (``"env.num_uavs": 5``; lists become tuples).
        kind: ``"train"`` (a training run) or ``"reference"`` (an evaluate run).
        experiment: the ``+experiment=NAME`` it was launched with, if any.
        scalars: training runs: name -> (steps, values) from the CSV logs.
        summary: reference runs: their ``summary.json``.

    Examples:
        >>> run = Run(Path("multirun/x/0_matd3_seed0"), {"algo.name": "matd3", "seed": 0})
        >>> run.kind, run.label_value
        ('train', 'matd3')
    """

    path: Path
    config: dict[str, Hashable]
    kind: str = "train"
    experiment: str | None = None
    scalars: dict[str, tuple[list[int], list[float]]] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)

    @property
    def label_value(self) -> str:
        """What a run is called in a legend before its varying keys: algorithm or policy."""
        return str(self.config.get("algo.name" if self.kind == "train" else "policy", self.kind))


def flatten(mapping: dict, prefix: str = "") -> dict[str, Hashable]:
    """A nested mapping as dotted keys, with lists turned into tuples (hashable).

    Examples:
        >>> flatten({"env": {"num_uavs": 5, "uav_frequency": [250, 250]}, "seed": 0})
        {'env.num_uavs': 5, 'env.uav_frequency': (250, 250), 'seed': 0}
    """
    out: dict[str, Hashable] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, f"{name}."))
        elif isinstance(value, list):
            out[name] = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        else:
            out[name] = value
    return out


def experiment_of(run_dir: Path) -> str | None:
    """The ``experiment=NAME`` a Hydra job was launched with (``.hydra/overrides.yaml``).

    Examples:
        >>> import tempfile
        >>> d = Path(tempfile.mkdtemp()); (d / ".hydra").mkdir()
        >>> _ = (d / ".hydra" / "overrides.yaml").write_text("[seed=1, +experiment=fig6a]")
        >>> experiment_of(d), experiment_of(tempfile.mkdtemp())
        ('fig6a', None)
    """
    path = Path(run_dir) / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return None
    for override in yaml.safe_load(path.read_text()) or []:
        key, _, value = str(override).lstrip("+~").partition("=")
        if key == "experiment":
            return value
    return None


def load_run(run_dir: Path | str) -> Run | None:
    """The :class:`Run` in ``run_dir``, or ``None`` when it is neither kind of run.

    Examples:
        >>> import tempfile
        >>> d = Path(tempfile.mkdtemp())
        >>> _ = (d / "summary.json").write_text('{"policy": "greedy", "env": {"num_uavs": 5}}')
        >>> run = load_run(d)
        >>> run.kind, run.config
        ('reference', {'policy': 'greedy', 'env.num_uavs': 5})
        >>> load_run(tempfile.mkdtemp()) is None
        True
    """
    run_dir = Path(run_dir)
    summary_path = run_dir / "summary.json"
    if (run_dir / "config.yaml").is_file() and scalar_dir(run_dir).is_dir():
        config = flatten(yaml.safe_load((run_dir / "config.yaml").read_text()) or {})
        return Run(run_dir, config, "train", experiment_of(run_dir), scalars=read_scalars(run_dir))
    if summary_path.is_file():
        summary = json.loads(summary_path.read_text())
        if isinstance(summary, dict) and "policy" in summary:
            keys = ("policy", "episodes", "seed", "env")
            config = flatten({k: summary[k] for k in keys if k in summary})
            if summary.get("checkpoint"):  # a trained policy: named by its run directory
                ckpt = Path(summary["checkpoint"])
                config["policy"] = (ckpt.parent.parent if ckpt.name == "last.pt" else ckpt).name
            return Run(run_dir, config, "reference", experiment_of(run_dir), summary=summary)
    return None


def find_runs(*dirs: Path | str) -> list[Run]:
    """Every run under ``dirs`` (each may be a run itself), in path order.

    Examples:
        >>> import tempfile
        >>> find_runs(tempfile.mkdtemp())
        []
    """
    runs, seen = [], set()
    for root in dirs:
        root = Path(root)
        if not root.exists():
            raise FileNotFoundError(f"no such directory: {str(root)!r}")
        found = [*root.rglob("config.yaml"), *root.rglob("summary.json")]
        candidates = [root, *sorted({p.parent for p in found})]
        for path in candidates:
            resolved = path.resolve()
            if resolved in seen or path.name == ".hydra":
                continue
            seen.add(resolved)
            run = load_run(path)
            if run is not None:
                runs.append(run)
    return runs


def varying_keys(configs: Sequence[dict], ignore: Iterable[str] = REPLICATE_KEYS) -> list[str]:
    """The keys whose value is not the same in every config (a missing key counts as a value).

    Examples:
        >>> varying_keys([{"algo.name": "a", "seed": 0, "lr": 1},
        ...               {"algo.name": "b", "seed": 1, "lr": 1}])
        ['algo.name']
    """
    ignore = set(ignore)
    keys = sorted({k for c in configs for k in c} - ignore, key=_key_order)
    return [k for k in keys if len({repr(c.get(k)) for c in configs}) > 1]


#: Keys named first in labels, in this order; the others follow alphabetically.
FIRST_KEYS = ("algo.name", "policy", "env.num_uavs", "env.num_sensors", "env.uav_frequency")


def _key_order(key: str) -> tuple[int, str]:
    return (FIRST_KEYS.index(key) if key in FIRST_KEYS else len(FIRST_KEYS), key)


def _determined_by(configs: Sequence[dict], key: str, by: str) -> bool:
    seen: dict[str, str] = {}
    for c in configs:
        if seen.setdefault(repr(c.get(by)), repr(c.get(key))) != repr(c.get(key)):
            return False
    return True


def label_keys(configs: Sequence[dict], keys: Sequence[str]) -> list[tuple[str, ...]]:
    """The varying ``keys`` worth naming in a legend, keys that always agree merged.

    ``algo.*`` keys set by the choice of algorithm (``algo.name``) are left out, and keys
    with equal values in every config (``actor_lr`` tied to ``critic_lr``) form one entry.

    Examples:
        >>> cs = [{"algo.name": a, "algo.updater.policy_delay": d, "env.num_uavs": n}
        ...       for a, d in (("matd3", 2), ("maddpg", 1)) for n in (3, 5)]
        >>> label_keys(cs, varying_keys(cs))
        [('algo.name',), ('env.num_uavs',)]
        >>> cs = [{"algo.updater.actor_lr": v, "algo.updater.critic_lr": v} for v in (0.1, 0.01)]
        >>> label_keys(cs, varying_keys(cs))
        [('algo.updater.actor_lr', 'algo.updater.critic_lr')]
    """
    kept = [k for k in keys if not (
        k.startswith("algo.") and k != "algo.name" and "algo.name" in keys
        and _determined_by(configs, k, "algo.name")
    )]
    merged: list[tuple[str, ...]] = []
    for key in kept:
        column = [repr(c.get(key)) for c in configs]
        for i, group in enumerate(merged):
            if [repr(c.get(group[0])) for c in configs] == column:
                merged[i] = (*group, key)
                break
        else:
            merged.append((key,))
    return merged


def short_name(keys: Sequence[str]) -> str:
    """A legend name for merged keys: ``N``, ``R``, ``f``, ``lr`` for the usual ones.

    Examples:
        >>> short_name(["algo.updater.actor_lr", "algo.updater.critic_lr"])
        'lr'
        >>> short_name(["env.num_uavs"]), short_name(["replay.batch_size"])
        ('N', 'batch_size')
    """
    names = {"env.num_uavs": "N", "env.num_sensors": "R", "env.uav_frequency": "f"}
    tails = [k.rsplit(".", 1)[-1] for k in keys]
    if sorted(tails) == ["actor_lr", "critic_lr"]:
        return "lr"
    return "=".join(names.get(k, t) for k, t in zip(keys, tails))


def scalar_value(value: Any) -> Any:
    """A config value as one number where it can be: a fixed range ``(f, f)`` is ``f``,
    a range ``(a, b)`` its midpoint.

    Examples:
        >>> scalar_value((250.0, 250.0)), scalar_value((100, 400)), scalar_value(5)
        (250.0, 250.0, 5)
    """
    numbers = isinstance(value, tuple) and all(isinstance(v, (int, float)) for v in value)
    if numbers and len(value) == 2:
        return value[0] if value[0] == value[1] else (value[0] + value[1]) / 2
    return value


def format_value(value: Any) -> str:
    """Short text of a config value; a range drawn at random keeps both ends.

    Examples:
        >>> format_value(0.005), format_value((250.0, 250.0)), format_value((100.0, 400.0))
        ('0.005', '250', '100-400')
    """
    if isinstance(value, tuple) and len(value) == 2 and value[0] != value[1]:
        return "-".join(format_value(v) for v in value)
    value = scalar_value(value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def group_runs(runs: Sequence[Run], keys: Sequence[str]) -> dict[tuple, list[Run]]:
    """Runs grouped by their values of ``keys`` (groups in first-seen order).

    Examples:
        >>> runs = [Run(Path(str(i)), {"algo.name": a, "seed": i}) for i, a in enumerate("aab")]
        >>> {k: len(v) for k, v in group_runs(runs, ["algo.name"]).items()}
        {('a',): 2, ('b',): 1}
    """
    groups: dict[tuple, list[Run]] = {}
    for run in runs:
        groups.setdefault(tuple(run.config.get(k) for k in keys), []).append(run)
    return groups


def mean_ci(values: Sequence[float], confidence: float = 0.95) -> tuple[float, float, int]:
    """Mean, confidence half-width ``t_{(1+c)/2, n-1} s / sqrt(n)`` and ``n``.

    With one value the half-width is ``nan`` (no spread to estimate).

    Examples:
        >>> m, ci, n = mean_ci([1.0, 2.0, 3.0])
        >>> m, round(ci, 4), n
        (2.0, 2.4841, 3)
        >>> mean_ci([4.0])
        (4.0, nan, 1)
    """
    values = [float(v) for v in values]
    n = len(values)
    if n == 0:
        raise ValueError("mean_ci needs at least one value")
    if n == 1:
        return values[0], math.nan, 1
    t = float(stats.t.ppf((1 + confidence) / 2, n - 1))
    return mean(values), t * stdev(values) / math.sqrt(n), n


def final_value(run: Run, metric: str) -> float:
    """A training run's last logged value of ``metric`` (e.g. ``eval_utility``).

    Examples:
        >>> final_value(Run(Path("r"), {}, scalars={"eval_utility": ([2, 4], [1.0, 3.0])}),
        ...             "eval_utility")
        3.0
    """
    if metric not in run.scalars or not run.scalars[metric][1]:
        raise KeyError(f"{str(run.path)!r} logged no {metric!r} (has {sorted(run.scalars)})")
    return run.scalars[metric][1][-1]


def curve(
    runs: Sequence[Run], metric: str, x: str = "frames"
) -> list[tuple[float, float, float, int]]:
    """``metric`` against ``x`` aggregated over runs: rows ``(x, mean, ci95, n)``.

    Rows are matched by logging step (iteration); a step logged by only some runs is
    aggregated over those (its ``n`` says how many).

    Examples:
        >>> a = Run(Path("a"), {}, scalars={"frames": ([1, 2], [10.0, 20.0]), "r": ([2], [1.0])})
        >>> b = Run(Path("b"), {}, scalars={"frames": ([1, 2], [10.0, 20.0]), "r": ([2], [3.0])})
        >>> [(x, m, n) for x, m, _, n in curve([a, b], "r")]
        [(20.0, 2.0, 2)]
    """
    by_step: dict[int, list[tuple[float, float]]] = {}
    for run in runs:
        xs = dict(zip(*run.scalars.get(x, ([], []))))
        for step, value in zip(*run.scalars.get(metric, ([], []))):
            by_step.setdefault(step, []).append((xs.get(step, float(step)), value))
    rows = []
    for step in sorted(by_step):
        points = by_step[step]
        m, ci, n = mean_ci([v for _, v in points])
        rows.append((mean(p for p, _ in points), m, ci, n))
    return rows


def reference_value(run: Run, metric: str) -> tuple[float, float, int]:
    """A reference run's ``(mean, ci95, episodes)`` of ``metric`` from its summary.

    Reads ``<metric>_mean`` / ``<metric>_ci95`` (or a nested ``{metric: {"mean", "ci95"}}``);
    a value the policy does not define (``null``, e.g. the upper bound's fidelity) is NaN.

    Examples:
        >>> run = Run(Path("r"), {"policy": "greedy"}, "reference", summary={
        ...     "episodes": 16, "utility_mean": 5.0, "utility_ci95": 0.5, "delay_mean": None})
        >>> reference_value(run, "utility"), reference_value(run, "delay")
        ((5.0, 0.5, 16), (nan, nan, 16))
    """
    s = run.summary
    nested = s.get(metric) if isinstance(s.get(metric), dict) else None
    if nested is None and f"{metric}_mean" not in s:
        raise KeyError(f"{str(run.path)!r}: summary.json has no {metric}_mean")
    m = nested.get("mean") if nested else s.get(f"{metric}_mean")
    ci = nested.get("ci95") if nested else s.get(f"{metric}_ci95")
    m, ci = (math.nan if v is None else float(v) for v in (m, ci))
    return m, ci, int(s.get("episodes", 1))


def aggregate_final(runs: Sequence[Run], metric: str) -> tuple[float, float, int]:
    """One group's summary of ``metric``: over seeds for training runs (their final
    ``eval_<metric>``), over episodes for one reference run, over runs for several.

    Examples:
        >>> runs = [Run(Path(str(v)), {}, scalars={"eval_utility": ([1], [v])}) for v in (1.0, 3.0)]
        >>> m, ci, n = aggregate_final(runs, "utility")
        >>> m, round(ci, 3), n
        (2.0, 12.706, 2)
    """
    if all(r.kind == "reference" for r in runs):
        if len(runs) == 1:
            return reference_value(runs[0], metric)
        return mean_ci([reference_value(r, metric)[0] for r in runs])
    ends = sorted({r.scalars.get("frames", ([], [0.0]))[1][-1] for r in runs})
    if len(ends) > 1:
        logger.warning("runs of one group stopped at different frames %s (unfinished?): %s",
                       ends, ", ".join(str(r.path) for r in runs))
    return mean_ci([final_value(r, f"eval_{metric}") for r in runs])
