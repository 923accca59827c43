"""The env group that Hydra composes: ``env/itdt`` is ITDTConfig's defaults (registered by
itdt_rl.registry, no yaml repeats them), and overrides or an env yaml of one's own
change what they name."""
from __future__ import annotations

from dataclasses import fields
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from itdt_rl.envs import ITDTConfig

CONF = Path(__file__).resolve().parents[2] / "itdt_rl" / "conf"


def _env(*overrides: str) -> dict:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return OmegaConf.to_container(compose("config", overrides=list(overrides)).env)


def test_the_env_group_lists_every_field_at_its_default():
    env = _env()
    assert list(env) == [f.name for f in fields(ITDTConfig)]
    assert ITDTConfig.from_mapping(env) == ITDTConfig()
    # a few of the spec's values (docs/model.md), written out here
    assert (env["num_uavs"], env["num_sensors"], env["episode_length"]) == (5, 40, 50)
    assert env["uav_speed"] == [70.0, 150.0] and env["channel_gain_db"] == -50.0


def test_hydra_style_overrides_switch_the_options():
    cfg = ITDTConfig.from_mapping(_env("env.allocation=normalized", "env.delay=per_task",
                                       "env.channel_gain_db=1", "env.uav_speed=[50,60]"))
    assert (cfg.allocation, cfg.delay, cfg.channel_gain_db, cfg.uav_speed) == (
        "normalized", "per_task", 1.0, (50.0, 60.0))


def test_an_env_yaml_of_ones_own_starts_from_the_defaults(tmp_path):
    """docs/model.md: ``defaults: [itdt, _self_]`` then what it changes."""
    (tmp_path / "env").mkdir()
    (tmp_path / "env" / "itdt_paper.yaml").write_text(
        "defaults:\n  - itdt\n  - _self_\nchannel_gain_db: 1.0\nallocation: normalized\n")
    env = _env("env=itdt_paper", f"hydra.searchpath=[file://{tmp_path}]")
    assert (env["channel_gain_db"], env["allocation"]) == (1.0, "normalized")
    assert {k: v for k, v in env.items() if k not in ("channel_gain_db", "allocation")} == {
        k: v for k, v in ITDTConfig().to_dict().items() if k not in ("channel_gain_db", "allocation")}
