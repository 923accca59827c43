"""The policy-class campaign's table (``docs/results/coordination/runs/``): SU-HATD3 with
each sensor policy class, from scratch or after the optimum's clone, beside the defaults,
every run at one wall-clock budget and scored on the 16 scoring episodes.

A record's *learner* is its training setting without the budget keys (``train.*`` that
only bound the run): ``model.sensor_actor=two_round +preset=clone_optimum_bc`` reads
"two_round, after the clone"; no setting reads "the defaults".
"""
from __future__ import annotations

from collections.abc import Sequence

from itdt_rl.reporting.formatting import fmt, fmt_ci, fmt_p
from itdt_rl.reporting.records import ref_value, setting
from itdt_rl.reporting.statistics import compare, optimality, summary_stats
from itdt_rl.utils.markdown import markdown_table

#: Keys that bound a run (its budget), not what it learns.
BUDGET_KEYS = ("train.max_minutes=", "train.total_frames=")
#: The label of a record with no other setting.
DEFAULTS = "defaults"


def learner_of(record: dict) -> str:
    """A record's learner: its sensor class and whether it starts from the optimum's clone.

    Examples:
        >>> learner_of({"overrides": ["train.max_minutes=27"]})
        'defaults'
        >>> learner_of({"overrides": ["model.sensor_actor=two_round", "train.max_minutes=27"]})
        'two_round'
        >>> learner_of({"overrides": ["model.sensor_actor=two_round", "+preset=clone_optimum_bc"]})
        'two_round, after the clone'
    """
    keys = [o for o in setting(record) if not o.startswith(BUDGET_KEYS)]
    sensor = next((o.split("=", 1)[1] for o in keys if o.startswith("model.sensor_actor=")), None)
    clone = "+preset=clone_optimum_bc" in keys
    rest = [o for o in keys if not o.startswith("model.sensor_actor=")
            and o != "+preset=clone_optimum_bc"]
    if rest:
        raise ValueError(f"record {record.get('name')!r}: setting {rest} is not a policy-class "
                         "campaign's (a sensor class and the clone preset only)")
    name = sensor or (DEFAULTS if not clone else "per_uav")
    return f"{name}, after the clone" if clone else name


def summarize(records: Sequence[dict], refs: dict[str, dict]) -> dict:
    """Per learner: the seeds' utilities, their mean with its 95% CI, each seed's score,
    frames and updates, and the comparison with the defaults (``compare``: Welch's test on
    "higher than the defaults", the lead in percent of the utility above random's); the
    table says "higher" or "lower" where p < 0.05.

    Examples:
        >>> refs = {"random": {"score": {"utility_mean": -800.0}},
        ...         "optimum": {"score": {"utility_mean": 1200.0}}}
        >>> runs = [{"overrides": o, "seed": s, "score": {"utility_mean": u}, "frames": 10,
        ...          "updates": 2, "wall_minutes": 1.0}
        ...         for o, s, u in [([], 0, 400.0), ([], 1, 600.0),
        ...                         (["model.sensor_actor=two_round"], 0, 1000.0),
        ...                         (["model.sensor_actor=two_round"], 1, 1200.0)]]
        >>> s = summarize(runs, refs)
        >>> s["two_round"]["scores"], s["two_round"]["vs_defaults"]["difference"]
        ([0.9, 1.0], 600.0)
    """
    rnd, opt = ref_value(refs, "random"), ref_value(refs, "optimum")
    groups: dict[str, list[dict]] = {}
    for r in sorted(records, key=lambda r: r["seed"]):
        groups.setdefault(learner_of(r), []).append(r)
    base = [r["score"]["utility_mean"] for r in groups.get(DEFAULTS, [])]
    out = {}
    for name, runs in groups.items():
        values = [r["score"]["utility_mean"] for r in runs]
        entry = {"seeds": [r["seed"] for r in runs], "utilities": values,
                 "utility": summary_stats(values),
                 "scores": [round(optimality(v, rnd, opt), 4) for v in values],
                 "frames": [r["frames"] for r in runs], "updates": [r["updates"] for r in runs],
                 "minutes": [r["wall_minutes"] for r in runs]}
        if name != DEFAULTS and base:
            entry["vs_defaults"] = compare(values, base, rnd)
        out[name] = entry
    return out


def coordination_table(summary: dict) -> str:
    """The campaign's table: one row per learner, the defaults first.

    Examples:
        >>> entry = {"seeds": [0], "utilities": [500.0], "utility": {"mean": 500.0,
        ...          "ci95": None, "n": 1}, "scores": [0.65], "frames": [1000],
        ...          "updates": [20], "minutes": [27.0]}
        >>> print(coordination_table({"defaults": entry}).splitlines()[2])
        | defaults | 1 | +500 (n=1) | 0.650 | 0.650 | 1k | 20 | 27.0 |  |  |
    """
    header = ["learner", "seeds", "utility per slot (95% CI)", "score per seed",
              "lowest score", "frames (mean)", "updates (mean)", "minutes (mean)",
              "above the defaults (95% CI)", "Welch p: higher than the defaults?"]
    rows = []
    for name in sorted(summary, key=lambda n: (n != DEFAULTS, n)):
        e = summary[name]
        n = len(e["seeds"])
        lead, test = "", ""
        if "vs_defaults" in e:
            c = e["vs_defaults"]
            lo, hi = c["percent_above_random_ci95"]
            lead = f"{c['percent_above_random']:+.1f}% [{lo:+.1f}, {hi:+.1f}]"
            said = {"reproduced": "higher", "refuted": "lower"}.get(c["verdict"], c["verdict"])
            test = f"{fmt_p(c['welch_p'])}, {said}"
        rows.append([name, n, fmt_ci(e["utility"]), " ".join(f"{s:.3f}" for s in e["scores"]),
                     f"{min(e['scores']):.3f}", f"{sum(e['frames']) / n / 1000:,.0f}k",
                     fmt(sum(e["updates"]) / n, sign=False),
                     f"{sum(e['minutes']) / n:.1f}", lead, test])
    return markdown_table(header, rows)
