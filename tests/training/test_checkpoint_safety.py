"""Checkpoints that are safe to share: loading runs no code, bad files are refused with
errors that name them, a failed load changes nothing, and resume stays exact."""
from __future__ import annotations

import os
import pathlib
import random
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import torch
import yaml

from itdt_rl.evaluate import evaluate
from itdt_rl.export import export_policy, main
from itdt_rl.train import train
from itdt_rl.training.checkpoint import (
    POLICY_FORMAT,
    CheckpointError,
    checkpoint_path,
    load_checkpoint,
    load_replay,
)
from itdt_rl.training.logs import scalar_dir
from itdt_rl.training.policy_file import load_policy

#: 4 iterations of 10 frames (2 envs, T=5), with updates, so the policy is trained.
TINY = {
    "seed": 5,
    "env": {"num_uavs": 2, "num_sensors": 3, "episode_length": 5},
    "model": {"actor_cells": [8], "sensor_actor_cells": [8], "critic_cells": [8]},
    "algo": {"name": "su_hatd3", "exploration": {"warmup_frames": 10}},
    "replay": {"capacity": 100, "batch_size": 8},
    "train": {"num_envs": 2, "total_frames": 40, "updates_per_iteration": 2, "eval_every": 1,
              "eval_episodes": 2, "checkpoint_every": 2, "threads": 1, "progress": False},
}
EVAL = {"episodes": 2, "seed": 0, "plot_trajectories": False}


class Payload:
    """A pickled callable: unpickling it calls ``func(*args)``."""

    def __init__(self, func, *args):
        self.func, self.args = func, args

    def __reduce__(self):
        return self.func, self.args


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    run_dir = tmp_path_factory.mktemp("trained")
    train(TINY, run_dir=run_dir)
    return run_dir


@pytest.fixture(scope="module")
def resumable(tmp_path_factory) -> Path:
    """The run of ``trained``, with its replay kept (``train.keep_replay``)."""
    run_dir = tmp_path_factory.mktemp("resumable")
    train({**TINY, "train": {**TINY["train"], "keep_replay": True}}, run_dir=run_dir)
    return run_dir


@pytest.fixture
def run_dir(trained, tmp_path) -> Path:
    """A fresh copy of the trained run (files and mtimes kept)."""
    return Path(shutil.copytree(trained, tmp_path / "run"))


def snapshot(root: Path) -> dict[str, tuple[bytes, int]]:
    return {str(p.relative_to(root)): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(root.rglob("*")) if p.is_file()}


def refused_everywhere(run_dir: Path, tmp_path: Path, match: str) -> None:
    """Every loader refuses the run's checkpoint with ``match`` and its path, writing nothing."""
    before = snapshot(run_dir)
    path = str(checkpoint_path(run_dir))
    for load in (load_checkpoint, load_policy):
        with pytest.raises(CheckpointError, match=match) as info:
            load(run_dir)
        assert path in str(info.value)
    with pytest.raises(ValueError, match=match):
        evaluate(str(run_dir), out_dir=tmp_path / "eval", **EVAL)
    with pytest.raises(ValueError, match=match):
        train({"resume": str(run_dir)})
    with pytest.raises(ValueError, match=match):
        export_policy(run_dir, tmp_path / "policy.pt")
    assert not (tmp_path / "eval").exists() and not (tmp_path / "policy.pt").exists()
    assert snapshot(run_dir) == before


# ----------------------------------------------------------------------------- no code runs
def leaf_types(obj) -> set[type]:
    """The types of everything but the dicts, lists and tuples of a nested value."""
    if isinstance(obj, dict):
        return {type(k) for k in obj} | set().union(*map(leaf_types, obj.values()))
    if isinstance(obj, (list, tuple)):
        return set().union(*map(leaf_types, obj))
    return {type(obj)}


def test_checkpoint_holds_only_tensors_and_plain_data(trained, tmp_path):
    state = torch.load(checkpoint_path(trained), weights_only=True)  # no allow-listed globals
    assert state["format"] == "itdt_rl-checkpoint" and state["iteration"] == 4
    assert leaf_types(state) <= {torch.Tensor, torch.nn.Parameter, int, float, str, bool, type(None)}
    export_policy(trained, tmp_path / "policy.pt")
    assert leaf_types(torch.load(tmp_path / "policy.pt", weights_only=True)) <= {
        torch.Tensor, int, float, str, bool, type(None)}


