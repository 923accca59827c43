"""The trajectories figure names its policy, whatever path the evaluation was given."""
from __future__ import annotations

import numpy as np
import pytest

from itdt_rl.plotting.trajectories import plot_trajectories, policy_label

SENSORS, PATH = np.array([[100.0, 200.0]]), np.array([[[0.0, 0.0]], [[80.0, 150.0]]])


def title(**kwargs) -> str:
    return plot_trajectories(SENSORS, PATH, 1000.0, **kwargs).axes[0].get_title()


def test_an_empty_policy_name_reads_policy():
    # what `evaluate policy=<run dir>` passed for a run dir two levels deep
    assert title(title=": episode 0 (N=1, R=1)") == "policy: episode 0 (N=1, R=1)"


def test_titles_and_the_default():
    assert title(title="greedy: episode 0") == "greedy: episode 0"
    assert title() == "UAV trajectories (N=1, R=1)"


@pytest.mark.parametrize(("policy", "checkpoint", "label"), [
    ("random", None, "random"),
    ("run7", "run7/checkpoints/last.pt", "run7"),  # a run dir (relative, one level)
    ("/tmp/x", "/tmp/x/checkpoints/last.pt", "x"),
    ("outputs/su_hatd3/2026-01-01/10-00-00",
     "outputs/su_hatd3/2026-01-01/10-00-00/checkpoints/last.pt", "10-00-00"),
    ("exported/matd3.pt", "exported/matd3.pt", "matd3"),  # an exported policy file
])
def test_policy_label_is_the_run_directory(policy, checkpoint, label):
    assert policy_label(policy, checkpoint) == label
