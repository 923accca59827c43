"""Hydra configs: the four algorithms compose and train, the composed defaults are the
dataclasses', bad values fail before any work with an error that names the key and the
value."""
from __future__ import annotations

import json
import re
from dataclasses import asdict
from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_dir
from hydra.errors import MissingConfigException
from omegaconf import OmegaConf

from itdt_rl.assembly import AlgoConfig, build_algorithm, short_name
from itdt_rl.envs import ITDTConfig
from itdt_rl.modules import ModelConfig, build_critics, build_joint_policy
from itdt_rl.objectives import MultiGroupDDPGLoss, MultiGroupTD3Loss
from itdt_rl.plotting.aggregate import flatten
from itdt_rl.replay import ReplayConfig
from itdt_rl.train import train
from itdt_rl.training.config import RunConfig, TrainConfig
from itdt_rl.training.logs import read_scalars
from itdt_rl.updaters import SequentialUpdater, SimultaneousUpdater

from .conftest import TINY_OVERRIDES

CONF = Path(__file__).resolve().parents[2] / "itdt_rl" / "conf"

#: The spec's table (docs/algorithms.md): critics, actor update, teammates, delay.
TABLE = {
    "su_hatd3": ("td3", 2, "sequential", "policy", 2),
    "haddpg": ("ddpg", 1, "sequential", "policy", 1),
    "matd3": ("td3", 2, "simultaneous", "buffer", 2),
    "maddpg": ("ddpg", 1, "simultaneous", "buffer", 1),
}


def composed(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=list(overrides))


# ----------------------------------------------------------------------------- composition
@pytest.mark.parametrize("name", sorted(TABLE))
def test_algorithm_config_composes_as_the_spec_says(name):
    kind, critics, updater, teammates, delay = TABLE[name]
    algo = AlgoConfig.from_mapping(composed(f"algo={name}").algo)
    assert algo.name == name
    assert (short_name(algo.objective, "objective"), algo.objective.num_critics) == (kind, critics)
    assert (short_name(algo.updater, "updater"), algo.updater.teammates, algo.updater.policy_delay) == (
        updater, teammates, delay)
    assert algo.updater.order == ["sensor", "uav"]  # the paper: sensors first
    assert algo.updater.tau == 0.005 and algo.objective.gamma == 0.99  # the paper's values
    # TD3 smoothing N(0, 0.2) clipped at 0.5; DDPG none
    smoothing = (0.2, 0.5) if kind == "td3" else (0.0, 0.0)
    assert (algo.objective.policy_noise, algo.objective.noise_clip) == smoothing
    built = build_algorithm(ITDTConfig(num_uavs=2, num_sensors=3),
                            ModelConfig(actor_cells=[4], sensor_actor_cells=[4], critic_cells=[4]),
                            algo)
    assert type(built.loss) is {"td3": MultiGroupTD3Loss, "ddpg": MultiGroupDDPGLoss}[kind]
    assert built.loss.num_qvalue_nets == critics and built.loss.policy_noise == smoothing[0]
    assert type(built.updater) is {"sequential": SequentialUpdater,
                                   "simultaneous": SimultaneousUpdater}[updater]
    assert built.updater.teammates == teammates and built.updater.policy_delay == delay


@pytest.mark.parametrize("name", sorted(TABLE))
def test_algorithm_trains_two_iterations(name, tmp_path):
    cfg = composed(f"algo={name}", *TINY_OVERRIDES)
    summary = train(cfg, run_dir=tmp_path)
    # 2 envs x 5 slots = 10 frames an iteration; warm-up (10 frames) ends after the first
    assert summary["algo"] == name
    assert (summary["iterations"], summary["frames"], summary["updates"]) == (2, 20, 4)
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    assert (tmp_path / "checkpoints" / "last.pt").is_file()
    saved = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert saved["algo"]["name"] == name
    scalars = read_scalars(tmp_path)
    for metric in ("return", "eval_return", "loss_critic", "loss_actor", "sigma"):
        assert scalars[metric][0] == [1, 2], metric


def test_unknown_algorithm_name_is_a_clear_error():
    with pytest.raises(MissingConfigException) as error:
        composed("algo=ppo")
    message = str(error.value)
    assert "Could not find 'algo/ppo'" in message
    for name in TABLE:  # the error lists the algorithms there are
        assert name in message


# ----------------------------------------------------------------------------- drift
# No yaml repeats a default: the parts' signatures and the config dataclasses hold them,
# registered by itdt_rl.registry (tests/algorithms/test_defaults.py holds their values).
def test_composed_sections_are_their_dataclass_defaults():
    container = OmegaConf.to_container(composed(), resolve=True)
    assert container["model"] == asdict(ModelConfig())
    assert container["replay"] == asdict(ReplayConfig())
    assert container["train"] == asdict(TrainConfig())
    assert container["env"] == ITDTConfig().to_dict()


