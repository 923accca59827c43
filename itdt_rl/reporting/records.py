"""The per-run and per-reference records (``docs/results/<figure>/*/*.json``): loading
them and reading what they were run under (grid point, setting, reading of eq. 12,
the Fig. 4a policy a zero-shot or warm-started record comes from)."""
from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path

import yaml

from itdt_rl.reporting.constants import (
    ALGOS,
    FROM_FIG4A,
    SHARED_POINT,
    WARM_START,
    ZERO_SHOT,  # noqa: F401 (doctests)
)


def load_records(folder: Path) -> list[dict]:
    """The JSON records of ``folder`` (empty if it does not exist), by name.

    Examples:
        >>> load_records(Path("no/such/folder"))
        []
    """
    if not folder.is_dir():
        return []
    return [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]



def env_point(record: dict) -> tuple[str, ...]:
    """A record's grid point: its ``env.*`` overrides, sorted.

    Examples:
        >>> env_point({"overrides": ["env.num_uavs=3", "seed=1", "env.delay=per_task"]})
        ('env.delay=per_task', 'env.num_uavs=3')
    """
    return tuple(sorted(o for o in record.get("overrides", []) if o.startswith("env.")))



def setting(record: dict) -> tuple[str, ...]:
    """A record's training setting: its overrides other than ``env.*``, sorted.

    Examples:
        >>> setting({"overrides": ["env.num_uavs=3", "seed=1", WARM_START]})
        ('seed=1', 'warm_start_from=fig4a')
    """
    return tuple(sorted(o for o in record.get("overrides", []) if not o.startswith("env.")))



def references_by_point(records: list[dict]) -> dict[tuple[str, ...], dict[str, dict]]:
    """``{grid point: {policy: record}}`` of reference records.

    Examples:
        >>> refs = references_by_point([{"policy": "greedy", "overrides": ["env.num_uavs=3"]}])
        >>> list(refs), list(refs[("env.num_uavs=3",)])
        ([('env.num_uavs=3',)], ['greedy'])
    """
    out: dict = {}
    for r in records:
        out.setdefault(env_point(r), {})[r["policy"]] = r
    return out



def ref_value(refs: dict[str, dict], policy: str, metric: str = "utility") -> float | None:
    """A reference's scored ``<metric>_mean``; None if that reference is missing.

    Examples:
        >>> refs = {"greedy": {"score": {"utility_mean": 423.6}}}
        >>> ref_value(refs, "greedy"), ref_value({}, "optimum")
        (423.6, None)
    """
    rec = refs.get(policy)
    return rec["score"].get(f"{metric}_mean") if rec else None



def by_algo(records: list[dict]) -> dict[str, list[dict]]:
    """A run's records by algorithm (the page's order), each by seed.

    Examples:
        >>> groups = by_algo([{"algo": "matd3", "seed": 1}, {"algo": "su_hatd3", "seed": 0},
        ...                   {"algo": "matd3", "seed": 0}])
        >>> list(groups), [r["seed"] for r in groups["matd3"]]
        (['su_hatd3', 'matd3'], [0, 1])
    """
    out: dict[str, list[dict]] = {}
    for r in sorted(records, key=lambda r: r["seed"]):
        out.setdefault(r["algo"], []).append(r)
    return {a: out[a] for a in [*ALGOS, *sorted(set(out) - set(ALGOS))] if a in out}



def metric_values(runs: list[dict], metric: str) -> list[float]:
    """The scored ``<metric>_mean`` of each record.

    Examples:
        >>> metric_values([{"score": {"utility_mean": 1.5}}, {"score": {"utility_mean": 2.5}}],
        ...               "utility")
        [1.5, 2.5]
    """
    return [r["score"][f"{metric}_mean"] for r in runs]



def reading(record: dict) -> str:
    """The reading of eq. 12 a record was run under: its ``env.delay``, else the default.

    Examples:
        >>> reading({"overrides": ["env.delay=per_task"]}), reading({"overrides": []})
        ('per_task', 'makespan')
    """
    for o in record.get("overrides", []):
        if o.startswith("env.delay="):
            return o.split("=", 1)[1]
    return "makespan"



def grid_point(record: dict) -> tuple[str, ...]:
    """A record's grid point: its ``env.*`` overrides but ``env.delay``, in numeric order.

    Examples:
        >>> grid_point({"overrides": ["env.num_uavs=3", "env.delay=per_task", "seed=1"]})
        ('env.num_uavs=3',)
    """
    return tuple(o for o in env_point(record) if not o.startswith("env.delay="))



def point_order(point: tuple[str, ...]) -> tuple:
    """Sorts grid points by their numbers: ``num_uavs=3`` before ``num_uavs=10``.

    Examples:
        >>> sorted([("env.num_uavs=10",), ("env.num_uavs=3",)], key=point_order)
        [('env.num_uavs=3',), ('env.num_uavs=10',)]
    """
    return tuple((o.split("=")[0], [float(x) for x in re.findall(r"[\d.]+", o.split("=", 1)[-1])])
                 for o in point)



def rate_of(sett: Sequence[str]) -> str:
    """The actor rate of a Fig. 4b setting.

    Examples:
        >>> rate_of(["algo.updater.actor_lr=0.005", "algo.updater.critic_lr=0.005"])
        '0.005'
    """
    return next((o.split("=")[1] for o in sett if o.startswith("algo.updater.actor_lr=")), "?")



