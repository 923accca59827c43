"""One source for every default: a library part built by its short name, by its
``_target_`` and by its Python constructor (no arguments) has the same hyperparameters
(the algorithm's parts and the networks: the keys of ``model`` set the networks'
arguments); the default run builds the networks and hyperparameters written here; the
config reference (docs/configuration.md) lists every key with its default."""
from __future__ import annotations

import inspect
import math
import re
from dataclasses import asdict
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from itdt_rl.assembly import SECTIONS, AlgoConfig, build_algorithm, is_on_policy, part_config
from itdt_rl.config import arguments, locate
from itdt_rl.envs import REWARD_KEYS, ITDTConfig
from itdt_rl.modules import (
    ModelConfig,
    actor_network,
    build_critics,
    build_joint_policy,
    make_stochastic_policy,
)
from itdt_rl.modules.builders import NETWORKS as LIBRARY_NETWORKS
from itdt_rl.modules.builders import VALUE_NETWORKS, build_value, network_path
from itdt_rl.modules.values import make_pooled_value
from itdt_rl.objectives import MultiGroupPPOLoss
from itdt_rl.registry import defaults
from itdt_rl.replay import ReplayConfig, build_replay, compact_replay, replay_config
from itdt_rl.training.config import TrainConfig

from .test_configs import composed

ENV = ITDTConfig(num_uavs=2, num_sensors=3)
DOC = Path(__file__).resolve().parents[2] / "docs" / "configuration.md"