def test_no_component_yaml_repeats_a_registered_default():
    """Where a group's default node is registered, no yaml of the same name stands beside
    it (a file would shadow or repeat the node)."""
    from itdt_rl.registry import defaults

    assert [path for path in defaults() if (CONF / f"{path}.yaml").exists()] == []


def test_spec_defaults_in_the_composed_config():
    """The paper's numbers (docs/algorithms.md "Defaults")."""
    def part(override, section):
        return OmegaConf.to_container(composed(override).algo[section], resolve=True)

    assert OmegaConf.to_container(composed().replay) == {"capacity": 1_000_000, "batch_size": 256}
    td3 = part("algo=su_hatd3", "objective")
    assert (td3["num_critics"], td3["policy_noise"], td3["noise_clip"], td3["gamma"]) == (
        2, 0.2, 0.5, 0.99)
    for algo in ("su_hatd3", "matd3"):
        assert part(f"algo={algo}", "updater")["tau"] == 0.005
    ddpg = part("algo=haddpg", "objective")
    assert (ddpg["num_critics"], ddpg["policy_noise"]) == (1, 0.0)
    # the losses' own defaults agree with their yaml
    cfg = ITDTConfig(num_uavs=1, num_sensors=2)
    model = ModelConfig(actor_cells=[4], sensor_actor_cells=[4], critic_cells=[4])
    for cls, values, n in ((MultiGroupTD3Loss, td3, 2), (MultiGroupDDPGLoss, ddpg, 1)):
        loss = cls(build_joint_policy(cfg, model), build_critics(cfg, model, n))
        assert (loss.num_qvalue_nets, loss.policy_noise, loss.noise_clip, loss.gamma) == (
            values["num_critics"], values["policy_noise"], values["noise_clip"], values["gamma"])


ALGO_FILES = sorted(p.stem for p in (CONF / "algo").glob("*.yaml"))


@pytest.mark.parametrize("name", ALGO_FILES)
def test_composed_algorithm_equals_its_validated_dataclass(name):
    """Every key the yaml composes is a dataclass field with that value, and vice versa."""
    container = OmegaConf.to_container(composed(f"algo={name}").algo, resolve=True)
    assert asdict(AlgoConfig.from_mapping(container)) == container


def test_composed_run_config_equals_its_validated_dataclasses():
    container = OmegaConf.to_container(composed(), resolve=True)
    run = RunConfig.from_mapping(container)
    assert run.env.to_dict() == container["env"]
    assert asdict(run.algo) == container["algo"]
    assert asdict(run.model) == container["model"]
    assert asdict(run.replay) == container["replay"]
    assert asdict(run.train) == container["train"]
    assert run.seed == container["seed"] == 0


# ----------------------------------------------------------------------------- bad values
BAD = [
    # (override, key named in the error, the bad value as the error shows it)
    ("algo.updater.actor_lr=-1e-3", "algo.updater.actor_lr", "got -0.001"),
    ("algo.updater.critic_lr=0", "algo.updater.critic_lr", "got 0"),
    ("+algo.updater.kind=parallel", "algo.updater.kind", "got 'parallel'"),
    ("algo.updater.unit=squad", "algo.updater.unit", "got 'squad'"),
    ("algo.updater.teammates=team", "algo.updater.teammates", "got 'team'"),
    ("algo.updater.policy_delay=0", "algo.updater.policy_delay", "got 0"),
    ("algo.updater.tau=0", "algo.updater.tau", "got 0"),
    ("algo.updater.tau=1.5", "algo.updater.tau", "got 1.5"),
    ("algo.updater.order=[uav]", "algo.updater.order", "got ['uav']"),
    ("algo.updater.max_grad_norm=-1.0", "algo.updater.max_grad_norm", "got -1.0"),
    ("algo.updater.shuffle=yes", "algo.updater.shuffle", "got 'yes'"),
    ("algo.updater.lr_decay=step", "algo.updater.lr_decay", "got 'step'"),
    ("algo.updater.lr_decay=linear", "algo.updater.lr_decay_updates", "got None"),
    ("algo.updater.lr_final_fraction=1.5", "algo.updater.lr_final_fraction", "got 1.5"),
    ("algo.updater.critic_warmup_updates=-1", "algo.updater.critic_warmup_updates", "got -1"),
    ("+algo.objective.kind=a2c", "algo.objective.kind", "got 'a2c'"),
    ("algo.objective.gamma=1.5", "algo.objective.gamma", "got 1.5"),
    ("algo.objective.reward_scale=-1.0", "algo.objective.reward_scale", "got -1.0"),
    ("algo.objective.num_critics=0", "algo.objective.num_critics", "got 0"),
    ("algo.objective.policy_noise=-0.1", "algo.objective.policy_noise", "got -0.1"),
    ("algo.exploration.sigma_init=-1.0", "algo.exploration.sigma_init", "got -1.0"),
    ("algo.exploration.warmup_frames=-5", "algo.exploration.warmup_frames", "got -5"),
    ("algo.exploration.annealing_frames=0", "algo.exploration.annealing_frames", "got 0"),
    ("+algo.updater.lr=0.1", "algo.updater.lr", "got 0.1"),
    ("replay.batch_size=0", "replay.batch_size", "got 0"),
    ("replay.capacity=-1", "replay.capacity", "got -1"),
    ("train.num_envs=0", "train.num_envs", "got 0"),
    ("train.updates_per_iteration=-1", "train.updates_per_iteration", "got -1"),
    ("model.activation=gelu", "model.activation", "got 'gelu'"),
    ("model.critic_cells=[0]", "model.critic_cells", "got [0]"),
    ("model.share_params=no", "model.share_params", "got 'no'"),
    ("env.num_uavs=0", "num_uavs", "got 0"),
    ("seed=-1", "seed", "got -1"),
]


