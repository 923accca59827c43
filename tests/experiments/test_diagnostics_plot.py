"""The ``diagnostics`` figure: from hand-made run directories to a PNG and exact CSV numbers.

Each fake run is what ``python -m itdt_rl.train`` leaves behind (``config.yaml`` and
``csv/scalars/<metric>.csv`` rows ``step,value``), with known values, so the CSV's mean and
95% half-width can be checked against numbers computed here by hand.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest
import yaml

from itdt_rl.metrics import METRICS
from itdt_rl.plot import plot
from itdt_rl.plotting.diagnostics import LABELS, PANELS

T975_1 = 12.7062047362  # Student t_{0.975, 1}, from a printed table
FRAMES = {1: 20.0, 2: 40.0, 3: 60.0}


def _fake_run(path: Path, algo: str, seed: int, scalars: dict[str, dict[int, float]],
              num_uavs: int = 2, num_sensors: int = 3) -> Path:
    """A training run directory: the config's structure and the scalar CSVs of real runs."""
    (path / "csv" / "scalars").mkdir(parents=True)
    config = {
        "env": {"num_uavs": num_uavs, "num_sensors": num_sensors, "episode_length": 5,
                "uav_frequency": [100.0, 400.0], "phi_fidelity": 1.0, "phi_delay": 5.0},
        "algo": {"name": algo, "objective": {"kind": "td3" if algo != "maddpg" else "ddpg"},
                 "updater": {"kind": "sequential" if algo == "su_hatd3" else "simultaneous",
                             "actor_lr": 0.0001, "critic_lr": 0.001}},
        "model": {"actor_cells": [16], "critic_cells": [16]},
        "train": {"num_envs": 4, "total_frames": 60, "eval_every": 2, "eval_episodes": 2},
        "seed": seed,
    }
    (path / "config.yaml").write_text(yaml.safe_dump(config))
    for name, rows in {"frames": FRAMES, **scalars}.items():
        (path / "csv" / "scalars" / f"{name}.csv").write_text(
            "".join(f"{step},{value}\n" for step, value in rows.items()))
    return path


def _read_csv(path: Path) -> list[dict]:
    with path.open() as handle:
        return list(csv.DictReader(handle))


def _series(rows: list[dict], label: str, metric: str) -> list[tuple[float, float, float, int]]:
    return [(float(r["frames"]), float(r["mean"]), float(r["ci95"]), int(r["n"]))
            for r in rows if r["label"] == label and r["metric"] == metric]


def test_panels_are_metrics_with_labels() -> None:
    assert PANELS[0] == "return"
    assert set(PANELS) <= set(METRICS) and set(LABELS) == set(PANELS)