@pytest.mark.parametrize("kind", ["path_touch", "os_system"])
def test_malicious_checkpoint_is_refused_and_its_payload_never_runs(run_dir, tmp_path, kind):
    pwned = tmp_path / "PWNED"
    payload = (Payload(pathlib.Path.touch, pwned) if kind == "path_touch"
               else Payload(os.system, f"touch {pwned}"))
    state = torch.load(checkpoint_path(run_dir), weights_only=True)
    state["rng"]["python"] = payload  # deep inside an otherwise valid checkpoint
    torch.save(state, checkpoint_path(run_dir))
    refused_everywhere(run_dir, tmp_path, "pickled object .*refused without running it")
    assert not pwned.exists()


def test_truncated_checkpoint_is_refused(run_dir, tmp_path):
    path = checkpoint_path(run_dir)
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    refused_everywhere(run_dir, tmp_path, "truncated or corrupted")


@pytest.mark.parametrize("content, match", [
    (random.Random(0).randbytes(2000), "not a torch file"),
    (b"t" * 2000, "not a torch file"),  # a valid pickle opcode first: no UnpicklingError
    (b"PK\x03\x04" + bytes(2000), "truncated or corrupted"),
    (b"", "the file is empty"),
    ({"foo": 1}, r"not an itdt_rl training checkpoint.*: its format is None .*\['foo'\]"),
    (torch.ones(3), "holds a Tensor, not a dict"),
    ({"format": "itdt_rl-checkpoint", "version": 99}, "version 99"),
    ({"format": "itdt_rl-checkpoint", "version": 1, "policy": {}}, "incomplete .* lacks"),
], ids=["random_bytes", "text", "broken_zip", "empty", "foreign_dict", "tensor", "newer_version", "incomplete"])
def test_foreign_checkpoint_is_refused(run_dir, tmp_path, content, match):
    path = checkpoint_path(run_dir)
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        torch.save(content, path)
    refused_everywhere(run_dir, tmp_path, match)


@pytest.mark.parametrize("layout", ["replay_file", "single_file"])
def test_checkpoint_that_does_not_restore_fails_before_writing(resumable, tmp_path, layout):
    run_dir = Path(shutil.copytree(resumable, tmp_path / "run"))
    path = checkpoint_path(run_dir)
    state = torch.load(path, weights_only=True)
    replay = load_replay(state, path)
    replay["len"] = 7  # the data holds 40 transitions
    if layout == "single_file":  # a checkpoint of itdt_rl before the replay had its own file
        (path.parent / state["replay"]).unlink()
        state["replay"] = replay
    else:
        file = path.parent / state["replay"]
        torch.save({**torch.load(file, weights_only=True), "replay": replay}, file)
    torch.save(state, path)
    before = snapshot(run_dir)
    with pytest.raises(CheckpointError, match="replay state does not restore: .*not tensors of 7 transitions") as info:
        train({"resume": str(run_dir)})
    assert str(path) in str(info.value)
    assert snapshot(run_dir) == before


# ----------------------------------------------------------------------------- policy files
def test_exported_policy_scores_like_its_run_directory(trained, tmp_path):
    file = export_policy(trained, tmp_path / "policy.pt")
    state = torch.load(file, weights_only=True)
    assert state["format"] == POLICY_FORMAT and set(state) == {
        "format", "version", "env", "model", "policy", "source"}
    assert file.stat().st_size < checkpoint_path(trained).stat().st_size / 3
    from_run = evaluate(str(trained), out_dir=tmp_path / "a", **EVAL)
    from_file = evaluate(str(file), out_dir=tmp_path / "b", **EVAL)
    assert from_file["return_mean"] == from_run["return_mean"]
    assert (tmp_path / "a/episodes.csv").read_bytes() == (tmp_path / "b/episodes.csv").read_bytes()


