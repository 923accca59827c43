"""A diverged run stops loudly, its NaN policy is refused, and a finished run keeps megabytes.

The divergence is made by hand: Adam's first step moves every weight by about its
learning rate (``m_hat / sqrt(v_hat)`` is +-1 on the first step), so ``critic_lr=1e30``
puts critic weights near 1e30 after the first update, and the next update's loss (a
product of two such layers, 1e60 > float32's 3.4e38) is not finite. With warm-up until
iteration 2 (20 frames at 10 a iteration) and 2 updates an iteration, the first update
is in iteration 2 and so is the first non-finite loss.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from itdt_rl.evaluate import evaluate
from itdt_rl.export import export_policy
from itdt_rl.train import train
from itdt_rl.training.checkpoint import (
    CheckpointError,
    checkpoint_path,
    load_checkpoint,
)
from itdt_rl.training.divergence import DivergenceError
from itdt_rl.training.logs import read_scalars
from itdt_rl.training.policy_file import load_policy

#: 4 iterations of 10 frames (2 envs, T=5); updates from iteration 2 on; a checkpoint each.
TINY = {
    "seed": 1,
    "env": {"num_uavs": 2, "num_sensors": 3, "episode_length": 5},
    "model": {"actor_cells": [8], "sensor_actor_cells": [8], "critic_cells": [8]},
    "algo": {"name": "su_hatd3", "exploration": {"warmup_frames": 20}},
    "replay": {"capacity": 100, "batch_size": 8},
    "train": {"num_envs": 2, "total_frames": 40, "updates_per_iteration": 2, "eval_every": 1,
              "eval_episodes": 2, "checkpoint_every": 1, "threads": 1, "progress": False},
}
DIVERGING = {**TINY, "algo": {**TINY["algo"], "updater": {"critic_lr": 1e30}}}
EVAL = {"episodes": 2, "seed": 0, "plot_trajectories": False}
TINY_OVERRIDES = [
    "seed=1", "env.num_uavs=2", "env.num_sensors=3", "env.episode_length=5",
    "model.actor_cells=[8]", "model.sensor_actor_cells=[8]", "model.critic_cells=[8]",
    "replay.capacity=100", "replay.batch_size=8", "train.num_envs=2", "train.total_frames=40",
    "train.updates_per_iteration=2", "train.eval_every=1", "train.eval_episodes=2",
    "train.threads=1", "train.progress=false", "algo.exploration.warmup_frames=20",
]


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    run_dir = tmp_path_factory.mktemp("trained")
    train(TINY, run_dir=run_dir)
    return run_dir


# ----------------------------------------------------------------------------- divergence
def test_diverged_run_stops_at_that_iteration_and_keeps_the_last_finite_checkpoint(tmp_path):
    with pytest.raises(DivergenceError, match=r"^iteration 2: loss_critic is (nan|inf) "
                       r"\(algo.updater.critic_lr=1e\+30 may be too high\)$") as info:
        train(DIVERGING, run_dir=tmp_path)
    assert load_checkpoint(tmp_path)["iteration"] == 1  # iteration 2 wrote none
    steps, values = read_scalars(tmp_path)["loss_critic"]
    assert steps == [2] and not math.isfinite(values[0])  # the row that shows it is logged
    assert read_scalars(tmp_path)["return"][0] == [1, 2]  # and nothing after it
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "diverged" and summary["error"] == str(info.value)
    assert summary["iterations"] == 2
    policy, _ = load_policy(tmp_path)  # the last finite checkpoint is whole
    assert all(torch.isfinite(p).all() for p in policy.parameters())
    # it is resumable (the replay is kept: the run did not finish), and diverges again
    with pytest.raises(DivergenceError, match="^iteration 2: loss_critic"):
        train({"resume": str(tmp_path)})


def test_finished_run_says_so_in_its_summary(trained):
    assert json.loads((trained / "summary.json").read_text())["status"] == "finished"


# ----------------------------------------------------------------------------- NaN policies
def _poison(state: dict) -> str:
    first = next(k for k, v in state["policy"].items() if v.is_floating_point())
    state["policy"][first] = torch.full_like(state["policy"][first], math.nan)
    return first


def test_export_and_evaluate_refuse_a_policy_with_nan_weights(trained, tmp_path):
    run_dir = Path(shutil.copytree(trained, tmp_path / "run"))
    path = checkpoint_path(run_dir)
    state = torch.load(path, weights_only=True)
    key = _poison(state)
    torch.save(state, path)
    match = f"'{path}': its policy weights are not finite .*first in '{key}'"
    with pytest.raises(CheckpointError, match=match):
        export_policy(run_dir, tmp_path / "policy.pt")
    with pytest.raises(CheckpointError, match=match):
        evaluate(str(run_dir), out_dir=tmp_path / "eval", **EVAL)
    assert not (tmp_path / "policy.pt").exists() and not (tmp_path / "eval").exists()


def test_evaluate_refuses_a_policy_file_with_nan_weights(trained, tmp_path):
    file = export_policy(trained, tmp_path / "policy.pt")
    state = torch.load(file, weights_only=True)
    key = _poison(state)
    torch.save(state, file)
    with pytest.raises(CheckpointError, match=f"'{file}': its policy weights are not finite .*'{key}'"):
        evaluate(str(file), out_dir=tmp_path / "eval", **EVAL)


# ----------------------------------------------------------------------------- replay files
def test_finished_run_keeps_no_replay_and_cannot_be_resumed(trained):
    assert sorted(p.name for p in (trained / "checkpoints").iterdir()) == ["last.pt"]
    assert load_checkpoint(trained)["replay"] is None
    with pytest.raises(CheckpointError, match=r"cannot be resumed: the run finished at iteration 4 "
                       r"and its replay buffer was removed \(train.keep_replay=false\)"):
        train({"resume": str(trained)})


def test_interrupted_run_keeps_one_replay_file_and_keep_replay_keeps_it(tmp_path):
    cfg = {**TINY, "train": {**TINY["train"], "keep_replay": True}}
    train(cfg, run_dir=tmp_path)
    names = sorted(p.name for p in (tmp_path / "checkpoints").iterdir())
    assert names == ["last.pt", "replay-00000004.pt"]  # the older ones are removed
    assert load_checkpoint(tmp_path)["replay"] == "replay-00000004.pt"
    assert train({"resume": str(tmp_path)})["iterations"] == 4  # resumable: nothing left to do


def test_missing_replay_file_is_a_clear_error(tmp_path):
    cfg = {**TINY, "train": {**TINY["train"], "keep_replay": True}}
    train(cfg, run_dir=tmp_path)
    (tmp_path / "checkpoints" / "replay-00000004.pt").unlink()
    with pytest.raises(CheckpointError, match="names the replay file .*replay-00000004.pt', which is missing"):
        train({"resume": str(tmp_path)})


# ----------------------------------------------------------------------------- command line
def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "itdt_rl.train", *args, *TINY_OVERRIDES],  # noqa: PLW1510
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_sweep_with_one_diverging_job_finishes_the_others_and_fails(tmp_path):
    result = _run(["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
                   "algo.updater.critic_lr=1e-3,1e30", "hydra.sweep.dir=sweep",
                   "hydra.sweep.subdir=${hydra.job.num}"], tmp_path)
    assert result.returncode != 0
    assert "Error executing job with overrides: ['algo.updater.critic_lr=1e+30'" in result.stderr
    assert "iteration 2: loss_critic is" in result.stderr
    good, bad = (json.loads((tmp_path / "sweep" / d / "summary.json").read_text()) for d in "01")
    assert good["status"] == "finished" and good["iterations"] == 4
    assert bad["status"] == "diverged" and bad["iterations"] == 2
    # every failed job names its overrides, on stderr and in the sweep's failed_jobs.txt
    line = "job 1 failed, overrides ['algo.updater.critic_lr=1e+30'"
    assert line in result.stderr
    assert (tmp_path / "sweep" / "failed_jobs.txt").read_text().startswith(line)