def warm_records(runs: list[dict], algos: Sequence[str], point: Sequence[str] | None = None
                 ) -> list[dict]:
    """The warm-started makespan records of ``algos`` (at ``point``, if given).

    Examples:
        >>> rec = {"algo": "matd3", "overrides": ["env.num_uavs=3", WARM_START]}
        >>> len(warm_records([rec], ["matd3"]))
        1
        >>> len(warm_records([rec], ["matd3"], ["env.num_uavs=7"]))  # another point
        0
    """
    return [r for r in runs if r["algo"] in algos and setting(r) == (WARM_START,)
            and reading(r) == "makespan" and (point is None or grid_point(r) == tuple(point))]



def from_fig4a(record: dict) -> str | None:
    """The setting (zero-shot or warm start) by which a record's policy comes from a Fig.
    4a run, or None.

    Examples:
        >>> from_fig4a({"overrides": ["env.num_uavs=3", WARM_START]}) == WARM_START
        True
        >>> from_fig4a({"overrides": ["env.num_uavs=3"]}) is None
        True
    """
    return next((s for s in FROM_FIG4A if s in setting(record)), None)



def source_name(record: dict) -> str:
    """The name of the Fig. 4a run whose policy file a zero-shot or warm-started record
    started from (its ``init_from`` or ``source``; else its algorithm's run of its seed).

    Examples:
        >>> source_name({"init_from": "docs/results/fig4a/runs/su_hatd3_seed2_per_task.policy.pt"})
        'su_hatd3_seed2_per_task'
        >>> source_name({"algo": "maddpg", "seed": 1})
        'maddpg_seed1'
    """
    path = record.get("init_from") or record.get("source")
    if path is None:
        return f"{record['algo']}_seed{record['seed']}"
    return Path(path).name.removesuffix(".policy.pt")



def source_runs(runs: list[dict], fig4a_runs: list[dict], override: str) -> list[dict]:
    """The Fig. 4a runs that the zero-shot and warm-started columns of ``runs`` come from,
    placed at their own point (``override``) in those columns: at N=5, R=40 such a column's
    value is its source run itself (same algorithm, seed and reading of eq. 12).

    Examples:
        >>> fig4a = [{"name": "su_hatd3_seed0", "algo": "su_hatd3", "seed": 0, "overrides": []}]
        >>> shot = {"algo": "su_hatd3", "seed": 0, "overrides": ["env.num_uavs=3", ZERO_SHOT]}
        >>> [r["overrides"] for r in source_runs([shot], fig4a, "env.num_uavs=5")]
        [['env.num_uavs=5', 'zero_shot_from=fig4a']]
    """
    by_name = {r["name"]: r for r in fig4a_runs if not grid_point(r) and not setting(r)}
    wanted = {(source_name(r), reading(r), from_fig4a(r)) for r in runs if from_fig4a(r)}
    return [at_point(by_name[name], override, how) for name, read, how in sorted(wanted)
            if name in by_name and reading(by_name[name]) == read]



def with_shared_point(figure: str, runs: list[dict], refs: list[dict], fig4a_runs: list[dict],
                      fig4a_refs: list[dict]) -> tuple[list[dict], list[dict]]:
    """Fig. 6a's or 6b's records with Fig. 4a's at N=5, R=40 (its point in their grid):
    Fig. 4a's references; its runs of the algorithms trained from scratch in ``runs``;
    the source runs of the zero-shot and warm-started columns (:func:`source_runs`).

    Examples:
        >>> runs = [{"algo": "su_hatd3", "seed": 0, "overrides": ["env.num_uavs=3"]}]
        >>> fig4a = [{"name": "su_hatd3_seed0", "algo": "su_hatd3", "seed": 0, "overrides": []}]
        >>> runs, refs = with_shared_point("fig6a", runs, [], fig4a, [{"policy": "greedy",
        ...                                                           "overrides": []}])
        >>> [r["overrides"] for r in runs], refs[0]["overrides"]
        ([['env.num_uavs=3'], ['env.num_uavs=5']], ['env.num_uavs=5'])
    """
    override = SHARED_POINT[figure]
    algos = {r["algo"] for r in runs if not from_fig4a(r)}
    runs = runs + [at_point(r, override) for r in fig4a_runs if r["algo"] in algos]
    runs = runs + source_runs(runs, fig4a_runs, override)
    return runs, refs + [at_point(r, override) for r in fig4a_refs]



def at_point(record: dict, override: str, *extra: str) -> dict:
    """A Fig. 4a record placed at a grid point of another figure (its overrides + one),
    with ``extra`` settings (``ZERO_SHOT``: the source of that point's zero-shot column).

    Examples:
        >>> at_point({"overrides": ["env.delay=per_task"]}, "env.num_uavs=5")["overrides"]
        ['env.num_uavs=5', 'env.delay=per_task']
        >>> at_point({"overrides": []}, "env.num_uavs=5", ZERO_SHOT)["overrides"]
        ['env.num_uavs=5', 'zero_shot_from=fig4a']
    """
    return {**record, "overrides": [override, *record.get("overrides", []), *extra]}


def env_mapping(overrides: list[str]) -> dict:
    """``env.*`` overrides as an env mapping, each value read as YAML (as Hydra reads it).

    Examples:
        >>> env_mapping(["env.num_uavs=3", "env.uav_frequency=[250,250]", "env.delay=per_task"])
        {'num_uavs': 3, 'uav_frequency': [250, 250], 'delay': 'per_task'}
    """
    out = {}
    for o in overrides:
        key, _, value = o.partition("=")
        if not key.startswith("env."):
            raise ValueError(f"not an env override: {o!r}")
        out[key[len("env."):]] = yaml.safe_load(value)
    return out