def assert_refused_before_any_work(cfg, run_dir, key: str, shown: str) -> None:
    """Training ``cfg`` fails with an error naming ``key`` and showing ``shown`` (the bad
    value as the error writes it, not a prefix of a longer one), and writes nothing."""
    with pytest.raises(ValueError) as error:
        train(cfg, run_dir=run_dir)
    message = str(error.value)
    assert key in message and re.search(re.escape(shown) + r"(?![\w.])", message), message
    assert not run_dir.exists()  # nothing written: no config, no checkpoint, no CSV


@pytest.mark.parametrize("override,key,shown", BAD, ids=[b[0] for b in BAD])
def test_bad_value_fails_before_any_work_naming_key_and_value(override, key, shown, tmp_path):
    assert_refused_before_any_work(composed(*TINY_OVERRIDES, override), tmp_path / "run", key,
                                   shown)


@pytest.mark.parametrize("algo", ["su_hatd3", "maddpg"])
def test_paper_literal_preset_restores_the_flat_learner(algo):
    """The paper's networks (flat MLPs, tanh scores) and its one shared reward."""
    cfg = composed(f"algo={algo}", "+preset=paper_literal")
    run = RunConfig.from_mapping(OmegaConf.to_container(cfg, resolve=True))
    assert (run.model.sensor_actor, run.model.uav_actor, run.model.critic) == ("mlp",) * 3
    assert run.model.offloading_head == "tanh" and run.model.critic_cells == [256, 256]
    assert (run.algo.objective.reward, run.algo.objective.gamma) == ("shared", 0.99)
    assert run.algo.updater.sensor_actor_lr is None  # one actor rate, the paper's 1e-4
    assert run.algo.name == algo


def test_clone_optimum_bc_preset_is_the_levers_fast_learner():
    """The preset sets exactly the five values the levers row ran with, nothing else."""
    plain = flatten(OmegaConf.to_container(composed(), resolve=True))
    preset = flatten(OmegaConf.to_container(composed("+preset=clone_optimum_bc"), resolve=True))
    changed = {key: value for key, value in preset.items() if plain.get(key) != value}
    assert changed == {"train.clone_from": "optimum", "train.clone_frames": 800,
                       "train.clone_envs": 16, "train.clone_regularization": 2.5,
                       "algo.updater.critic_warmup_updates": 1000}
    assert set(preset) == set(plain)


@pytest.mark.parametrize("algo", ["su_hatd3", "haddpg", "matd3", "maddpg", "hasac", "masac"])
def test_every_algorithm_gives_the_sensors_their_own_faster_rate(algo):
    run = RunConfig.from_mapping(OmegaConf.to_container(composed(f"algo={algo}"), resolve=True))
    assert (run.algo.updater.actor_lr, run.algo.updater.sensor_actor_lr) == (1e-4, 3e-4)


def test_fig4b_sweeps_every_learning_rate_together():
    cfg = composed("+experiment=fig4b", "algo.updater.actor_lr=0.005")
    run = RunConfig.from_mapping(OmegaConf.to_container(cfg, resolve=True))
    u = run.algo.updater
    assert (u.actor_lr, u.critic_lr, u.sensor_actor_lr) == (0.005, 0.005, 0.005)
