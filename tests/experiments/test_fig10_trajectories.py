"""scripts/fig10_trajectories.py: the coverage distance by hand, one tiny run end to end."""
from __future__ import annotations

import doctest
import json
import math

import numpy as np
import pytest

from itdt_rl.reporting import coverage
from tests.loading import ROOT, load_script

fig10 = load_script(ROOT / "scripts" / "fig10_trajectories.py")


def test_coverage_distance_is_the_mean_distance_to_the_nearest_uav():
    sensors = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    uavs = np.array([[0.0, 4.0], [10.0, 7.0]])
    # nearest UAV: 4 (the first), 7 (the second), 3 (the second): mean 14 / 3
    assert coverage.coverage_distance(sensors, uavs) == pytest.approx(14.0 / 3)
    assert coverage.coverage_distance(sensors[:1], uavs[:1] + [3.0, 0.0]) == pytest.approx(5.0)


def test_paired_verdict_rule():
    assert coverage.paired_verdict([5.0, 6.5, 7.0], [10.0, 11.0, 12.5])[0] == "refuted"
    assert coverage.paired_verdict([1.0, 2.0, 3.0], [1.5, 1.0, 3.2])[0].startswith("not significant")


def test_three_policies_on_the_same_episodes(tmp_path, tiny_run):
    s = fig10.run(tiny_run, tmp_path / "out", episodes=3)
    for name in ("trained", "greedy", "optimum"):
        assert (tmp_path / "out" / f"{name}.png").is_file()
    starts = [s["policies"][n]["start"] for n in ("trained", "greedy", "optimum")]
    assert starts[0] == starts[1] == starts[2]  # the same episodes: the same first positions
    assert len(starts[0]) == 3 and all(math.isfinite(v) for v in starts[0])
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["verdict"] == s["verdict"]


def test_the_scripts_docstring_examples_run():
    assert doctest.testmod(fig10, optionflags=doctest.ELLIPSIS).failed == 0
