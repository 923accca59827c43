"""The paper's experiments as sweeps: configs compose, a sweep runs, plots aggregate right.

One tiny training sweep goes through Hydra's joblib launcher (two jobs at a time, four
jobs); ``python -m itdt_rl.plot`` on it must write PNGs and CSVs whose numbers equal a
mean and a 95% confidence half-width computed here by hand from the per-seed CSV rows.
"""
from __future__ import annotations

import csv
import json
import math
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_dir
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import OmegaConf

from itdt_rl.plot import plot
from itdt_rl.training.config import RunConfig
from itdt_rl.training.logs import make_logger

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "itdt_rl" / "conf"
EXPERIMENTS = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))
TRAINING = [e for e in EXPERIMENTS if not e.endswith("_references")]
REFERENCES = [e for e in EXPERIMENTS if e.endswith("_references")]
POLICIES = ["random", "greedy", "optimum", "upper_bound"]
# Student t quantiles t_{0.975, n-1}, from a printed table (not from scipy).
T975 = {2: 12.7062047362, 3: 4.3026527297}

SWEEP = [
    "-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
    "algo=su_hatd3,matd3", "seed=0,1",
    "env.num_uavs=2", "env.num_sensors=3", "env.episode_length=5",
    "train.num_envs=4", "train.total_frames=40", "train.updates_per_iteration=2",
    "train.eval_every=1", "train.eval_episodes=2", "train.progress=false",
    "replay.batch_size=8", "replay.capacity=1000", "algo.exploration.warmup_frames=10",
    "model.actor_cells=[16]", "model.critic_cells=[16]",
]


