"""The peer scripts' shared parts (their libraries live in venvs of their own): the run
record of benchmarks/peers/common.py and the table of compare.py, checked by hand."""
from __future__ import annotations

import csv
import json
import runpy
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from itdt_rl.envs import ITDTConfig

PEERS = Path(__file__).resolve().parents[2] / "benchmarks" / "peers"


def load(name: str) -> SimpleNamespace:
    """A peer script's module (none of the parts tested here needs the peer's library)."""
    return SimpleNamespace(**runpy.run_path(str(PEERS / f"{name}.py"), run_name=name))


common, compare = load("common"), load("compare")


def _still(env, observations):  # every score 0: every sensor picks UAV 0, w = 0.5
    return {a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents}


def test_a_peer_run_writes_its_curve_and_its_scores(tmp_path):
    args = common.parse_args("x", ["--minutes", "10", "--out", str(tmp_path), "--num-uavs",
                                   "2", "--num-sensors", "3"])
    run = common.PeerRun(args, "still", "0", {"what": "all zeros"})
    assert (run.config.num_uavs, run.config.num_sensors) == (2, 3)
    run.config = ITDTConfig(num_uavs=2, num_sensors=3, episode_length=3)  # a quick test
    assert run.validate_if_due(_still, 0, 0, snapshot=lambda: "state") is not None
    assert run.validate_if_due(_still, 10, 1) is None  # the next is due in 2 minutes
    summary = run.finish(_still, 10, 1, best_actor=_still)
    with (tmp_path / "curve.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["frames"] for r in rows] == ["0"] and run.best[1] == "state"
    assert summary["final_utility_mean"] == summary["best_validation_utility_mean"]
    assert summary["scoring"] == {"episodes": 16, "seed": 12345}
    assert json.loads((tmp_path / "summary.json").read_text())["peer"] == "still"


def test_bad_budgets_are_refused():
    with pytest.raises(SystemExit):
        common.parse_args("x", ["--minutes", "0", "--out", "/tmp/x"])


def _peer_run(root: Path, name: str, seed: int, utility: float, curve) -> Path:
    run = root / f"{name}{seed}"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps({
        "peer": name, "version": "1.0", "seed": seed, "final_utility_mean": utility - 10,
        "best_validation_utility_mean": utility, "frames_per_second": 100.0,
        "updates_per_second": 2.0}))
    with (run / "curve.csv").open("w") as f:
        f.write("minutes,frames,updates,utility\n")
        for minute, value in curve:
            f.write(f"{minute},0,0,{value}\n")
    return run


def test_the_table_gives_the_mean_band_score_and_time_to_greedy(tmp_path):
    for name, value in (("random", -800.0), ("optimum", 1200.0), ("greedy", 400.0)):
        (tmp_path / f"{name}.json").write_text(json.dumps({"score": {"utility_mean": value}}))
    runs = [compare.load_run(_peer_run(tmp_path, "peer", 0, 300.0, [(0, -900), (3, 450)])),
            compare.load_run(_peer_run(tmp_path, "peer", 1, 500.0, [(0, -900), (5, 400)]))]
    row = compare.table(runs, tmp_path, tmp_path).splitlines()[-1]
    # mean 400; 95% t band over 2 seeds: 12.706 * 141.42 / sqrt(2) = 1270.6; score
    # (400 + 800) / 2000 = 0.60; greedy's 400 reached at minutes 3 and 5: median 4.0;
    # the final policies' mean 390
    assert row == ("| peer | 1.0 | 2 | +400.0 (+-1270.6) | 0.60 | 100 | 2.00 | 4.0 | +390.0 |")


def test_a_curve_that_never_reaches_greedy_says_so():
    assert compare.minutes_to([(0.0, -900.0), (2.0, 100.0)], 400.0) == float("inf")