def test_diagnostics_aggregate_the_seeds(tmp_path: Path) -> None:
    for seed, share in ((0, 0.2), (1, 0.4)):
        _fake_run(tmp_path / f"su_hatd3_seed{seed}", "su_hatd3", seed, {
            "return": {1: 10.0 + seed, 2: 12.0 + seed, 3: 14.0 + seed},
            "eval_return": {2: 20.0 + 2 * seed},
            "nearest_share": {1: share, 2: share, 3: share},
            "eval_nearest_share": {2: 1.0 - share},
            "load_max": {1: 2.0, 2: 2.5 + seed, 3: 3.0},
            "delay_share": {1: 0.5, 2: 0.5, 3: 0.5},
        })
    # an older run: only the return curve and the utility, no decision diagnostics
    _fake_run(tmp_path / "matd3_seed0", "matd3", 0, {
        "return": {1: 5.0, 2: 6.0, 3: 7.0}, "eval_return": {2: 8.0}, "eval_utility": {2: 1.5}})
    out = tmp_path / "plots"
    written = plot([str(tmp_path), "--figure", "diagnostics", "--out", str(out)])

    assert written == [out / "diagnostics.png", out / "diagnostics.csv"]
    assert (out / "diagnostics.png").stat().st_size > 10_000
    rows = _read_csv(out / "diagnostics.csv")
    assert list(rows[0]) == ["kind", "label", "metric", "frames", "mean", "ci95", "n"]
    shares = _series(rows, "su_hatd3", "nearest_share")
    assert [(x, n) for x, _, _, n in shares] == [(20.0, 2), (40.0, 2), (60.0, 2)]
    for _, mean, ci, _ in shares:  # 0.2 and 0.4: mean 0.3, s = 0.1 * sqrt(2)
        assert mean == pytest.approx(0.3, rel=1e-12)
        assert ci == pytest.approx(T975_1 * 0.1 * math.sqrt(2) / math.sqrt(2), rel=1e-9)
    (evals,) = _series(rows, "su_hatd3", "eval_nearest_share")  # evaluated at iteration 2
    assert evals[:2] == (40.0, pytest.approx(0.7, rel=1e-12)) and evals[3] == 2
    assert evals[2] == pytest.approx(T975_1 * 0.1, rel=1e-9)
    loads = _series(rows, "su_hatd3", "load_max")
    assert [(m, c) for _, m, c, _ in loads] == [(2.0, 0.0), (3.0, pytest.approx(T975_1 * 0.5)),
                                               (3.0, 0.0)]
    assert _series(rows, "su_hatd3", "delay_share")[0][1:3] == (0.5, 0.0)
    (ret,) = _series(rows, "su_hatd3", "eval_return")
    assert ret[1:3] == (21.0, pytest.approx(T975_1 * 1.0))
    # the old run's lines: what it logged, nothing else, one seed (no band)
    assert {r["metric"] for r in rows if r["label"] == "matd3"} == {
        "return", "eval_return", "eval_utility"}
    (utility,) = _series(rows, "matd3", "eval_utility")
    assert utility[:2] == (40.0, 1.5) and math.isnan(utility[2]) and utility[3] == 1
    # one even split for both groups: R / N = 3 / 2 over the 3 runs
    (split,) = [r for r in rows if r["kind"] == "reference"]
    assert (split["label"], split["metric"], split["frames"]) == ("even split R/N", "load_max", "")
    assert (float(split["mean"]), split["n"]) == (1.5, "3")


def test_even_split_per_scenario(tmp_path: Path) -> None:
    for num_sensors in (3, 4):
        _fake_run(tmp_path / f"r{num_sensors}", "su_hatd3", 0,
                  {"load_max": {1: 2.0, 2: 2.0}}, num_uavs=2, num_sensors=num_sensors)
    out = tmp_path / "plots"
    plot([str(tmp_path), "--figure", "diagnostics", "--out", str(out)])
    rows = _read_csv(out / "diagnostics.csv")
    splits = {r["label"]: float(r["mean"]) for r in rows if r["kind"] == "reference"}
    assert splits == {"even split R/N, R=3": 1.5, "even split R/N, R=4": 2.0}
    assert {r["label"] for r in rows if r["kind"] == "train"} == {"R=3", "R=4"}


def test_one_old_run_gets_diagnostics_by_default(tmp_path: Path) -> None:
    run = _fake_run(tmp_path / "run", "su_hatd3", 0, {"eval_return": {2: 3.0}})
    written = plot([str(run), "--out", str(tmp_path / "plots")])
    assert [p.name for p in written] == ["convergence.png", "convergence.csv",
                                         "diagnostics.png", "diagnostics.csv"]
    rows = _read_csv(tmp_path / "plots" / "diagnostics.csv")
    assert [(r["kind"], r["metric"]) for r in rows] == [("train", "eval_return"),
                                                        ("reference", "load_max")]


def test_a_sweep_gets_no_diagnostics_by_default(tmp_path: Path) -> None:
    for seed in (0, 1):
        _fake_run(tmp_path / f"s{seed}", "su_hatd3", seed, {"eval_return": {2: 3.0 + seed}})
    written = plot([str(tmp_path), "--out", str(tmp_path / "plots")])
    assert [p.name for p in written] == ["convergence.png", "convergence.csv"]


def test_diagnostics_need_training_runs(tmp_path: Path) -> None:
    (tmp_path / "ref").mkdir()
    (tmp_path / "ref" / "summary.json").write_text('{"policy": "greedy", "episodes": 2}')
    with pytest.raises(ValueError, match="needs training runs"):
        plot([str(tmp_path), "--figure", "diagnostics", "--out", str(tmp_path / "plots")])
