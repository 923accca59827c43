"""Training end to end: it learns (past greedy on a small scenario), an interrupted run
resumes exactly, multirun sweeps."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch
from tensordict import TensorDictBase

from itdt_rl.baselines import GreedyPolicy
from itdt_rl.metrics import evaluate_policy
from itdt_rl.train import train
from itdt_rl.training.checkpoint import checkpoint_path, load_checkpoint, load_replay
from itdt_rl.training.config import RunConfig
from itdt_rl.training.logs import read_scalars, scalar_dir
from itdt_rl.training.trainer import Trainer

from .conftest import TINY_OVERRIDES

#: A small problem that SU-HATD3 learns in a few seconds: N=2 UAVs, R=6 sensors, T=10.
#: 30 iterations of 10 episodes (3,000 frames), 25 updates each after 200 warm-up frames.
LEARN = {
    "seed": 0,
    "env": {"num_uavs": 2, "num_sensors": 6, "episode_length": 10},
    "model": {"actor_cells": [32, 32], "sensor_actor_cells": [32, 32], "critic_cells": [64, 64]},
    "algo": {
        "name": "su_hatd3",
        "objective": {"gamma": 0.5, "reward_scale": 0.01},
        "updater": {"actor_lr": 5e-4, "critic_lr": 3e-3, "policy_delay": 1,
                    "sensor_actor_lr": None},
        "exploration": {"warmup_frames": 200, "annealing_frames": 2000, "sigma_init": 0.3,
                        "sigma_end": 0.05},
    },
    "replay": {"capacity": 100_000, "batch_size": 64},
    "train": {"num_envs": 10, "total_frames": 3000, "updates_per_iteration": 25,
              "eval_every": 1000, "eval_episodes": 16, "checkpoint_every": 1000, "threads": 1,
              "progress": False, "eval_seed": 12345, "deliver": "last"},  # evaluated once, at the end
}


def test_short_run_beats_greedy_and_the_untrained_policy(tmp_path):
    run = RunConfig.from_mapping(LEARN)
    trainer = Trainer(run, tmp_path)
    t = run.train
    untrained, _ = evaluate_policy(trainer.algo.policy, run.env, episodes=t.eval_episodes,
                                   seed=t.eval_seed)
    greedy, _ = evaluate_policy(GreedyPolicy(run.env), run.env, episodes=t.eval_episodes,
                                seed=t.eval_seed)
    summary = trainer.train()
    trained = summary["eval_return"]
    # On these 16 episodes greedy (nearest UAV, bang-bang steps, fly to the centroid)
    # scores about 2,980 and the untrained policy about 1,080; balancing 6 sensors over
    # 2 UAVs at full fidelity would score about 3,500.
    print(f"untrained {untrained['return']:.1f}, greedy {greedy['return']:.1f}, "
          f"trained {trained:.1f}")
    assert summary["frames"] == 3000 and summary["updates"] == 29 * 25  # from iteration 2
    assert trained > greedy["return"]
    assert trained > untrained["return"] + 1000.0
    assert summary["eval_fidelity"] > untrained["fidelity"] + 20.0


# ----------------------------------------------------------------------------- resume
class Interrupted(Exception):
    pass


def interrupted_run(monkeypatch, config, run_dir, iteration: int = 6) -> None:
    """Trains ``config`` into ``run_dir`` and kills it during the updates of ``iteration``
    (its last checkpoint is the one before, and it has written that iteration's rows)."""
    update = Trainer._update

    def crash(self):
        if self.state.iteration == iteration:
            raise Interrupted(f"killed during the updates of iteration {iteration}")
        return update(self)

    monkeypatch.setattr(Trainer, "_update", crash)
    with pytest.raises(Interrupted):
        train(config, run_dir=run_dir)
    monkeypatch.undo()


RESUME = {
    "seed": 3,
    "env": {"num_uavs": 2, "num_sensors": 3, "episode_length": 5},
    "model": {"actor_cells": [8], "sensor_actor_cells": [8], "critic_cells": [8]},
    "algo": {"name": "su_hatd3", "updater": {"shuffle": True, "unit": "agent"},
             "exploration": {"warmup_frames": 10, "annealing_frames": 50}},
    "replay": {"capacity": 25, "batch_size": 8},  # wraps around before the interruption
    "train": {"num_envs": 2, "total_frames": 60, "updates_per_iteration": 3, "eval_every": 1,
              "eval_episodes": 2, "checkpoint_every": 2, "threads": 1, "progress": False,
              "keep_replay": True},  # so that the final buffers can be compared
}  # 6 iterations of 10 frames; checkpoints at 2, 4 and 6; shuffled per-agent units


def assert_same(a, b, where="checkpoint"):
    """Exact equality of nested checkpoint contents."""
    if isinstance(a, TensorDictBase):
        assert set(a.keys(True, True)) == set(b.keys(True, True)), where
        for key in a.keys(True, True):
            assert torch.equal(a[key], b[key]), f"{where}.{key}"
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b), where
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, b), where
    elif isinstance(a, dict):
        assert set(a) == set(b), where
        for key in a:
            assert_same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{i}]")
    else:
        assert a == b, where


