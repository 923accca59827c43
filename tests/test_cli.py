"""The command lines speak the user's unit: evaluate's report, --help, and bad values
refused with their message alone (the traceback on HYDRA_FULL_ERROR=1)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

TINY = ["env.num_uavs=2", "env.num_sensors=3", "env.episode_length=3"]


def run(module: str, *args: str, cwd: Path, **env: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "0", **env}
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300, check=False)


def test_evaluate_prints_the_utility_per_slot_and_the_score_at_a_known_scale(tmp_path):
    """Greedy on the results page's 16 scoring episodes at N=5, R=40: its recorded +423.6
    per slot, scored (423.6 + 879.7) / (950.3 + 879.7) = 0.71 against those references."""
    done = run("itdt_rl.evaluate", "policy=greedy", "plot_trajectories=false", cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.splitlines()
    assert "greedy on 16 episodes (seed 12345), N=5 R=40:" in lines
    assert any(line.startswith("  utility per slot  +423.6 +- ") for line in lines)
    assert ("  score             0.71 (random -879.7, greedy +423.6, optimum +950.3 on these "
            "episodes)") in lines
    assert any(line.startswith("every number at full precision: ") for line in lines)


def test_evaluate_says_when_no_references_are_known(tmp_path):
    done = run("itdt_rl.evaluate", "policy=greedy", "episodes=2", "plot_trajectories=false",
               *TINY, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "  score             n/a: no references known for this scale on 2 episodes" in (
        done.stdout)
    assert "return 29" not in done.stdout + done.stderr  # no returns: the unit is per slot


def test_help_says_what_the_app_does_its_groups_and_the_keys_most_changed(tmp_path):
    train = run("itdt_rl.train", "--help", cwd=tmp_path).stdout
    assert "trains a multi-agent learner" in train
    assert ("algo: haddpg, happo, hasac, ippo, maddpg, mappo, masac, matd3, su_hatd3"
            in train)
    for key in ("algo=", "seed=", "env.num_uavs=", "train.max_minutes=", "train.init_from="):
        assert f"\n  {key}" in train, key
    evaluate = run("itdt_rl.evaluate", "--help", cwd=tmp_path).stdout
    assert "scores a policy" in evaluate and "env: itdt" in evaluate
    for key in ("policy=", "episodes=", "seed=", "env.num_sensors=", "time_limit="):
        assert f"\n  {key}" in evaluate, key


def test_a_bad_value_prints_its_message_without_a_traceback(tmp_path):
    done = run("itdt_rl.train", "env.num_uavs=0", cwd=tmp_path)
    assert done.returncode == 1
    assert "ValueError: num_uavs must be a positive integer, got 0" in done.stderr
    assert "env.num_uavs=0" in done.stderr and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) <= 4
    done = run("itdt_rl.evaluate", "episodes=0", cwd=tmp_path)
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert "episodes must be a positive integer, got 0" in done.stderr
    full = run("itdt_rl.evaluate", "episodes=0", cwd=tmp_path, HYDRA_FULL_ERROR="1")
    assert full.returncode != 0 and "Traceback" in full.stderr
    assert "episodes must be a positive integer, got 0" in full.stderr
