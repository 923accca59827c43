"""The defaults that Hydra composes, registered with hydra-zen's store from their one source.

Every default is written once: a part's in the signature of its class or factory (an
objective's, an updater's, an exploration's, a network's), from which hydra-zen
generates its config (:func:`itdt_rl.config.part_node`), the rest in a config dataclass
(:class:`~itdt_rl.modules.builders.ModelConfig`, whose defaults are read from its
networks' factories, :class:`~itdt_rl.replay.ReplayConfig`,
:class:`~itdt_rl.training.config.TrainConfig`, :class:`~itdt_rl.envs.ITDTConfig`,
:class:`~itdt_rl.metrics.ScoringConfig` for the scoring app). The yaml files of
``itdt_rl/conf/`` hold only what an algorithm, a preset or an experiment changes.
:func:`register` puts the full defaults into Hydra's ConfigStore under the names that the
yaml's defaults lists use (the short names ``algo/objective/td3``,
``algo/updater/sequential``, ``algo/exploration/gaussian`` are config-group options whose
nodes name their classes by ``_target_``; ``model/default``, ``replay/default``,
``train/default``, ``env/itdt``, ``evaluate_defaults``), so that
``python -m itdt_rl.train --cfg job`` (and ``python -m itdt_rl.evaluate --cfg job``) shows
every resolved value. The apps call it on import; so must any code that composes
``itdt_rl/conf/`` itself (``import itdt_rl.train`` does).
"""
from __future__ import annotations

from dataclasses import asdict
from typing import Any

from hydra_zen import ZenStore
from omegaconf import OmegaConf

from itdt_rl.assembly import SECTIONS
from itdt_rl.config import locate, part_node
from itdt_rl.envs import ITDTConfig
from itdt_rl.metrics import ScoringConfig
from itdt_rl.modules.builders import ModelConfig
from itdt_rl.replay import ReplayConfig
from itdt_rl.training.config import TrainConfig


def algorithm_nodes() -> dict[str, type]:
    """The config of every library part of an algorithm, by ``"algo/<section>/<name>"``.

    Examples:
        >>> sorted(algorithm_nodes())[:3]
        ['algo/exploration/gaussian', 'algo/exploration/on_policy', 'algo/exploration/sample']
    """
    nodes = {}
    for name, section in SECTIONS.items():
        for option in section.options:
            path = section.path(option)
            factory = locate(path, f"algo.{name}._target_")
            nodes[f"algo/{name}/{option}"] = part_node(
                factory, path, len(section.leading), section.passed, section.base_of(factory))
    return nodes


def defaults() -> dict[str, dict[str, Any]]:
    """Every registered node as plain values: ``"<group>/<name>"`` -> its config
    (``evaluate_defaults``, the scoring app's, has no group).

    Examples:
        >>> defaults()["algo/objective/ddpg"]["num_critics"]
        1
        >>> defaults()["model/default"]["critic"], defaults()["env/itdt"]["num_uavs"]
        ('pooled', 5)
    """
    nodes = {path: OmegaConf.to_container(OmegaConf.structured(node))
             for path, node in algorithm_nodes().items()}
    nodes["evaluate_defaults"] = asdict(ScoringConfig())
    nodes["model/default"] = asdict(ModelConfig())
    nodes["replay/default"] = asdict(ReplayConfig())
    nodes["train/default"] = asdict(TrainConfig())
    nodes["env/itdt"] = ITDTConfig().to_dict()
    return nodes


def register() -> None:
    """Stores :func:`defaults` in Hydra's ConfigStore (again: the same nodes), with
    hydra-zen's store. The nodes go in as plain values, so that composing a yaml or an
    override checks nothing itself: :class:`~itdt_rl.training.config.RunConfig` reads the
    result, and each part checks its own values, with errors that name the key.

    Examples:
        >>> from hydra.core.config_store import ConfigStore
        >>> register()
        >>> "td3.yaml" in ConfigStore.instance().repo["algo"]["objective"]
        True
    """
    store = ZenStore(name="itdt_rl", overwrite_ok=True)
    for path, node in defaults().items():
        group, _, name = path.rpartition("/")
        store(node, group=group or None, name=name)
    store.add_to_hydra_store(overwrite_ok=True)
