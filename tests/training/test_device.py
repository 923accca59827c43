"""train.device: checked when the config is read; the networks, the replay storage and the
updates live there, the environments on the CPU; checkpoints load on a CPU machine.

Written and run on a CPU-only machine: the CUDA test is skipped there and runs where
``torch.cuda.is_available()``."""
from __future__ import annotations

import json
import math
import re

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, ReplayBuffer

from itdt_rl import replay
from itdt_rl.envs import ITDTConfig
from itdt_rl.evaluate import evaluate
from itdt_rl.train import train
from itdt_rl.training import checkpoint as ckpt
from itdt_rl.training import policy_file
from itdt_rl.training.config import RunConfig
from itdt_rl.training.trainer import Trainer

#: 2 iterations of 10 frames, 3 updates in each (the RESUME pattern of
#: tests/algorithms/test_training.py, smaller).
TINY = {
    "seed": 3,
    "env": {"num_uavs": 2, "num_sensors": 3, "episode_length": 5},
    "model": {"actor_cells": [8], "sensor_actor_cells": [8], "critic_cells": [8]},
    "algo": {"name": "su_hatd3", "exploration": {"warmup_frames": 10, "annealing_frames": 50}},
    "replay": {"capacity": 25, "batch_size": 8},
    "train": {"num_envs": 2, "total_frames": 20, "updates_per_iteration": 3, "eval_every": 1,
              "eval_episodes": 2, "checkpoint_every": 1, "threads": 1, "progress": False},
}
CUDA = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")


def tiny(**train_values) -> dict:
    return {**TINY, "train": {**TINY["train"], **train_values}}


# ----------------------------------------------------------------------------- checked
@pytest.mark.parametrize("device", ["gpu", "cuda:x", "", "CPU", "meta", 0])
def test_a_bad_device_is_a_config_error(device):
    with pytest.raises(ValueError, match=rf"^train\.device .*, got {re.escape(repr(device))}$"):
        RunConfig.from_mapping(tiny(device=device))


@pytest.mark.parametrize("device", ["cuda", "cuda:1"])
def test_a_cuda_device_without_cuda_is_refused_before_any_work(device, tmp_path, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    message = f"train.device='{device}' but torch.cuda.is_available() is False"
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        RunConfig.from_mapping(tiny(device=device))
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        train(tiny(device=device), run_dir=tmp_path / "run")
    assert not (tmp_path / "run").exists()  # refused when read, before the run directory


def test_the_default_device_is_the_cpu():
    assert RunConfig.from_mapping({}).train.device == "cpu"


# ----------------------------------------------------------------------------- placed
def test_device_cpu_trains_exactly_like_the_default(tmp_path):
    default = train(TINY, run_dir=tmp_path / "default")
    cpu = train(tiny(device="cpu"), run_dir=tmp_path / "cpu")
    default.pop("wall_seconds"), cpu.pop("wall_seconds")
    assert cpu == default
    assert cpu["updates"] == 6  # the updates ran, so the equality means something
    a, b = (ckpt.load_checkpoint(tmp_path / name)["policy"] for name in ("default", "cpu"))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("device", ["cpu", pytest.param("cuda", marks=CUDA)])
def test_networks_replay_and_updates_live_on_the_device(device, tmp_path):
    trainer = Trainer(RunConfig.from_mapping(tiny(device=device)), tmp_path)
    trainer.train()
    loss = trainer.algo.loss
    groups = {
        "policy": TensorDict.from_module(trainer.algo.policy),
        "critics": loss.qvalue_network_params,
        "target actors": loss.target_actor_network_params,
        "target critics": loss.target_qvalue_network_params,
        "replay storage": trainer.replay.storage._storage,
        "replay sample": trainer.replay.sample(),
        "exploration": TensorDict.from_module(trainer.algo.exploration),
    }
    for name, tensors in groups.items():
        devices = {t.device.type for t in tensors.values(True, True)}
        assert devices == {device}, (name, devices)
    assert trainer.replay.storage.device.type == device
    assert trainer.env.device.type == "cpu"  # the environments stay on the CPU
    optimizer = trainer.algo.updater.critic_optimizer
    moments = [v for s in optimizer.state.values() for k, v in s.items() if k != "step"]
    assert moments and {m.device.type for m in moments} == {device}  # the updates ran there


# ----------------------------------------------------------------------------- checkpoints
def _tensors(obj):
    if isinstance(obj, torch.Tensor):
        yield obj
    elif isinstance(obj, dict):
        for value in obj.values():
            yield from _tensors(value)
    elif isinstance(obj, (list, tuple)):
        for value in obj:
            yield from _tensors(value)


class Interrupted(Exception):
    pass


def test_a_checkpoint_from_before_the_option_resumes(tmp_path, monkeypatch):
    """A run whose config and checkpoint have no train.device (older runs) resumes; where
    a run trains is not part of the config that a resume compares."""
    run_dir = tmp_path / "run"
    update = Trainer._update

    def crash(self):
        if self.state.iteration == 2:
            raise Interrupted
        return update(self)

    monkeypatch.setattr(Trainer, "_update", crash)
    with pytest.raises(Interrupted):
        train(tiny(total_frames=30), run_dir=run_dir)
    monkeypatch.undo()
    state = ckpt.load_checkpoint(run_dir)
    assert state["iteration"] == 1
    del state["config"]["train"]["device"]
    ckpt.save_atomic(state, ckpt.checkpoint_path(run_dir))
    config = run_dir / "config.yaml"
    config.write_text(config.read_text().replace("  device: cpu\n", ""))
    assert "device" not in config.read_text()
    assert train({"resume": str(run_dir)})["iterations"] == 3
    assert ckpt.load_checkpoint(run_dir)["config"]["train"]["device"] == "cpu"


def test_a_replay_factory_must_store_on_the_device(monkeypatch):
    def meta_replay(env_config):
        return ReplayBuffer(storage=LazyTensorStorage(10, device="meta"), batch_size=2)

    # a module-level name of itdt_rl.replay, as a _target_ is (hydra-zen reads its path)
    meta_replay.__module__, meta_replay.__qualname__ = "itdt_rl.replay", "meta_replay"
    monkeypatch.setattr(replay, "meta_replay", meta_replay, raising=False)
    config = replay.replay_config({"_target_": "itdt_rl.replay.meta_replay"})
    with pytest.raises(ValueError, match="itdt_rl.replay.meta_replay stores on 'meta' but "
                                         "train.device is 'cpu'"):
        replay.build_replay(config, ITDTConfig(), device="cpu")


@CUDA
def test_a_run_trained_on_cuda_evaluates_on_the_cpu(tmp_path, monkeypatch):
    run_dir = tmp_path / "run"
    summary = train(tiny(device="cuda"), run_dir=run_dir)
    assert summary["updates"] == 6
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)  # as on a CPU machine
    # the file holds CPU tensors only: a plain torch.load, without map_location, reads it
    state = torch.load(ckpt.checkpoint_path(run_dir), weights_only=True)
    assert {t.device.type for t in _tensors(state)} == {"cpu"}
    policy, _ = policy_file.load_policy(run_dir)
    assert {p.device.type for p in policy.parameters()} == {"cpu"}
    scored = evaluate(str(run_dir), episodes=2, seed=12345, out_dir=tmp_path / "scored",
                      plot_trajectories=False)
    written = json.loads((tmp_path / "scored" / "summary.json").read_text())
    assert written["return_mean"] == scored["return_mean"]
    assert math.isfinite(scored["return_mean"])
