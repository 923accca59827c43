"""The on-policy learners' tables: the batch sweep (``docs/results/on_policy_batch/runs/``,
one MAPPO run per setting at one wall clock) and the campaign
(``docs/results/on_policy/runs/``: MAPPO, HAPPO, IPPO and SU-HATD3 at the README's wall
clock, with the sweep's chosen settings), every policy scored on the 16 scoring episodes.

A record's *batch setting* is read from its overrides: ``train.num_envs=B``,
``algo.updater.steps=T``, ``algo.updater.epochs=E``, ``algo.updater.minibatches=K``
(:data:`~itdt_rl.reporting.constants.ON_POLICY_DEFAULTS` where a record does not set
them), ``algo.updater.target_kl`` if set, and any other override but the bookkeeping
ones (:data:`~itdt_rl.reporting.constants.BOOKKEEPING_KEYS`), which label the setting
too. Frames per second are the record's frames over its wall clock (training,
validation and checkpoints included); minutes to greedy's level are the training
minutes of the first validation evaluation at or above greedy's utility on the
validation episodes.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from statistics import mean

import yaml

from itdt_rl.reporting.constants import (
    BOOKKEEPING_KEYS,
    LABELS,
    ON_POLICY_ALGOS,
    ON_POLICY_CAMPAIGN,
    ON_POLICY_CLAIMS,
    ON_POLICY_DEFAULTS,
)
from itdt_rl.reporting.formatting import fmt, fmt_ci, fmt_p
from itdt_rl.reporting.on_policy_diagnostics import DIAGNOSTICS, diagnostics
from itdt_rl.reporting.records import load_records, ref_value, setting
from itdt_rl.reporting.statistics import compare, first_reaching, optimality, summary_stats
from itdt_rl.utils.markdown import markdown_table

#: The keys every record of the on-policy tables holds.
REQUIRED = ("name", "algo", "seed", "frames", "iterations", "wall_minutes", "score", "curve")
#: The short names of the batch setting's keys, as the labels write them.
SYMBOLS = {"train.num_envs": "B", "algo.updater.steps": "T", "algo.updater.epochs": "E",
           "algo.updater.minibatches": "K", "algo.updater.target_kl": "target_kl"}


def greedy_validation(results: Path) -> float | None:
    """Greedy's utility on the validation episodes (the level the campaign's curves are
    read against), from ``results/fig4a/references_validation/``; None without it.

    Examples:
        >>> greedy_validation(Path("no/such/results")) is None
        True
    """
    refs = {r["policy"]: r for r in load_records(results / "fig4a" / "references_validation")}
    return ref_value(refs, "greedy")


def check_record(record: dict, algos: Sequence[str]) -> None:
    """A ``ValueError`` naming the record if it lacks a field the tables read, its
    algorithm is not one of ``algos``, or its wall clock is not positive.

    Examples:
        >>> check_record({"name": "x_seed0", "algo": "mappo"}, ("mappo",))
        Traceback (most recent call last):
        ...
        ValueError: record 'x_seed0': no 'seed', 'frames', 'iterations', 'wall_minutes', 'score', 'curve'
    """
    name = record.get("name", "<unnamed>")
    missing = [k for k in REQUIRED if k not in record]
    if missing:
        raise ValueError(f"record {name!r}: no {', '.join(map(repr, missing))}")
    if record["algo"] not in algos:
        raise ValueError(f"record {name!r}: algo {record['algo']!r} is not one of {list(algos)}")
    curve = record["curve"]
    if not isinstance(curve, list) or any(not isinstance(p, dict) or "train_seconds" not in p
                                          or "utility" not in p for p in curve):
        raise ValueError(f"record {name!r}: its curve must be a list of points with "
                         "train_seconds and utility")
    if "utility_mean" not in record["score"]:
        raise ValueError(f"record {name!r}: its score holds no utility_mean")
    if not record["wall_minutes"] > 0:
        raise ValueError(f"record {name!r}: wall_minutes={record['wall_minutes']!r} is not "
                         "positive")


def batch_setting(record: dict) -> dict:
    """A record's batch setting: B, T, E, K (the defaults where it does not set them),
    ``target_kl`` (None where not set; an override switching it off, ``null``, is kept
    among the others, since the library's default may set one) and its other overrides
    but the bookkeeping ones.

    Examples:
        >>> batch_setting({"overrides": ["train.num_envs=512", "algo.updater.epochs=10",
        ...                              "train.max_minutes=27", "train.eval_every=5"]})
        {'B': 512, 'T': 50, 'E': 10, 'K': 2, 'target_kl': None, 'other': []}
        >>> batch_setting({"overrides": ["algo.updater.target_kl=null"]})["other"]
        ['algo.updater.target_kl=null']
        >>> batch_setting({"name": "r", "overrides": ["algo.updater.steps=0.5"]})
        Traceback (most recent call last):
        ...
        ValueError: record 'r': algo.updater.steps=0.5 is not a positive integer
    """
    out = {SYMBOLS[k]: v for k, v in ON_POLICY_DEFAULTS.items()}
    out["target_kl"], out["other"] = None, []
    for override in setting(record):
        key, _, text = override.partition("=")
        if override.startswith(BOOKKEEPING_KEYS):
            continue
        if key not in SYMBOLS:
            out["other"].append(override)
            continue
        value = yaml.safe_load(text)
        if key == "algo.updater.target_kl" and value is None:
            out["other"].append(override)  # switched off: the library's default may set one
        elif key == "algo.updater.target_kl":
            out["target_kl"] = value
        elif isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"record {record.get('name')!r}: {override} is not a positive "
                             "integer")
        else:
            out[SYMBOLS[key]] = value
    return out


def setting_label(record: dict) -> str:
    """How a record's setting reads: an on-policy learner's B, T, E, K (and the rest of
    its setting), an off-policy learner's setting or "defaults".

    Examples:
        >>> setting_label({"algo": "happo", "overrides": ["train.num_envs=2048",
        ...                "algo.updater.target_kl=0.02", "train.max_minutes=27"]})
        'B=2048, T=50, E=5, K=2, target_kl=0.02'
        >>> setting_label({"algo": "su_hatd3", "overrides": ["train.max_minutes=27"]})
        'defaults'
        >>> setting_label({"algo": "su_hatd3", "overrides": ["train.num_envs=16"]})
        'train.num_envs=16'
    """
    if record["algo"] not in ON_POLICY_ALGOS:  # its overrides as they are
        return ", ".join(o for o in setting(record) if not o.startswith(BOOKKEEPING_KEYS)) \
            or "defaults"
    s = batch_setting(record)
    parts = [f"{k}={s[k]}" for k in ("B", "T", "E", "K")]
    parts += [f"target_kl={s['target_kl']}"] if s["target_kl"] is not None else []
    return ", ".join(parts + s["other"])


def sweep_order(record: dict) -> tuple:
    """Where a run stands in the sweep's table and figure: by B, T, E, K, then the rest
    of its setting, its learner and seed.

    Examples:
        >>> runs = [{"algo": "mappo", "seed": 0, "overrides": [f"train.num_envs={b}"]}
        ...         for b in (2048, 512)]
        >>> [sweep_order(r)[0] for r in sorted(runs, key=sweep_order)]
        [512, 2048]
    """
    s = batch_setting(record)
    return s["B"], s["T"], s["E"], s["K"], setting_label(record), record["algo"], record["seed"]


def frames_per_second(record: dict) -> float:
    """Frames collected per second of the run's wall clock.

    Examples:
        >>> frames_per_second({"frames": 1_620_000, "wall_minutes": 27.0})
        1000.0
    """
    return record["frames"] / (record["wall_minutes"] * 60.0)


def minutes_to(record: dict, level: float) -> float | None:
    """Training minutes to the first validation evaluation at or above ``level``; None
    if no evaluation reaches it.

    Examples:
        >>> rec = {"curve": [{"train_seconds": 60.0, "utility": 100.0},
        ...                  {"train_seconds": 150.0, "utility": 400.0}]}
        >>> minutes_to(rec, 381.4), minutes_to(rec, 500.0)
        (2.5, None)
    """
    point = first_reaching(record["curve"], level)
    return None if point is None else point["train_seconds"] / 60.0


def best_validation(record: dict) -> float | None:
    """The highest validation utility of a record's curve (None for an empty curve).

    Examples:
        >>> best_validation({"curve": [{"utility": -5.0}, {"utility": 7.0}, {"utility": 3.0}]})
        7.0
    """
    return max((p["utility"] for p in record["curve"]), default=None)


def sweep_summary(records: Sequence[dict], refs: dict[str, dict]) -> dict:
    """One entry per run of the batch sweep, by B, T, E, K: its setting, wall clock,
    frames, frames per second, iterations, actor steps (iterations x E x K: each actor's
    gradient steps; at most that with ``target_kl``), scored utility, score and best
    validation utility.

    Examples:
        >>> refs = {"random": {"score": {"utility_mean": -800.0}},
        ...         "optimum": {"score": {"utility_mean": 1200.0}}}
        >>> rec = {"name": "mappo_seed0_B512", "algo": "mappo", "seed": 0, "frames": 1_536_000,
        ...        "iterations": 60, "wall_minutes": 16.0, "score": {"utility_mean": 400.0},
        ...        "curve": [{"train_seconds": 60.0, "utility": 350.0}],
        ...        "overrides": ["train.num_envs=512"]}
        >>> run = sweep_summary([rec], refs)["runs"][0]
        >>> run["samples_per_minibatch"], run["frames_per_second"], run["actor_steps"], run["score"]
        (12800.0, 1600.0, 600, 0.6)
    """
    rnd, opt = ref_value(refs, "random"), ref_value(refs, "optimum")
    for r in records:
        check_record(r, ON_POLICY_ALGOS)
    runs = []
    for r in sorted(records, key=sweep_order):
        s = batch_setting(r)
        u = r["score"]["utility_mean"]
        runs.append({"name": r["name"], "algo": r["algo"], "seed": r["seed"], **s,
                     "label": setting_label(r), "batch": s["B"] * s["T"],
                     "samples_per_minibatch": s["B"] * s["T"] / s["K"],
                     "minutes": r["wall_minutes"], "frames": r["frames"],
                     "frames_per_second": frames_per_second(r), "iterations": r["iterations"],
                     "actor_steps": r["iterations"] * s["E"] * s["K"], "utility": u,
                     "score": round(optimality(u, rnd, opt), 4),
                     "best_validation": best_validation(r)})
    return {"runs": runs}


def sweep_table(summary: dict) -> str:
    """The batch sweep's table: one row per run.

    Examples:
        >>> run = {"algo": "mappo", "seed": 0, "B": 512, "T": 50, "E": 5, "K": 2,
        ...        "target_kl": None, "other": [], "batch": 25600,
        ...        "samples_per_minibatch": 12800.0, "minutes": 16.0, "frames": 1_536_000,
        ...        "frames_per_second": 1600.0, "iterations": 60, "actor_steps": 600,
        ...        "utility": 400.0, "score": 0.6, "best_validation": 350.0}
        >>> print(sweep_table({"runs": [run]}).splitlines()[2])
        | MAPPO | 0 | 512 | 50 | 25,600 | 5 | 2 | 12,800 |  | 16.0 | 1,536k | 1,600 | 60 | 600 | +400 | 0.600 | +350 |
    """
    header = ["learner", "seed", "B", "T", "B x T per iteration", "epochs E", "minibatches K",
              "samples per minibatch", "other settings", "minutes", "frames",
              "frames per second", "iterations", "actor steps (iterations x E x K)",
              "utility per slot", "score", "best validation utility"]
    rows = []
    for e in summary["runs"]:
        other = ([f"target_kl={e['target_kl']}"] if e["target_kl"] is not None else []) + e["other"]
        rows.append([LABELS.get(e["algo"], e["algo"]), e["seed"], e["B"], e["T"],
                     fmt(e["batch"], sign=False), e["E"], e["K"],
                     fmt(e["samples_per_minibatch"], sign=False), ", ".join(other),
                     f"{e['minutes']:.1f}", f"{e['frames'] / 1000:,.0f}k",
                     fmt(e["frames_per_second"], sign=False), fmt(e["iterations"], sign=False),
                     fmt(e["actor_steps"], sign=False), fmt(e["utility"]), f"{e['score']:.3f}",
                     fmt(e["best_validation"])])
    return markdown_table(header, rows)


def campaign_summary(records: Sequence[dict], refs: dict[str, dict],
                     greedy_validation: float) -> dict:
    """Per learner of the campaign: its setting, the seeds' utilities, their mean with its
    95% CI, each seed's score, frames, frames per second, wall clock, minutes to greedy's
    validation level (``greedy_validation``) and whether it is above greedy's scored
    utility; then the claims (:data:`~itdt_rl.reporting.constants.ON_POLICY_CLAIMS`)
    whose learners both ran, each by :func:`~itdt_rl.reporting.statistics.compare`.

    Examples:
        >>> refs = {p: {"score": {"utility_mean": v}} for p, v in
        ...         (("random", -800.0), ("greedy", 400.0), ("optimum", 1200.0))}
        >>> runs = [{"name": f"{a}_seed{s}", "algo": a, "seed": s, "overrides": [],
        ...          "frames": 60_000, "iterations": 10, "wall_minutes": 1.0,
        ...          "score": {"utility_mean": u}, "curve": [{"train_seconds": 30.0,
        ...          "utility": u}]} for a, s, u in (("mappo", 0, 400.0), ("mappo", 1, 600.0),
        ...                                       ("happo", 0, 600.0), ("happo", 1, 800.0))]
        >>> c = campaign_summary(runs, refs, 381.4)
        >>> c["learners"]["happo"]["scores"], c["learners"]["mappo"]["above_greedy"]
        ([0.7, 0.8], [False, True])
        >>> c["comparisons"][0]["a"], c["comparisons"][0]["difference"]
        ('happo', 200.0)
    """
    rnd, opt, greedy = (ref_value(refs, p) for p in ("random", "optimum", "greedy"))
    groups: dict[str, list[dict]] = {}
    for r in sorted(records, key=lambda r: r["seed"]):
        check_record(r, ON_POLICY_CAMPAIGN)
        groups.setdefault(r["algo"], []).append(r)
    learners = {}
    for algo in [a for a in ON_POLICY_CAMPAIGN if a in groups]:
        runs = groups[algo]
        labels = sorted({setting_label(r) for r in runs})
        if len(labels) > 1:
            raise ValueError(f"{algo}'s records {[r['name'] for r in runs]} have several "
                             f"settings {labels}: the campaign takes one per learner")
        values = [r["score"]["utility_mean"] for r in runs]
        learners[algo] = {
            "setting": labels[0], "seeds": [r["seed"] for r in runs], "utilities": values,
            "utility": summary_stats(values),
            "scores": [round(optimality(v, rnd, opt), 4) for v in values],
            "frames": [r["frames"] for r in runs],
            "frames_per_second": [frames_per_second(r) for r in runs],
            "minutes": [r["wall_minutes"] for r in runs],
            "minutes_to_greedy": [minutes_to(r, greedy_validation) for r in runs],
            "above_greedy": [v > greedy for v in values],
            "diagnostics": diagnostics(runs)}
    comparisons = [{"a": a, "b": b, "claim": claim,
                    **compare(learners[a]["utilities"], learners[b]["utilities"], rnd)}
                   for a, b, claim in ON_POLICY_CLAIMS if a in learners and b in learners]
    references = {p: {k: ref_value(refs, p, k) for k in DIAGNOSTICS}
                  for p in ("greedy", "optimum") if p in refs}
    return {"greedy": greedy, "greedy_validation": greedy_validation, "learners": learners,
            "comparisons": comparisons, "references": references}


def campaign_table(summary: dict) -> str:
    """The campaign's table: one row per learner.

    Examples:
        >>> entry = {"setting": "defaults", "seeds": [0], "utilities": [500.0],
        ...          "utility": {"mean": 500.0, "ci95": None, "n": 1}, "scores": [0.65],
        ...          "frames": [600_000], "frames_per_second": [370.4], "minutes": [27.0],
        ...          "minutes_to_greedy": [None], "above_greedy": [True]}
        >>> print(campaign_table({"learners": {"su_hatd3": entry}}).splitlines()[2])
        | SU-HATD3 | defaults | 1 | +500 (n=1) | +500 | 0.650 | 0.650 | 600k | 370 | 27.0 | not reached | yes |
    """
    header = ["learner", "setting", "seeds", "utility per slot (95% CI)", "per seed",
              "score per seed", "lowest score", "frames (mean)", "frames per second (mean)",
              "minutes (mean)", "minutes to greedy's validation level, per seed",
              "above greedy on every seed"]
    rows = []
    for algo, e in summary["learners"].items():
        to_greedy = ", ".join("not reached" if m is None else f"{m:.1f}"
                              for m in e["minutes_to_greedy"])
        rows.append([LABELS.get(algo, algo), e["setting"], len(e["seeds"]), fmt_ci(e["utility"]),
                     ", ".join(fmt(v) for v in e["utilities"]),
                     " ".join(f"{s:.3f}" for s in e["scores"]), f"{min(e['scores']):.3f}",
                     f"{mean(e['frames']) / 1000:,.0f}k",
                     fmt(mean(e["frames_per_second"]), sign=False), f"{mean(e['minutes']):.1f}",
                     to_greedy, "yes" if all(e["above_greedy"]) else "no"])
    return markdown_table(header, rows)


def verdict_table(summary: dict) -> str:
    """The campaign's claims: the difference of the means, the lead on the utility above
    random's (95% bootstrap CI), Welch's p and whether the first learner is higher; a
    line saying so where no claim has both its learners yet.

    Examples:
        >>> verdict_table({"comparisons": []})
        '*No claim has records of both its learners yet* (`docs/results/on_policy/runs/`).'

        >>> c = {"a": "happo", "b": "mappo", "claim": "the sequential update helps on-policy too",
        ...      "difference": 200.0, "percent_above_random": 12.5,
        ...      "percent_above_random_ci95": (5.0, 20.0), "welch_p": 0.01, "verdict": "reproduced"}
        >>> print(verdict_table({"comparisons": [c]}).splitlines()[2])
        | HAPPO against MAPPO | the sequential update helps on-policy too | +200 | +12.5% [+5.0, +20.0] | 0.010 | higher |
    """
    if not summary["comparisons"]:
        return "*No claim has records of both its learners yet* (`docs/results/on_policy/runs/`)."
    header = ["comparison", "claim", "difference per slot",
              "lead on the utility above random's (95% bootstrap CI)", "Welch p",
              "verdict: higher?"]
    rows = []
    for c in summary["comparisons"]:
        lo, hi = c["percent_above_random_ci95"]
        said = {"reproduced": "higher", "refuted": "lower"}.get(c["verdict"], c["verdict"])
        rows.append([f"{LABELS.get(c['a'], c['a'])} against {LABELS.get(c['b'], c['b'])}",
                     c["claim"], fmt(c["difference"]),
                     f"{c['percent_above_random']:+.1f}% [{lo:+.1f}, {hi:+.1f}]",
                     fmt_p(c["welch_p"]), said])
    return markdown_table(header, rows)
