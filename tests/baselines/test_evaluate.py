"""The evaluation app: files it writes, seeded episodes, checkpoints, clear errors."""
from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from itdt_rl.envs import ITDTConfig
from itdt_rl.evaluate import COLUMNS, evaluate

ROOT = Path(__file__).resolve().parents[2]
TINY = {"num_uavs": 2, "num_sensors": 3, "episode_length": 3}
PNG = b"\x89PNG\r\n\x1a\n"


def _run(module: str, *overrides: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "0"}
    return subprocess.run([sys.executable, "-m", module, *overrides], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300, check=False)


def _only(paths: list[Path]) -> Path:
    assert len(paths) == 1, paths
    return paths[0]


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory) -> Path:
    """The run directory of a tiny training run (N=2, R=3)."""
    cwd = tmp_path_factory.mktemp("train")
    result = _run("itdt_rl.train", "env.num_uavs=2", "env.num_sensors=3", "env.episode_length=5",
                  "train.num_envs=4", "train.total_frames=40", "train.updates_per_iteration=2",
                  "train.eval_episodes=2", "train.progress=false", "replay.batch_size=8",
                  "algo.exploration.warmup_frames=10", "model.actor_cells=[16]",
                  "model.critic_cells=[16]", cwd=cwd)
    assert result.returncode == 0, result.stderr[-3000:]
    return _only(list(cwd.glob("outputs/**/checkpoints/last.pt"))).parent.parent


def test_config_composes_to_the_env_defaults() -> None:
    with initialize_config_dir(str(ROOT / "itdt_rl" / "conf"), version_base="1.3"):
        cfg = compose("evaluate")
    assert ITDTConfig.from_mapping(cfg.env) == ITDTConfig()
    assert (cfg.policy, cfg.episodes, cfg.seed, cfg.plot_trajectories) == ("greedy", 16, 12345, True)


def test_cli_greedy_writes_csv_summary_and_png(tmp_path: Path) -> None:
    result = _run("itdt_rl.evaluate", "policy=greedy", "env.num_uavs=2", "env.num_sensors=4",
                  "env.episode_length=5", "episodes=2", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    run = _only(list(tmp_path.glob("outputs/evaluate/*/*")))
    rows = _rows(run / "episodes.csv")
    assert [r["episode"] for r in rows] == ["0", "1"] and list(rows[0]) == list(COLUMNS)
    summary = json.loads((run / "summary.json").read_text())
    assert (summary["policy"], summary["episodes"], summary["seed"]) == ("greedy", 2, 12345)
    assert summary["env"] == ITDTConfig(num_uavs=2, num_sensors=4, episode_length=5).to_dict()
    mean = sum(float(r["return"]) for r in rows) / 2
    assert summary["return_mean"] == pytest.approx(mean)
    assert {f"{m}_{s}" for m in COLUMNS[1:] for s in ("mean", "std", "ci95")} <= set(summary)
    assert (run / "trajectories.png").read_bytes()[:8] == PNG


def test_cli_unknown_policy_fails_clearly(tmp_path: Path) -> None:
    result = _run("itdt_rl.evaluate", "policy=smart", "episodes=1", cwd=tmp_path)
    assert result.returncode != 0
    assert "unknown policy 'smart'" in result.stderr and "'greedy'" in result.stderr
    assert not list(tmp_path.glob("outputs/**/summary.json"))


def test_cli_checkpoint_run_dir(trained_run: Path, tmp_path: Path) -> None:
    # A matching env override is accepted; the env config is the checkpoint's.
    result = _run("itdt_rl.evaluate", f"policy={trained_run}", "episodes=2", "env.num_uavs=2",
                  cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    run = _only(list(tmp_path.glob("outputs/evaluate/*/*")))
    summary = json.loads((run / "summary.json").read_text())
    assert summary["kind"] == "checkpoint" and summary["checkpoint"].endswith("last.pt")
    assert (summary["env"]["num_uavs"], summary["env"]["num_sensors"]) == (2, 3)
    assert len(_rows(run / "episodes.csv")) == 2
    assert (run / "trajectories.png").read_bytes()[:8] == PNG
    # the default networks are set-based: another R is a zero-shot transfer, recorded
    other = _run("itdt_rl.evaluate", f"policy={trained_run}", "env.num_sensors=5", "episodes=1",
                 "plot_trajectories=false", "hydra.run.dir=transfer", cwd=tmp_path)
    assert other.returncode == 0, other.stderr[-3000:]
    summary = json.loads((tmp_path / "transfer" / "summary.json").read_text())
    assert summary["transfer"] == {"num_sensors": [3, 5]} and summary["env"]["num_sensors"] == 5


def test_checkpoint_file_and_env_values(trained_run: Path, tmp_path: Path) -> None:
    ckpt = trained_run / "checkpoints" / "last.pt"
    summary = evaluate(str(ckpt), {"episode_length": 5}, 1, 0, tmp_path, plot_trajectories=False)
    assert summary["env"]["num_sensors"] == 3 and summary["episodes"] == 1
    assert summary["transfer"] == {}  # episode_length equals the checkpoint's
    moved = evaluate(str(ckpt), ITDTConfig(num_uavs=5, num_sensors=3, episode_length=5), 1, 0,
                     tmp_path, plot_trajectories=False)
    assert moved["transfer"] == {"num_uavs": [2, 5]}


def test_errors_before_any_work(tmp_path: Path) -> None:
    missing = tmp_path / "run" / "checkpoints" / "last.pt"
    with pytest.raises(FileNotFoundError, match="no checkpoint at .*last.pt"):
        evaluate(str(missing), None, 2, 0, tmp_path / "out")
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        evaluate(str(tmp_path), None, 2, 0, tmp_path / "out")  # a folder without a run
    with pytest.raises(ValueError, match="episodes must be a positive integer, got 0"):
        evaluate("greedy", TINY, 0, 0, tmp_path / "out")
    with pytest.raises(ValueError, match="unknown environment config key 'num_drones'"):
        evaluate("greedy", {"num_drones": 2}, 2, 0, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_same_seed_same_episodes_and_the_bound(tmp_path: Path) -> None:
    returns = {}
    for name in ("greedy", "greedy", "random", "optimum", "upper_bound"):
        out = tmp_path / f"{name}{len(returns)}"
        evaluate(name, TINY, 2, 3, out, plot_trajectories=False)
        rows = _rows(out / "episodes.csv")
        returns.setdefault(name, []).append([float(r["return"]) for r in rows])
        if name == "upper_bound":
            assert rows[0]["fidelity"] == "nan"
            summary = json.loads((out / "summary.json").read_text())
            assert summary["fidelity_mean"] is None and summary["return_mean"] is not None
        if name == "optimum":
            summary = json.loads((out / "summary.json").read_text())
            assert summary["solver"]["solves"] == 2 * 3 and summary["solver"]["not_optimal"] == 0
    assert returns["greedy"][0] == returns["greedy"][1]
    bound = returns["upper_bound"][0]
    for name in ("greedy", "random", "optimum"):
        assert all(b >= r - 1e-3 for b, r in zip(bound, returns[name][0])), name