def hyperparameters(obj, seen=None) -> dict:
    """Every plain value a part holds: its attributes, those of its submodules, its
    optimizers' settings and its target update's rate; tensors as their shapes (scalars,
    such as a learnable prior's initial weight, as their values)."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return {}
    seen.add(id(obj))
    out = {"type": type(obj).__name__}
    for key, value in sorted(vars(obj).items()):
        if key.startswith("_") and key not in ("_parameters", "_buffers", "_modules"):
            continue
        if isinstance(value, (bool, int, float, str, type(None))):
            out[key] = value
        elif isinstance(value, (list, tuple)) and all(isinstance(v, (int, float, str)) for v in value):
            out[key] = list(value)
        elif isinstance(value, torch.optim.Optimizer):
            out[key] = [{k: v for k, v in g.items() if k != "params"} for g in value.param_groups]
        elif isinstance(value, dict) and all(isinstance(v, torch.optim.Optimizer) for v in value.values()):
            out[key] = {g: [{k: v for k, v in grp.items() if k != "params"} for grp in o.param_groups]
                        for g, o in value.items()}
        elif key == "units":
            out[key] = [repr(u) for u in value]
        elif key == "target_updater":
            out[key] = value.eps
        elif key == "_parameters" or key == "_buffers":  # a scalar (a prior): its value
            out[key] = {k: list(v.shape) if v.dim() else v.item()
                        for k, v in value.items() if v is not None}
        elif key == "_modules":
            out[key] = {k: hyperparameters(m, seen) for k, m in value.items() if m is not None}
    return out


def _built(section: str, config, *, seed: int = 0):
    """The part of ``config`` for ``section``, built around fresh seeded networks."""
    from itdt_rl.assembly import _build

    torch.manual_seed(seed)
    name = section.removeprefix("algo.")
    policy = build_joint_policy(ENV, ModelConfig())
    if name == "objective" and is_on_policy(config):
        return _build(name, config, policy, build_value(ENV, ModelConfig(), config.value),
                      drop=("value",))
    if name == "objective":
        return _build(name, config, policy, build_critics(ENV, ModelConfig(), config.num_critics),
                      drop=("reward",), reward_key=REWARD_KEYS[config.reward])
    if is_on_policy(config):
        loss = _build("objective", part_config({"kind": "ppo"}, "objective"), policy,
                      build_value(ENV, ModelConfig()), drop=("value",))
    else:
        sac = config._target_.endswith("SamplingPolicy")
        loss_cfg = part_config({"kind": "sac" if sac else "td3"}, "objective")
        loss = _build("objective", loss_cfg, policy,
                      build_critics(ENV, ModelConfig(), loss_cfg.num_critics), drop=("reward",),
                      reward_key=REWARD_KEYS[loss_cfg.reward])
    if name == "updater":
        return _build(name, config, loss, ENV)
    return _build(name, config, loss.policy)


def _python(section: str, path: str, *, seed: int = 0):
    """The same part by a plain Python call of its class, no arguments but the leading
    (and the per-UAV reward of the default run)."""
    torch.manual_seed(seed)
    cls = locate(path, section)
    policy = build_joint_policy(ENV, ModelConfig())
    per_uav = REWARD_KEYS["per_uav"]
    if getattr(cls, "on_policy", False):  # the PPO objective's parts: over the pooled value
        if section == "algo.objective":
            return cls(policy, make_pooled_value(ENV, pair_cells=ModelConfig().pair_cells))
        loss = MultiGroupPPOLoss(policy, make_pooled_value(ENV, pair_cells=ModelConfig().pair_cells))
        return cls(loss, ENV) if section == "algo.updater" else cls(loss.policy)
    if section == "algo.objective":
        n = {"MultiGroupDDPGLoss": 1}.get(cls.__name__, 2)
        return cls(policy, build_critics(ENV, ModelConfig(), n), reward_key=per_uav)
    if section == "algo.updater":
        loss_cls = locate(SECTIONS["objective"].path("td3"), "")
        return cls(loss_cls(policy, build_critics(ENV, ModelConfig(), 2), reward_key=per_uav), ENV)
    if cls.__name__ == "SamplingPolicy":
        return cls(make_stochastic_policy(policy))
    return cls(policy)


PARTS_BY_ALIAS = [(f"algo.{name}", alias) for name, section in SECTIONS.items()
                  for alias in section.options]


@pytest.mark.parametrize("section,alias", PARTS_BY_ALIAS, ids=lambda v: v)
def test_short_name_target_and_constructor_build_the_same_part(section, alias):
    name = section.removeprefix("algo.")
    path = SECTIONS[name].path(alias)
    by_alias = _built(section, part_config({"kind": alias}, name))
    by_target = _built(section, part_config({"_target_": path}, name))
    by_python = _python(section, path)
    assert type(by_alias) is type(by_target) is type(by_python) is locate(path, section)
    expected = hyperparameters(by_python)
    assert hyperparameters(by_alias) == expected
    assert hyperparameters(by_target) == expected


# ----------------------------------------------------------------------------- the networks
NETWORKS = [(network, alias) for network, parts in LIBRARY_NETWORKS.items() for alias in parts]
#: The ModelConfig keys of each library network: network -> short name -> {argument: key}.
MODEL_KEYS = {network: {alias: keys for alias, (_, keys) in parts.items()}
              for network, parts in LIBRARY_NETWORKS.items()}


def _path(network: str, alias: str) -> str:
    return network_path(LIBRARY_NETWORKS[network][alias][0])


def _network(network: str, model: ModelConfig):
    """The network ``network`` (an actor's body, or a critic) as the library builds it."""
    torch.manual_seed(0)
    if network == "critic":
        return build_critics(ENV, model, 1)[0]
    group = network.removesuffix("_actor")
    return actor_network(build_joint_policy(ENV, model).actor(group), group).body


def _called(network: str, alias: str, **arguments):
    """The same network by a plain Python call of its factory."""
    torch.manual_seed(0)
    factory = locate(_path(network, alias), network)
    if network == "critic":
        return factory(ENV, **arguments)
    return factory(ENV, network.removesuffix("_actor"), **arguments)


@pytest.mark.parametrize("network,alias", NETWORKS, ids=lambda v: v)
def test_a_network_by_short_name_by_target_and_by_call_is_the_same(network, alias):
    path = _path(network, alias)
    by_alias = _network(network, ModelConfig(**{network: alias}))
    by_target = _network(network, ModelConfig(**{network: {"_target_": path}}))
    expected = hyperparameters(_called(network, alias))
    assert hyperparameters(by_alias) == expected
    assert hyperparameters(by_target) == expected


#: A value other than the default for every key of ``model`` that sets a network argument.
CHANGED = {"sensor_actor_cells": [7], "actor_cells": [9], "critic_cells": [11, 5],
           "pair_cells": [6], "activation": "tanh", "distance_prior": 3.0,
           "centroid_prior": 2.0, "offloading_temperature": 0.5}


@pytest.mark.parametrize("network,alias", NETWORKS, ids=lambda v: v)
def test_the_model_keys_set_the_arguments_they_name(network, alias):
    model = ModelConfig(**{network: alias}, **CHANGED)
    keys = {arg: getattr(model, key) for arg, key in MODEL_KEYS[network][alias].items()}
    part = arguments(model.part(network))
    assert {arg: part[arg] for arg in keys} == keys
    # a factory's own arguments that no model key sets (attention's heads, two_round's
    # rounds) stay at its signature's defaults
    own = {name: p.default for name, p in inspect.signature(
        locate(_path(network, alias), network)).parameters.items()
        if p.kind is p.KEYWORD_ONLY and name not in keys}
    assert {arg: v for arg, v in part.items() if arg not in keys} == own
    by_alias = hyperparameters(_network(network, model))
    by_target = hyperparameters(_network(network, ModelConfig(**{network: {
        "_target_": _path(network, alias), **keys}})))
    assert by_alias == by_target == hyperparameters(_called(network, alias, **keys))
    assert by_alias != hyperparameters(_network(network, ModelConfig(**{network: alias})))


def test_the_flat_networks_have_the_widths_worked_out_by_hand():
    """N=2, R=3: a sensor observes 5 + 2 x 4 = 13 values and acts on 2, a UAV observes
    3 + 3 x 7 = 24 and acts on 2 + 3; the flat critic reads 3 x 13 + 2 x 24 + 3 x 2 + 2 x 5
    = 103. The flat networks keep the widths of the structured ones: [32], [64], [64, 64]."""
    def count(module):
        return sum(p.numel() for p in module.parameters())

    flat = ModelConfig(sensor_actor="mlp", uav_actor="mlp", critic="mlp")
    assert count(_network("sensor_actor", flat)) == 13 * 32 + 32 + 32 * 2 + 2
    assert count(_network("uav_actor", flat)) == 24 * 64 + 64 + 64 * 5 + 5
    assert count(_network("critic", flat)) == 103 * 64 + 64 + 64 * 64 + 64 + 64 + 1
    per_agent = ModelConfig(sensor_actor="mlp", uav_actor="mlp", share_params=False,
                            sensor_actor_cells=[7])
    assert count(_network("sensor_actor", per_agent)) == 3 * (13 * 7 + 7 + 7 * 2 + 2)


def test_the_replay_by_default_by_target_and_by_call_is_the_same():
    built = [build_replay(replay_config({}), ENV),
             build_replay(replay_config({"_target_": "itdt_rl.replay.compact_replay"}), ENV),
             compact_replay(ENV)]
    assert {(r.batch_size, r._storage.max_size) for r in built} == {(256, 1_000_000)}
    assert asdict(ReplayConfig()) == {"capacity": 1_000_000, "batch_size": 256}


def test_the_default_run_builds_the_networks_and_hyperparameters_written_here():
    """N=5, R=40 at the defaults (the values of the release, worked out by hand from the
    layer widths: docs/configuration.md)."""
    torch.manual_seed(0)
    algo = build_algorithm(ITDTConfig(), ModelConfig(), AlgoConfig())
    policy = dict(algo.policy.named_parameters())
    # sensor actor (two_round): round 1 is the per-UAV actor, a [32] score encoder over the
    # per-UAV features; UAV actor: [64]
    assert policy["sensor_actor.module.0.pairs.encoder.first.parts.0.weight"].shape == (32, 5)
    assert policy["uav_actor.module.0.motion_head.0.weight"].shape == (64, 67)
    # the round of prices on top of per_uav's 21 tensors and 14,055 weights: the message
    # Linear(32, 32) 1,056; the price MLP 36 -> [32] -> 4 (3 UAV features, the request sum,
    # 32 message features) 36*32 + 32 + 32*4 + 4 = 1,316; the rescoring pair layer [32, 4]
    # -> 32, one bias, 32*32 + 4*32 + 32 = 1,184; its output Linear(32, 1) 33: 11 tensors
    assert (len(policy), sum(p.numel() for p in policy.values())) == (
        21 + 11, 14055 + 1056 + 1316 + 1184 + 33)
    critics = dict(algo.loss.qvalue_network_params.items(True, True))
    # two pooled critics (stacked): pair encoder [64], per-UAV heads [64, 64]
    assert critics["module", "pair_encoder", "first", "parts", "0", "weight"].shape == (2, 64, 5)
    assert critics["module", "continuation_head", "2", "weight"].shape == (2, 64, 64)
    assert (len(critics), sum(p.numel() for p in critics.values())) == (23, 2 * 38722)
    loss = algo.loss
    assert type(loss).__name__ == "MultiGroupTD3Loss"
    assert (loss.num_qvalue_nets, loss.gamma, loss.reward_scale) == (2, 0.99, 0.01)
    assert (loss.policy_noise, loss.noise_clip) == (0.2, 0.5)
    assert loss.tensor_keys.reward == ("uav", "reward_share")
    u = algo.updater
    assert type(u).__name__ == "SequentialUpdater"
    assert (u.policy_delay, u.teammates, u.shuffle, u.max_grad_norm) == (2, "policy", False, None)
    assert [repr(x) for x in u.units] == [repr(x) for x in u.units[:1] + u.units[1:]]
    assert [x.group for x in u.units] == ["sensor", "uav"]
    assert u.critic_optimizer.param_groups[0]["lr"] == 1e-3
    assert {g: o.param_groups[0]["lr"] for g, o in u.actor_optimizers.items()} == {
        "sensor": 3e-4, "uav": 1e-4}
    assert math.isclose(u.target_updater.eps, 1 - 0.005)
    e = algo.exploration
    assert (e.sigma_init, e.sigma_end, e.annealing_frames, e.warmup_frames) == (
        0.3, 0.05, 500_000, 20_000)


# ----------------------------------------------------------------------------- the reference
def reference_rows() -> dict[str, dict[str, str]]:
    """The tables of docs/configuration.md: section -> key -> default (as written)."""
    rows: dict[str, dict[str, str]] = {}
    section = None
    for line in DOC.read_text().splitlines():
        heading = re.match(r"^### `([^`]+)`", line)
        if heading:
            section = heading.group(1)
            rows[section] = {}
            continue
        cell = re.match(r"^\| `([^`]+)` \| `([^`]*)` \|", line)
        if cell and section:
            rows[section][cell.group(1)] = cell.group(2)
    return rows


def _written(value) -> str:
    """A default as the reference writes it (yaml's scalars, lists in flow style)."""
    if isinstance(value, list):
        return "[" + ", ".join(_written(v) for v in value) + "]"
    return OmegaConf.to_yaml(OmegaConf.create({"v": value})).strip()[3:]


def sources() -> dict[str, dict]:
    nodes = {f"{k.rsplit('/', 1)[0].replace('/', '.')} = {k.rsplit('/', 1)[1]}": v
             for k, v in defaults().items() if k.startswith("algo/")}
    nodes["model"] = defaults()["model/default"]
    nodes["replay"] = defaults()["replay/default"]
    nodes["train"] = asdict(TrainConfig())
    nodes["env"] = ITDTConfig().to_dict()
    nodes["evaluate"] = {"policy": "greedy", **defaults()["evaluate_defaults"]}
    return nodes


def test_the_config_reference_lists_every_key_with_its_default():
    rows = reference_rows()
    for section, node in sources().items():
        assert section in rows, f"docs/configuration.md has no table for {section}"
        assert list(rows[section]) == list(node), section
        for key, value in node.items():
            assert rows[section][key] == _written(value), f"{section}.{key}"
    assert set(rows) == set(sources())


#: The networks of the reference's table: the model's and the on-policy values, each
#: short name's (``_target_``, {argument: ModelConfig key}).
TABLE_NETWORKS = {
    **{network: {alias: (_path(network, alias), keys) for alias, keys in parts.items()}
       for network, parts in MODEL_KEYS.items()},
    "value": {alias: (network_path(factory), keys)
              for alias, (factory, keys) in VALUE_NETWORKS.items()},
}


def network_rows() -> dict[tuple[str, str], tuple[str, dict[str, str]]]:
    """The networks' table of docs/configuration.md: (network, short name) -> its
    ``_target_`` and {argument: key}."""
    rows = {}
    for line in DOC.read_text().splitlines():
        row = re.match(r"^\| (\w+) \| (\w+) \| `([\w.]+)` \| (.+) \|$", line)
        if row and row.group(1) in TABLE_NETWORKS:
            arguments = dict(re.findall(r"(\w+): `(\w+)`", row.group(4)))
            rows[row.group(1), row.group(2)] = (row.group(3), arguments)
    return rows


def test_the_config_reference_names_every_network_its_target_and_keys():
    assert network_rows() == {(network, alias): row for network, parts in TABLE_NETWORKS.items()
                              for alias, row in parts.items()}


def test_the_composed_default_run_is_the_reference():
    container = OmegaConf.to_container(composed(), resolve=True)
    nodes = sources()
    assert container["algo"]["objective"] == nodes["algo.objective = td3"]
    assert container["algo"]["updater"] == nodes["algo.updater = sequential"]
    assert container["algo"]["exploration"] == nodes["algo.exploration = gaussian"]
    for name in ("model", "replay", "train", "env"):
        assert container[name] == nodes[name], name