def test_interrupted_and_resumed_run_writes_the_same_rows(tmp_path, monkeypatch):
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    summary = train(RESUME, run_dir=whole)
    assert summary["iterations"] == 6

    # The same config, killed in the middle of iteration 6: its last checkpoint is the
    # one of iteration 4, and iteration 5 has already written its CSV rows.
    interrupted_run(monkeypatch, RESUME, parts)
    assert load_checkpoint(parts)["iteration"] == 4
    assert read_scalars(parts)["return"][0] == [1, 2, 3, 4, 5]  # rows past the checkpoint
    resumed = train({"resume": str(parts)})
    assert resumed["iterations"] == 6

    files = sorted(p.relative_to(scalar_dir(whole)) for p in scalar_dir(whole).glob("**/*.csv"))
    assert files == sorted(p.relative_to(scalar_dir(parts))
                           for p in scalar_dir(parts).glob("**/*.csv"))
    assert len(files) > 10
    for name in files:
        a = (scalar_dir(whole) / name).read_bytes()
        b = (scalar_dir(parts) / name).read_bytes()
        if name.stem == "frames_per_s":  # wall clock: only the steps must agree
            steps = [[row.split(b",")[0] for row in x.splitlines()] for x in (a, b)]
            assert steps[0] == steps[1] == [str(i).encode() for i in range(1, 7)]
        else:
            assert a == b, name
    # the final checkpoints hold the same parameters, optimizer states, buffer and RNGs
    final_whole, final_parts = load_checkpoint(whole), load_checkpoint(parts)
    for state, run_dir in ((final_whole, whole), (final_parts, parts)):
        state.pop("elapsed")
        state["replay"] = load_replay(state, checkpoint_path(run_dir))  # train.keep_replay
    assert_same(final_whole, final_parts)
    summary.pop("wall_seconds"), resumed.pop("wall_seconds")
    assert summary == resumed


def test_resume_refuses_a_changed_config(tmp_path):
    cfg = {**RESUME, "train": {**RESUME["train"], "total_frames": 20}}
    train(cfg, run_dir=tmp_path)
    (tmp_path / "config.yaml").write_text(
        (tmp_path / "config.yaml").read_text().replace("actor_lr: 0.0001", "actor_lr: 0.001"))
    with pytest.raises(ValueError, match="differs from the checkpoint"):
        train({"resume": str(tmp_path)})
    with pytest.raises(FileExistsError, match="already holds a run"):
        train(cfg, run_dir=tmp_path)


# ----------------------------------------------------------------------------- multirun
def test_multirun_sweep_writes_one_job_directory_each(tmp_path):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HYDRA_FULL_ERROR": "1"}
    result = subprocess.run(  # noqa: PLW1510 (the return code is checked below)
        [sys.executable, "-m", "itdt_rl.train", "-m", "algo=su_hatd3,matd3", "seed=0,1",
         *TINY_OVERRIDES],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    summaries = sorted((tmp_path / "multirun").glob("*/*/*/summary.json"))
    assert len(summaries) == 4, [str(p) for p in summaries]
    seen = set()
    for path in summaries:
        summary = json.loads(path.read_text())
        job = path.parent.name  # ${hydra.job.num}_${algo.name}_seed${seed}
        assert job.endswith(f"_{summary['algo']}_seed{summary['seed']}"), job
        assert summary["iterations"] == 2
        assert (path.parent / "checkpoints" / "last.pt").is_file()
        seen.add((summary["algo"], summary["seed"]))
    assert seen == {(a, s) for a in ("su_hatd3", "matd3") for s in (0, 1)}
