"""The results page's figures from the per-run records, with the library's plotters.

Each record becomes an :class:`itdt_rl.plotting.aggregate.Run` (a training run: its
evaluation curve as ``eval_utility`` against ``frames``, its scored fidelity and delay as
the final ``eval_fidelity`` / ``eval_delay``; a reference: its scoring summary), and
:func:`itdt_rl.plotting.figures.draw` draws them: Fig. 4a's utility curves, Fig. 5's
bars, Fig. 4b's curves per learning rate, Fig. 6a-c's utility against the swept
parameter (one figure per reading of eq. 12), into
``docs/results/<figure>/<figure>[_per_task].png`` with the plotted numbers beside them as
CSV (``python scripts/results_figures.py``).
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import yaml

from itdt_rl.plotting.aggregate import Run, flatten
from itdt_rl.plotting.figures import FIGURES, FigureSpec, draw
from itdt_rl.reporting.constants import ON_POLICY_CAMPAIGNS, SHARED_POINT
from itdt_rl.reporting.coordination import learner_of
from itdt_rl.reporting.on_policy import greedy_validation
from itdt_rl.reporting.on_policy_figures import draw_campaign, draw_sweep
from itdt_rl.reporting.records import env_mapping, load_records, reading, with_shared_point

#: Fig. 4a on the page's metric, utility per slot.
CURVES = FigureSpec("curves", "Fig. 4a: utility per slot (16 scoring episodes)", ("utility",))
#: Fig. 4b: one curve per rate; its learner evaluates on the validation episodes.
#: The policy-class campaign: one curve per learner (sensor class, clone or not).
CLASS_CURVES = FigureSpec("curves", "SU-HATD3 by sensor policy class: utility per slot "
                          "(16 validation episodes)", ("utility",))
RATE_CURVES = FigureSpec("curves", "Fig. 4b: utility per slot by learning rate "
                         "(16 validation episodes)", ("utility",))


def rates_of(record: dict) -> dict:
    """The ``algo.updater.*`` overrides of a record as a flat config (values read as YAML).

    Examples:
        >>> rates_of({"overrides": ["algo.updater.actor_lr=0.005", "env.num_uavs=3"]})
        {'algo.updater.actor_lr': 0.005}
    """
    return {key: yaml.safe_load(value) for key, _, value in
            (o.partition("=") for o in record.get("overrides", []))
            if key.startswith("algo.updater.")}


def env_of(record: dict) -> dict:
    """The ``env.*`` overrides of a record as a flat config (values parsed as YAML would).

    Examples:
        >>> env_of({"overrides": ["env.num_uavs=3", "env.uav_frequency=[250,250]", "seed=1"]})
        {'env.num_uavs': 3, 'env.uav_frequency': (250, 250)}
    """
    values = env_mapping([o for o in record.get("overrides", []) if o.startswith("env.")])
    return flatten({"env": values}) if values else {}


def to_run(record: dict, *, scored: bool = False) -> Run:
    """A record as a plotting :class:`Run`; ``scored``: its ``eval_utility`` is its score
    on the 16 scoring episodes alone (one point, as the page's tables have it), not its
    evaluation curve (whose episodes are the validation ones from commit 1ab3af9 on, and
    whose last point is the final policy, not the delivered one).

    Examples:
        >>> rec = {"name": "matd3_seed0", "algo": "matd3", "seed": 0, "overrides": [],
        ...        "score": {"utility_mean": 5.0, "fidelity_mean": 50.0, "delay_mean": 8.0},
        ...        "curve": [{"iteration": 10, "frames": 32000, "utility": 1.0},
        ...                  {"iteration": 20, "frames": 64000, "utility": 5.0}]}
        >>> run = to_run(rec)
        >>> run.kind, run.scalars["eval_utility"], run.scalars["eval_delay"]
        ('train', ([10, 20], [1.0, 5.0]), ([20], [8.0]))
        >>> to_run(rec, scored=True).scalars["eval_utility"]
        ([20], [5.0])
    """
    config = env_of(record)
    if "policy" in record:  # a reference
        return Run(Path(record.get("name", record["policy"])),
                   {"policy": record["policy"], **config}, "reference",
                   summary={**record["score"], "episodes": record.get("episodes")})
    steps = [p["iteration"] for p in record["curve"]]
    last = steps[-1:] or [0]
    scalars = {"frames": (steps, [float(p["frames"]) for p in record["curve"]]),
               "eval_utility": ((last, [record["score"]["utility_mean"]]) if scored else
                                (steps, [p["utility"] for p in record["curve"]]))}
    for metric in ("fidelity", "delay"):
        scalars[f"eval_{metric}"] = (last, [record["score"][f"{metric}_mean"]])
    return Run(Path(record["name"]), {"algo.name": record["algo"], "seed": record["seed"],
                                      **config, **rates_of(record)}, "train", scalars=scalars)


def draw_all(results: Path) -> list[Path]:
    """Draws every figure that has records under ``results``; returns the PNGs written.

    Examples:
        >>> draw_all(Path("no/such/results"))
        []
    """
    written = []
    fig4a = [r for r in load_records(results / "fig4a" / "runs") if not r.get("overrides")]
    refs4a = [r for r in load_records(results / "fig4a" / "references") if not r.get("overrides")]
    if fig4a and any(r["curve"] for r in fig4a):
        runs = [to_run(r) for r in fig4a + refs4a]
        written.append(draw("fig4a", runs, results / "fig4a", CURVES)[0])
        written.append(draw("fig5", runs, results / "fig4a")[0])
    fig4b = load_records(results / "fig4b" / "runs")
    if fig4b:
        refs = load_records(results / "fig4a" / "references_validation")
        written.append(draw("fig4b", [to_run(r) for r in fig4b + refs], results / "fig4b",
                            RATE_CURVES)[0])
    classes = load_records(results / "coordination" / "runs")
    if classes:
        refs = load_records(results / "fig4a" / "references_validation")
        runs = [replace(to_run(r), config={"learner": learner_of(r), "seed": r["seed"]})
                for r in classes]
        written.append(draw("coordination", runs + [to_run(r) for r in refs],
                            results / "coordination", CLASS_CURVES)[0])
    for folder in ON_POLICY_CAMPAIGNS:
        campaign = load_records(results / folder / "runs")
        if campaign:
            written.append(draw_campaign(campaign, greedy_validation(results),
                                         results / folder / f"{folder}.png"))
    sweep = load_records(results / "on_policy_batch" / "runs")
    if sweep:
        written.append(draw_sweep(sweep, results / "on_policy_batch" / "on_policy_batch.png"))
    for name in ("fig6a", "fig6b", "fig6c"):
        runs = load_records(results / name / "runs")
        refs = load_records(results / name / "references")
        if name in SHARED_POINT:  # N=5, R=40: the page's choice of Fig. 4a's records
            runs, refs = with_shared_point(name, runs, refs,
                                           load_records(results / "fig4a" / "runs"),
                                           load_records(results / "fig4a" / "references"))
        for read in ("makespan", "per_task"):
            members = [r for r in runs + refs if reading(r) == read]
            if not [r for r in members if "policy" not in r]:
                continue  # references alone: the table says it
            plain = [{**r, "overrides": [o for o in r["overrides"] if not o.startswith("env.delay")]}
                     for r in members]
            out = draw(name, [to_run(r, scored=True) for r in plain], results / name,
                       FigureSpec(**{**FIGURES[name].__dict__,
                                     "title": f"{FIGURES[name].title} ({read})"}))
            target = results / name / f"{name}_{read}.png"
            out[0].replace(target)
            out[1].replace(target.with_suffix(".csv"))
            written.append(target)
    return written
