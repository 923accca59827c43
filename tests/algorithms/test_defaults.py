"""One source for every default: a library part built by its short name, by its
``_target_`` and by its Python constructor (no arguments) has the same hyperparameters;
the default run builds the networks and hyperparameters written here; the config
reference (docs/configuration.md) lists every key with its default."""
from __future__ import annotations

import math
import re
from dataclasses import asdict
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from itdt_rl.assembly import AlgoConfig, build_algorithm, part_config
from itdt_rl.config import ALIASES, PARTS, build_part, locate, target_config
from itdt_rl.config.store import defaults
from itdt_rl.envs import ITDTConfig
from itdt_rl.modules import ModelConfig, build_critics, build_joint_policy, make_stochastic_policy
from itdt_rl.modules.pooled_critic import make_pooled_critic
from itdt_rl.replay import ReplayConfig, build_replay, compact_replay, replay_config
from itdt_rl.training.config import TrainConfig

from .test_configs import composed

ENV = ITDTConfig(num_uavs=2, num_sensors=3)
DOC = Path(__file__).resolve().parents[2] / "docs" / "configuration.md"


def hyperparameters(obj, seen=None) -> dict:
    """Every plain value a part holds: its attributes, those of its submodules, its
    optimizers' settings and its target update's rate; tensors as their shapes."""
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
        elif key == "_parameters" or key == "_buffers":
            out[key] = {k: list(v.shape) for k, v in value.items() if v is not None}
        elif key == "_modules":
            out[key] = {k: hyperparameters(m, seen) for k, m in value.items() if m is not None}
    return out


def _built(section: str, config, *, seed: int = 0):
    """The part of ``config`` for ``section``, built around fresh seeded networks."""
    torch.manual_seed(seed)
    policy = build_joint_policy(ENV, ModelConfig())
    if section == "algo.objective":
        return build_part(config, policy, build_critics(ENV, ModelConfig(), config.num_critics))
    loss_cfg = part_config({"kind": "sac" if config.kind == "sample" else "td3"}, "objective")
    loss = build_part(loss_cfg, policy, build_critics(ENV, ModelConfig(), loss_cfg.num_critics))
    return build_part(config, loss if section == "algo.updater" else loss.policy)


def _python(section: str, path: str, *, seed: int = 0):
    """The same part by a plain Python call of its class, no arguments but the leading."""
    torch.manual_seed(seed)
    cls = locate(path, section)
    policy = build_joint_policy(ENV, ModelConfig())
    if section == "algo.objective":
        n = {"MultiGroupDDPGLoss": 1}.get(cls.__name__, 2)
        return cls(policy, build_critics(ENV, ModelConfig(), n))
    if section == "algo.updater":
        loss_cls = locate(ALIASES["algo.objective"]["td3"], "")
        return cls(loss_cls(policy, build_critics(ENV, ModelConfig(), 2)))
    if cls.__name__ == "SamplingPolicy":
        return cls(make_stochastic_policy(policy))
    return cls(policy)


PARTS_BY_ALIAS = [(section, alias) for section, aliases in ALIASES.items() for alias in aliases]


@pytest.mark.parametrize("section,alias", PARTS_BY_ALIAS, ids=lambda v: v)
def test_short_name_target_and_constructor_build_the_same_part(section, alias):
    path = ALIASES[section][alias]
    kind = PARTS[section.split(".")[-1]]
    by_alias = _built(section, target_config({"kind": alias}, section, kind))
    by_target = _built(section, target_config({"_target_": path}, section, kind))
    by_python = _python(section, path)
    assert type(by_alias) is type(by_target) is type(by_python) is locate(path, section)
    expected = hyperparameters(by_python)
    assert hyperparameters(by_alias) == expected
    assert hyperparameters(by_target) == expected


def test_the_pooled_critic_by_name_by_target_and_by_call_is_the_same():
    by_name = build_critics(ENV, ModelConfig(critic="pooled"), 1)[0]
    by_target = build_critics(ENV, ModelConfig(critic={
        "_target_": "itdt_rl.modules.pooled_critic.make_pooled_critic"}), 1)[0]
    by_call = make_pooled_critic(ENV)
    assert hyperparameters(by_name) == hyperparameters(by_target) == hyperparameters(by_call)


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
    # sensor actor: a [32] score encoder over the per-UAV features; UAV actor: [64]
    assert policy["sensor_actor.module.0.encoder.first.parts.0.weight"].shape == (32, 5)
    assert policy["uav_actor.module.0.motion_head.0.weight"].shape == (64, 67)
    assert (len(policy), sum(p.numel() for p in policy.values())) == (21, 14055)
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
    return nodes


def test_the_config_reference_lists_every_key_with_its_default():
    rows = reference_rows()
    for section, node in sources().items():
        assert section in rows, f"docs/configuration.md has no table for {section}"
        assert list(rows[section]) == list(node), section
        for key, value in node.items():
            assert rows[section][key] == _written(value), f"{section}.{key}"
    assert set(rows) == set(sources())


def test_the_composed_default_run_is_the_reference():
    container = OmegaConf.to_container(composed(), resolve=True)
    nodes = sources()
    assert container["algo"]["objective"] == nodes["algo.objective = td3"]
    assert container["algo"]["updater"] == nodes["algo.updater = sequential"]
    assert container["algo"]["exploration"] == nodes["algo.exploration = gaussian"]
    for name in ("model", "replay", "train", "env"):
        assert container[name] == nodes[name], name