def test_policy_file_whose_config_does_not_match_its_weights_is_refused(trained, tmp_path):
    file = export_policy(trained, tmp_path / "policy.pt")
    good = torch.load(file, weights_only=True)
    bad_model = {**good, "model": {**good["model"], "actor_cells": [16]}}
    first = next(iter(good["policy"]))
    bad_shape = {**good, "policy": {**good["policy"], first: torch.ones(1, 1)}}
    bad_key = {**good, "policy": {"extra": torch.ones(1), **good["policy"]}}
    for state in (bad_model, bad_shape, bad_key):
        torch.save(state, file)
        before = snapshot(tmp_path)
        with pytest.raises(CheckpointError, match="weights do not match its model config") as info:
            load_policy(file)
        assert str(file) in str(info.value)
        with pytest.raises(ValueError, match="weights do not match"):
            evaluate(str(file), out_dir=tmp_path / "eval", **EVAL)
        assert snapshot(tmp_path) == before


def test_export_command_line(trained, tmp_path, capsys):
    file = tmp_path / "policy.pt"
    assert main([str(trained), str(file)]) == 0
    assert load_policy(file)[1].num_sensors == 3
    with pytest.raises(SystemExit):
        main([str(trained), str(file)])  # exists
    assert "exists; pass overwrite=True (--force)" in capsys.readouterr().err
    assert main([str(trained), str(file), "--force"]) == 0
    with pytest.raises(SystemExit):
        main([str(tmp_path / "nothing"), str(tmp_path / "other.pt")])
    assert "no checkpoint at" in capsys.readouterr().err
    assert not (tmp_path / "other.pt").exists()


# ----------------------------------------------------------------------------- SIGKILL
#: Runs the training app as ``python -m itdt_rl.train`` would, but holds it in iteration 6
#: (after the checkpoint of iteration 4 and the CSV rows of iteration 5), so that the
#: SIGKILL lands at a known point: rows past the checkpoint, which resume must truncate.
HOLD_IN_ITERATION_6 = textwrap.dedent("""
    import os, runpy, time
    from pathlib import Path
    from itdt_rl.training.trainer import Trainer
    update = Trainer._update
    def held(self):
        if self.state.iteration == 6:
            Path(os.environ["ITDT_HELD"]).touch()
            time.sleep(300)
        return update(self)
    Trainer._update = held
    runpy.run_module("itdt_rl.train", run_name="__main__", alter_sys=True)
""")
KILL_OVERRIDES = [
    "seed=2", "env.num_uavs=2", "env.num_sensors=3", "env.episode_length=5",
    "model.actor_cells=[8]", "model.sensor_actor_cells=[8]", "model.critic_cells=[8]",
    "replay.capacity=30", "replay.batch_size=8", "train.num_envs=2", "train.total_frames=80",
    "train.updates_per_iteration=2", "train.eval_every=1", "train.eval_episodes=2",
    "train.checkpoint_every=2", "train.threads=1", "train.progress=false",
    "algo.exploration.warmup_frames=10",
]


def test_sigkill_then_resume_gives_the_csvs_of_an_uninterrupted_run(tmp_path):
    parts, whole, held = tmp_path / "parts", tmp_path / "whole", tmp_path / "held"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "ITDT_HELD": str(held)}
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLD_IN_ITERATION_6, *KILL_OVERRIDES, f"hydra.run.dir={parts}"],
        cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 240
        while not held.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert held.exists(), proc.stderr.read().decode()[-3000:] if proc.poll() is not None else "timeout"
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert load_checkpoint(parts)["iteration"] == 4
    assert not (parts / "summary.json").exists()
    resumed = train({"resume": str(parts)})
    config = yaml.safe_load((parts / "config.yaml").read_text())
    summary = train(config, run_dir=whole)
    assert resumed["iterations"] == summary["iterations"] == 8

    files = sorted(p.relative_to(scalar_dir(whole)) for p in scalar_dir(whole).glob("**/*.csv"))
    assert len(files) > 10
    assert files == sorted(p.relative_to(scalar_dir(parts)) for p in scalar_dir(parts).glob("**/*.csv"))
    for name in files:
        a, b = (scalar_dir(d) / name for d in (whole, parts))
        if name.stem == "frames_per_s":  # wall clock: only the steps must agree
            steps = [[row.split(",")[0] for row in f.read_text().splitlines()] for f in (a, b)]
            assert steps[0] == steps[1] == [str(i) for i in range(1, 9)]
        else:
            assert a.read_bytes() == b.read_bytes(), name
    summary.pop("wall_seconds"), resumed.pop("wall_seconds")
    assert summary == resumed