def _env() -> dict:
    return {**os.environ, "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "1"}


def _by_hand(values: list[float]) -> tuple[float, float]:
    n = len(values)
    return statistics.fmean(values), T975[n] * statistics.stdev(values) / math.sqrt(n)


def _read_csv(path: Path) -> list[dict]:
    with path.open() as handle:
        return list(csv.DictReader(handle))


def _rows(path: Path) -> list[tuple[int, float]]:
    return [(int(s), float(v)) for s, v in (r.split(",") for r in path.read_text().split())]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    """The multirun folder of the tiny joblib sweep (2 algorithms x 2 seeds)."""
    cwd = tmp_path_factory.mktemp("sweep")
    result = subprocess.run([sys.executable, "-m", "itdt_rl.train", *SWEEP], cwd=cwd,
                            env=_env(), capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr[-3000:]
    (multirun,) = cwd.glob("multirun/*/*")
    return multirun


def test_the_sweep_makes_one_job_dir_per_point(sweep: Path) -> None:
    jobs = sorted(p.name for p in sweep.iterdir() if p.is_dir())
    assert jobs == ["0_su_hatd3_seed0", "1_su_hatd3_seed1", "2_matd3_seed0", "3_matd3_seed1"]
    for job in jobs:
        run = sweep / job
        config = yaml.safe_load((run / "config.yaml").read_text())
        assert config["algo"]["name"] == job.split("_seed")[0].split("_", 1)[1]
        assert config["seed"] == int(job[-1])
        assert json.loads((run / "summary.json").read_text())["frames"] == 40
        assert _rows(run / "csv" / "scalars" / "eval_return.csv")


def test_plot_aggregates_the_seeds(sweep: Path, tmp_path: Path) -> None:
    out = tmp_path / "plots"
    result = subprocess.run(
        [sys.executable, "-m", "itdt_rl.plot", str(sweep), "--out", str(out),
         "--figure", "convergence", "--figure", "fig5", "--figure", "fig10"],
        env=_env(), capture_output=True, text=True, timeout=120, check=False,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    for name in ("convergence", "fig5", "fig10"):
        assert (out / f"{name}.png").stat().st_size > 10_000
        assert str(out / f"{name}.png") in result.stdout
    trajectories = _read_csv(out / "fig10.csv")  # 3 sensors, 2 UAVs at 5 + 1 positions
    assert [r["kind"] for r in trajectories] == ["sensor"] * 3 + ["uav"] * 12
    curves = _read_csv(out / "convergence.csv")
    bars = _read_csv(out / "fig5.csv")
    for algo in ("su_hatd3", "matd3"):
        runs = sorted(sweep.glob(f"*_{algo}_seed*"))
        logged = [dict(_rows(r / "csv" / "scalars" / "eval_return.csv")) for r in runs]
        frames = dict(_rows(runs[0] / "csv" / "scalars" / "frames.csv"))
        rows = [r for r in curves if r["label"] == algo]
        assert [int(float(r["frames"])) for r in rows] == [frames[s] for s in sorted(logged[0])]
        for row, step in zip(rows, sorted(logged[0])):
            mean, ci = _by_hand([values[step] for values in logged])
            assert (row["kind"], row["metric"], row["n"]) == ("train", "return", "2")
            assert float(row["mean"]) == pytest.approx(mean, rel=1e-9)
            assert float(row["ci95"]) == pytest.approx(ci, rel=1e-9)
        for metric in ("fidelity", "delay"):
            finals = [_rows(r / "csv" / "scalars" / f"eval_{metric}.csv")[-1][1] for r in runs]
            (row,) = [r for r in bars if r["label"] == algo and r["metric"] == metric]
            mean, ci = _by_hand(finals)
            assert float(row["mean"]) == pytest.approx(mean, rel=1e-9)
            assert float(row["ci95"]) == pytest.approx(ci, rel=1e-9)


def _fake_training_run(job: Path, algo: str, num_uavs: int, seed: int, utility: float) -> None:
    job.mkdir(parents=True)
    (job / ".hydra").mkdir()
    (job / ".hydra" / "overrides.yaml").write_text(
        yaml.safe_dump([f"algo={algo}", f"env.num_uavs={num_uavs}", f"seed={seed}",
                        "+experiment=fig6a"]))
    config = {"env": {"num_uavs": num_uavs, "num_sensors": 40}, "seed": seed,
              "algo": {"name": algo, "updater": {"policy_delay": 2 if algo == "matd3" else 1}}}
    (job / "config.yaml").write_text(yaml.safe_dump(config))
    logger = make_logger(job)
    for step in (1, 2):
        logger.log_scalar("frames", 100.0 * step, step=step)
        logger.log_scalar("eval_utility", utility * step / 2, step=step)


def test_utility_sweep_with_references(tmp_path: Path) -> None:
    finals = {}
    for algo in ("matd3", "maddpg"):
        for num_uavs in (3, 5):
            for seed in (0, 1, 2):
                utility = 10.0 * num_uavs + (algo == "matd3") * 5 + seed ** 2
                finals.setdefault((algo, num_uavs), []).append(utility)
                _fake_training_run(tmp_path / "train" / f"{algo}{num_uavs}{seed}", algo,
                                   num_uavs, seed, utility)
    for i, (policy, num_uavs) in enumerate((p, n) for p in ("greedy", "random") for n in (3, 5)):
        job = tmp_path / "refs" / str(i)
        (job / ".hydra").mkdir(parents=True)
        (job / ".hydra" / "overrides.yaml").write_text("['+experiment=fig6a_references']")
        (job / "summary.json").write_text(json.dumps({
            "policy": policy, "episodes": 16, "seed": 12345,
            "env": {"num_uavs": num_uavs, "num_sensors": 40},
            "utility_mean": 7.0 * num_uavs + i, "utility_std": 1.0, "utility_ci95": 0.5 + i}))
    written = plot([str(tmp_path / "train"), str(tmp_path / "refs"),
                    "--out", str(tmp_path / "out")])
    assert sorted(p.name for p in written) == ["fig6a.csv", "fig6a.png"]
    rows = _read_csv(tmp_path / "out" / "fig6a.csv")
    assert len(rows) == 8
    for row in rows:
        key = int(row["env.num_uavs"])
        assert row["metric"] == "utility"
        if row["kind"] == "train":
            mean, ci = _by_hand(finals[(row["label"], key)])
            assert row["n"] == "3"
        else:
            i = 2 * ("greedy", "random").index(row["label"]) + (3, 5).index(key)
            mean, ci = 7.0 * key + i, 0.5 + i
            assert row["n"] == "16"
        assert float(row["mean"]) == pytest.approx(mean, rel=1e-9)
        assert float(row["ci95"]) == pytest.approx(ci, rel=1e-9)


def _sweep_choices(params) -> dict[str, list[str]]:
    parser = OverridesParser.create()
    out = {}
    for key, value in params.items():
        (override,) = parser.parse_overrides([f"{key}={value}"])
        out[key] = [f"{key}={_as_str(v)}" for v in override.sweep_iterator()]
    return out


def _as_str(value) -> str:
    return f"[{','.join(str(v) for v in value)}]" if isinstance(value, list) else str(value)


@pytest.mark.parametrize("name", TRAINING)
def test_training_experiment_composes(name: str) -> None:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=[f"+experiment={name}"], return_hydra_config=True)
        params = cfg.hydra.sweeper.params
        assert params and "seed" in params and len(_sweep_choices(params)["seed"]) >= 3
        assert cfg.hydra.sweep.dir.startswith(f"multirun/{name}/")
        assert cfg.train.total_frames <= 200_000, "keep the default budget small"
        for key, overrides in _sweep_choices(params).items():
            group = CONF / key
            for override in overrides:
                if group.is_dir():  # a config group (algo=...): its option must exist
                    assert (group / f"{override.split('=', 1)[1]}.yaml").is_file(), override
                else:
                    assert OmegaConf.select(cfg, key) is not None, f"{name}: no key {key}"
                composed = compose("config", overrides=[f"+experiment={name}", override])
                run = RunConfig.from_mapping(OmegaConf.to_container(composed, resolve=True))
                assert run.train.total_frames == cfg.train.total_frames
        small = compose("config", overrides=[f"+experiment={name}", "train.total_frames=1234"])
        assert small.train.total_frames == 1234, "the budget is one override"


def test_fig4b_ties_the_critic_to_the_actor_learning_rate() -> None:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=["+experiment=fig4b", "algo.updater.actor_lr=0.05"])
    assert OmegaConf.to_container(cfg.algo.updater, resolve=True)["critic_lr"] == 0.05


@pytest.mark.parametrize("name", REFERENCES)
def test_reference_experiment_sweeps_the_policies(name: str) -> None:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("evaluate", overrides=[f"+experiment={name}"], return_hydra_config=True)
        params = cfg.hydra.sweeper.params
        for key in params:
            assert OmegaConf.select(cfg, key) is not None, f"{name}: no key {key}"
    assert params["policy"].split(",") == POLICIES
    assert (CONF / "experiment" / f"{name.removesuffix('_references')}.yaml").is_file()


def test_slurm_launcher_composes() -> None:
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=["+experiment=fig6a", "hydra/launcher=slurm"],
                      return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("SlurmLauncher")
    assert launcher.timeout_min >= 60 and launcher.cpus_per_task >= 1 and launcher.mem_gb >= 4


def test_the_experiment_script_runs_every_sweep() -> None:
    script = ROOT / "scripts" / "run_experiments.sh"
    assert subprocess.run(["bash", "-n", str(script)], check=False).returncode == 0
    loops = {fn: names.split() for names, fn in
             re.findall(r"for name in ([\w ]+); do\s+(\w+)", script.read_text())}
    assert set(loops["train_sweep"]) == set(TRAINING) - {"fig5"}  # Fig. 5 reuses fig4a
    assert {f"{n}_references" for n in loops["references"]} == set(REFERENCES) - {"fig5_references"}
