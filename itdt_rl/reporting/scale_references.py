"""The references' utility per slot at every scale the results page scored them (random,
greedy and the exact per-slot optimum, on its 16 scoring episodes), for reading any
score there: :func:`references_for` looks them up by environment, episodes and seed;
:func:`reference_module` writes the table (``itdt_rl/reporting/_reference_values.py``)
from the records, as ``python scripts/results_page.py`` does."""
from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.reporting import _reference_values
from itdt_rl.reporting.constants import REFERENCES
from itdt_rl.reporting.records import load_records


def env_key(env: Mapping | ITDTConfig) -> tuple[str, ...]:
    """An environment as the values that differ from :class:`ITDTConfig`'s defaults.

    Examples:
        >>> env_key({"num_uavs": 3, "num_sensors": 40, "uav_frequency": [2000, 2000]})
        ('num_uavs=3', 'uav_frequency=[2000.0, 2000.0]')
        >>> env_key(ITDTConfig())
        ()
    """
    values = env.to_dict() if isinstance(env, ITDTConfig) else dict(env)
    config = ITDTConfig.from_mapping({k: v for k, v in values.items()
                                      if k in ITDTConfig().to_dict()}).to_dict()
    defaults = ITDTConfig().to_dict()
    text = lambda v: json.dumps(list(v) if isinstance(v, tuple) else v)  # noqa: E731
    return tuple(sorted(f"{k}={text(v)}" for k, v in config.items()
                        if k in values and text(v) != text(defaults[k])))


def references_for(env: Mapping | ITDTConfig, episodes: int, seed: int) -> dict[str, float] | None:
    """Random's, greedy's and the optimum's utility per slot on these episodes of this
    environment, where the results page scored them; else None.

    Examples:
        >>> refs = references_for(ITDTConfig(), 16, 12345)
        >>> {name: round(value, 1) for name, value in refs.items()}
        {'random': -879.7, 'greedy': 423.6, 'optimum': 950.3}
        >>> references_for(ITDTConfig(), 2, 12345) is None  # other episodes
        True
    """
    if (episodes, seed) != (_reference_values.EPISODES, _reference_values.SEED):
        return None
    return _reference_values.REFERENCES.get(env_key(env))


def reference_module(results: Path) -> str:
    """The text of ``_reference_values.py`` from the reference records under ``results``:
    every point with all three references on the scoring episodes.

    Examples:
        >>> "REFERENCES = {\\n}" in reference_module(Path("no/such/results"))
        True
    """
    table: dict[tuple[str, ...], dict[str, float]] = {}
    for folder in sorted(results.glob("*/references")):
        for r in load_records(folder):
            if (r.get("policy") in REFERENCES and "env" in r and
                    (r["episodes"], r["seed"]) == (_reference_values.EPISODES,
                                                   _reference_values.SEED)):
                table.setdefault(env_key(r["env"]), {})[r["policy"]] = r["score"]["utility_mean"]
    rows = [f"    {key!r}: {{{', '.join(f'{p!r}: {v[p]!r}' for p in REFERENCES)}}},"
            for key, v in sorted(table.items()) if all(p in v for p in REFERENCES)]
    return (f'"""{_reference_values.__doc__}"""\n'
            "# ruff: noqa: E501 (generated)\n"
            f"EPISODES = {_reference_values.EPISODES}\nSEED = {_reference_values.SEED}\n"
            "#: ``{env values that differ from the defaults: {reference: utility per slot}}``.\n"
            "REFERENCES = {\n" + "".join(row + "\n" for row in rows) + "}\n")
