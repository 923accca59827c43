"""conf/env/itdt.yaml and ITDTConfig's defaults must not drift apart."""
from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from itdt_rl.envs import ITDTConfig

YAML = Path(__file__).resolve().parents[2] / "conf" / "env" / "itdt.yaml"


def test_yaml_lists_every_field_once():
    assert set(OmegaConf.load(YAML).keys()) == {f.name for f in fields(ITDTConfig)}


@pytest.mark.parametrize("name", [f.name for f in fields(ITDTConfig)])
def test_yaml_equals_the_dataclass_defaults(name):
    loaded = ITDTConfig.from_mapping(OmegaConf.load(YAML))
    assert getattr(loaded, name) == getattr(ITDTConfig(), name)
    assert type(getattr(loaded, name)) is type(getattr(ITDTConfig(), name))


def test_hydra_style_overrides_switch_the_options():
    base = OmegaConf.load(YAML)
    merged = OmegaConf.merge(base, OmegaConf.from_dotlist(
        ["allocation=normalized", "delay=per_task", "channel_gain_db=1", "uav_speed=[50,60]"]))
    cfg = ITDTConfig.from_mapping(merged)
    assert (cfg.allocation, cfg.delay, cfg.channel_gain_db, cfg.uav_speed) == (
        "normalized", "per_task", 1.0, (50.0, 60.0))
