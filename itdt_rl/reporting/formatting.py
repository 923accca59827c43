"""How the results page writes numbers, grid points, columns, learners and budgets."""
from __future__ import annotations

import math
from statistics import mean

from itdt_rl.reporting.constants import LABELS, SETTING_LABELS, SYMBOLS, ZERO_SHOT  # noqa: F401


def fmt(value: float | None, digits: int = 0, sign: bool = True) -> str:
    """A number for a table: thousands separated, signed; "" for None or NaN.

    Examples:
        >>> fmt(1234.5), fmt(-0.123, 2, sign=False), fmt(None)
        ('+1,234', '-0.12', '')
    """
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return f"{value:{'+' if sign else ''},.{digits}f}"



def fmt_ci(s: dict, digits: int = 0, sign: bool = True) -> str:
    """``mean +- ci`` of :func:`summary_stats` (the mean alone for n = 1).

    Examples:
        >>> fmt_ci({"mean": 200.0, "ci95": 248.4, "n": 3}), fmt_ci({"mean": 5.0, "ci95": None, "n": 1})
        ('+200 +- 248', '+5 (n=1)')
    """
    if s["mean"] is None:
        return ""
    if s["ci95"] is None:
        return f"{fmt(s['mean'], digits, sign)} (n=1)"
    return f"{fmt(s['mean'], digits, sign)} +- {fmt(s['ci95'], digits, sign=False)}"



def fmt_p(p: float | None) -> str:
    """A p-value for a table: three decimals, or below 0.001.

    Examples:
        >>> fmt_p(0.0213), fmt_p(0.0001), fmt_p(None)
        ('0.021', '<0.001', '')
    """
    return "" if p is None else (f"{p:.3f}" if p >= 0.001 else "<0.001")



def budget_text(entry: dict) -> str:
    """Mean frames (k), updates and wall minutes per run of an entry of
    :func:`~itdt_rl.reporting.aggregates.headline`.

    Examples:
        >>> budget_text({"frames": {"mean": 800000}, "updates": {"mean": 15680},
        ...              "wall_minutes": {"mean": 29.6}})
        '800k / 15,680 / 30'
    """
    f, u, m = entry["frames"], entry["updates"], entry["wall_minutes"]
    return f"{f['mean'] / 1000:,.0f}k / {u['mean']:,.0f} / {m['mean']:.0f}"



def kilo(s: dict) -> dict:
    """A :func:`~itdt_rl.reporting.statistics.summary_stats` of frames in thousands.

    Examples:
        >>> kilo({"mean": 160000, "ci95": 20000, "n": 3})
        {'mean': 160.0, 'ci95': 20.0, 'n': 3}
    """
    return {k: (v / 1000 if isinstance(v, (int, float)) and k != "n" else v) for k, v in s.items()}



def column_name(column: tuple) -> str:
    """A column's label: the algorithm or reference, its settings, a reading other than
    the default.

    Examples:
        >>> column_name(("su_hatd3", (ZERO_SHOT,), "makespan")), column_name(("greedy", "per_task"))
        ('SU-HATD3 (zero-shot from N=5, R=40)', 'greedy (per_task)')
    """
    name = LABELS.get(column[0], column[0])
    extra = [SETTING_LABELS.get(o, o) for o in column[1]] if len(column) == 3 else []
    extra += [] if column[-1] == "makespan" else [column[-1]]
    return name + (f" ({', '.join(extra)})" if extra else "")



def point_label(point: tuple[str, ...]) -> str:
    """A grid point's label in the paper's symbols, or "N=5, R=40" for the defaults.

    Examples:
        >>> point_label(("env.num_uavs=3",)), point_label(())
        ('N=3', 'N=5, R=40')
    """
    return ", ".join(short(o) for o in point) or "N=5, R=40"



def learner(runs: list[dict]) -> str:
    """Who produced a number: the structured defaults at the records' commits; for
    warm-started runs, at theirs (not their sources', which are added at the source
    point), and the learner of the Fig. 4a policies they started from.

    Examples:
        >>> learner([{"commit": "0c8dbb1abc"}, {"commit": "0c8dbb1abc"}])
        'structured defaults @ 0c8dbb1'
        >>> learner([{"commit": "1234567ff", "init_from": "p", "source_commit": "23fa7f8aa"},
        ...          {"commit": "23fa7f8aa"}])
        "structured defaults @ 1234567, warm-started from Fig. 4a's policies (@ 23fa7f8)"
    """
    warm = [r for r in runs if "init_from" in r]
    commits = sorted({r["commit"][:7] for r in warm or runs})
    text = f"structured defaults @ {', '.join(commits)}"
    if warm:
        sources = sorted({r["source_commit"][:7] for r in warm})
        text += f", warm-started from Fig. 4a's policies (@ {', '.join(sources)})"
    return text



def budget_of(runs: list[dict]) -> str:
    """Mean frames (k), updates and wall minutes per run; of warm-started runs, theirs
    after their sources' frames.

    Examples:
        >>> budget_of([{"frames": 800000, "updates": 15680, "wall_minutes": 29.6}])
        '800k / 15,680 / 30'
        >>> budget_of([{"frames": 96000, "updates": 1472, "wall_minutes": 12.2,
        ...             "init_from": "p", "source_frames": 800000}])
        "96k / 1,472 / 12 after the source's 800k"
    """
    warm = [r for r in runs if "init_from" in r]
    these = warm or runs
    frames = mean(r["frames"] for r in these)
    updates = mean(r["updates"] for r in these)
    minutes = mean(r["wall_minutes"] for r in these)
    text = f"{frames / 1000:,.0f}k / {updates:,.0f} / {minutes:.0f}"
    if warm:
        text += f" after the source's {mean(r['source_frames'] for r in warm) / 1000:,.0f}k"
    return text



def short(override: str) -> str:
    """An override in the paper's symbols: ``env.num_uavs=5`` -> ``N=5``.

    Examples:
        >>> short("env.num_sensors=40"), short("env.uav_frequency=[250,250]")
        ('R=40', 'f=[250,250]')
    """
    key, _, value = override.removeprefix("env.").partition("=")
    return f"{SYMBOLS.get(key, key)}={value}"
