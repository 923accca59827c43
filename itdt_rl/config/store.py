"""The defaults that Hydra composes, registered from their one source.

Every default is written once: a part's in the signature of its class or factory (an
objective's, an updater's, an exploration's, a network's), the rest in a config dataclass
(:class:`~itdt_rl.modules.builders.ModelConfig`, whose defaults are read from its
networks' factories, :class:`~itdt_rl.replay.ReplayConfig`,
:class:`~itdt_rl.training.config.TrainConfig`, :class:`~itdt_rl.envs.ITDTConfig`,
:class:`~itdt_rl.metrics.ScoringConfig` for the scoring app). The
yaml files of ``itdt_rl/conf/`` hold only what an algorithm, a preset or an experiment changes;
:func:`register` puts the full defaults into Hydra's ConfigStore under the names that the
yaml's defaults lists use (``algo/objective/td3``, ``algo/updater/sequential``,
``algo/exploration/gaussian``, ``model/default``, ``replay/default``, ``train/default``,
``env/itdt``, ``evaluate_defaults``, ...), so that ``python -m itdt_rl.train --cfg job``
(and ``python -m itdt_rl.evaluate --cfg job``) shows every resolved value. The apps call it on import; so must any code that composes ``itdt_rl/conf/`` itself
(``import itdt_rl.train`` does).

This is the one module of :mod:`itdt_rl.config` that reads the parts themselves (it is
imported by the apps only, never by the parts).
"""
from __future__ import annotations

from dataclasses import asdict
from typing import Any

from hydra.core.config_store import ConfigStore

from itdt_rl.config.parts import ALIASES, PARTS, target_config


def part_defaults(section: str, alias: str) -> dict[str, Any]:
    """The full config of the library part ``alias`` of ``section``: its ``_target_``,
    every argument at its signature's default, and the section's reserved keys.

    Examples:
        >>> part_defaults("algo.updater", "simultaneous")["teammates"]
        'buffer'
    """
    kind = PARTS[section.split(".")[-1]]
    return asdict(target_config({"kind": alias}, section, kind))


def defaults() -> dict[str, dict[str, Any]]:
    """Every registered node: ``"<group>/<name>"`` -> its config (``evaluate_defaults``,
    the scoring app's, has no group). The algorithm's parts
    are groups of their own (``algo/updater=simultaneous``); the networks are chosen
    inside ``model/default`` by short name (``model.critic=mlp``).

    Examples:
        >>> defaults()["algo/objective/ddpg"]["num_critics"]
        1
        >>> defaults()["model/default"]["critic"], defaults()["env/itdt"]["num_uavs"]
        ('pooled', 5)
    """
    from itdt_rl.envs import ITDTConfig
    from itdt_rl.metrics import ScoringConfig
    from itdt_rl.modules.builders import ModelConfig
    from itdt_rl.replay import ReplayConfig
    from itdt_rl.training.config import TrainConfig

    nodes = {f"{section.replace('.', '/')}/{alias}": part_defaults(section, alias)
             for section, aliases in ALIASES.items() if section.startswith("algo.")
             for alias in aliases}
    nodes["evaluate_defaults"] = asdict(ScoringConfig())
    nodes["model/default"] = asdict(ModelConfig())
    nodes["replay/default"] = asdict(ReplayConfig())
    nodes["train/default"] = asdict(TrainConfig())
    nodes["env/itdt"] = ITDTConfig().to_dict()
    return nodes


def register() -> None:
    """Stores :func:`defaults` in Hydra's ConfigStore (again: the same nodes).

    Examples:
        >>> register()
        >>> "td3.yaml" in ConfigStore.instance().repo["algo"]["objective"]
        True
    """
    store = ConfigStore.instance()
    for path, node in defaults().items():
        group, _, name = path.rpartition("/")
        store.store(group=group or None, name=name, node=node)
