"""What the records of ``scripts/results_runs.py`` hold, built from what a run or a scoring
wrote: a trained run's record (its counters, its score, its evaluation curve against
training seconds) and a reference's; and the rule that one figure's runs share a learner."""
from __future__ import annotations

from collections.abc import Iterable

from itdt_rl.reporting.constants import WARM_START

#: The suffixes of the evaluate summary's keys that a record keeps as its ``score``.
SCORE_SUFFIXES = ("_mean", "_std", "_ci95")


def score_fields(summary: dict) -> dict:
    """The ``_mean``, ``_std`` and ``_ci95`` entries of an evaluate summary.

    Examples:
        >>> score_fields({"utility_mean": 1.0, "utility_std": 2.0, "episodes": 16})
        {'utility_mean': 1.0, 'utility_std': 2.0}
    """
    return {k: v for k, v in summary.items() if k.endswith(SCORE_SUFFIXES)}


def train_seconds(frames: dict[int, float], frames_per_s: dict[int, float]) -> dict[int, float]:
    """The training seconds elapsed at each iteration: the sum over iterations up to it of
    the frames it added (``frames[i] - frames[i - 1]``, from 0) over its ``frames_per_s``.

    Examples:
        >>> train_seconds({1: 100.0, 2: 300.0}, {1: 50.0, 2: 100.0})
        {1: 2.0, 2: 4.0}
    """
    seconds, elapsed = {}, 0.0
    for step in sorted(frames_per_s):
        elapsed += (frames[step] - frames.get(step - 1, 0.0)) / frames_per_s[step]
        seconds[step] = elapsed
    return seconds


def curve(utility: Iterable[tuple[int, float]], frames: dict[int, float],
          frames_per_s: dict[int, float]) -> list[dict]:
    """A run's evaluation curve: at each evaluated iteration its frames, its training
    seconds (0 at an iteration before any training, such as the started policy's) and
    the evaluation's utility.

    Examples:
        >>> curve([(0, -5.0), (2, 7.0)], {0: 0.0, 1: 100.0, 2: 300.0}, {1: 50.0, 2: 100.0})
        ... # doctest: +NORMALIZE_WHITESPACE
        [{'iteration': 0, 'frames': 0, 'train_seconds': 0.0, 'utility': -5.0},
         {'iteration': 2, 'frames': 300, 'train_seconds': 4.0, 'utility': 7.0}]
    """
    seconds = train_seconds(frames, frames_per_s)
    return [{"iteration": s, "frames": int(frames[s]),
             "train_seconds": round(seconds.get(s, 0.0), 2), "utility": v} for s, v in utility]


def run_record(*, figure: str, name: str, algo: str, seed: int, overrides: list[str],
               warm: dict | None, commit: str, budget_frames: int, trained: dict,
               wall_seconds: float, scored: dict, run_curve: list[dict],
               algo_config: dict | None = None) -> dict:
    """The record of one trained run.

    Args:
        overrides: the run's train overrides; a warm-started run's get ``WARM_START``.
        warm: what a warm-started run's record says of its source (``init_from``,
            ``source_commit``, ...), or ``None``.
        commit: the learner's commit.
        budget_frames: the frames it was given.
        trained: the run's ``summary.json`` (``iterations``, ``frames``, ``updates``).
        wall_seconds: the training's wall clock.
        scored: the scoring's ``summary.json``.
        run_curve: its :func:`curve`.
        algo_config: the run's resolved ``algo`` section (its ``config.yaml``), kept last
            as ``algo_config`` when given: what the overrides and the library's defaults
            at ``commit`` made of it.

    Examples:
        >>> r = run_record(figure="fig6a", name="su_hatd3_seed0_N3", algo="su_hatd3", seed=0,
        ...                overrides=["env.num_uavs=3"], warm=None, commit="abc",
        ...                budget_frames=64, trained={"iterations": 2, "frames": 64,
        ...                "updates": 8}, wall_seconds=90.0, scored={"utility_mean": 1.0},
        ...                run_curve=[])
        >>> r["wall_minutes"], r["score"], list(r)[:5]
        (1.5, {'utility_mean': 1.0}, ['figure', 'name', 'algo', 'seed', 'overrides'])
    """
    return {
        "figure": figure, "name": name, "algo": algo, "seed": seed,
        "overrides": [*overrides, *([WARM_START] if warm else [])],
        **(warm or {}), "commit": commit, "budget_frames": budget_frames,
        "iterations": trained["iterations"],
        "frames": trained["frames"], "updates": trained["updates"],
        "wall_minutes": round(wall_seconds / 60, 2),
        "score": score_fields(scored),
        "curve": run_curve,
        **({"algo_config": algo_config} if algo_config is not None else {}),
    }


def reference_record(*, figure: str, name: str, policy: str, overrides: list[str],
                     commit: str, scored: dict, extra: dict | None = None) -> dict:
    """The record of one scored reference policy (``scored``: the evaluate summary),
    updated with ``extra``.

    Examples:
        >>> r = reference_record(figure="fig4a", name="greedy", policy="greedy", overrides=[],
        ...                      commit="abc", scored={"episodes": 16, "seed": 12345,
        ...                      "env": {}, "wall_time_s": 3.14159, "utility_mean": 2.0})
        >>> r["wall_seconds"], r["solver"], r["score"], "transfer" in r
        (3.1, None, {'utility_mean': 2.0}, False)
    """
    return {
        "figure": figure, "name": name, "policy": policy, "overrides": overrides,
        "commit": commit, "episodes": scored["episodes"], "seed": scored["seed"],
        "env": scored["env"], "wall_seconds": round(scored["wall_time_s"], 1),
        "solver": scored.get("solver"),
        "score": score_fields(scored),
        **({"transfer": scored["transfer"]} if scored.get("transfer") else {}),
        **(extra or {}),
    }


def check_one_learner(folder: str, commits: set[str], commit: str) -> None:
    """A figure's runs come from one learner: a ``SystemExit`` naming both if the records
    already in ``folder`` are of ``commits`` other than ``commit``.

    Examples:
        >>> check_one_learner("runs", set(), "abc")  # an empty folder takes any
        >>> check_one_learner("runs", {"abc"}, "def")
        Traceback (most recent call last):
        ...
        SystemExit: runs holds records of commit(s) ['abc'], this code is def: pass --at with theirs, or write to another figure name
    """
    if commits and commits != {commit}:
        raise SystemExit(f"{folder} holds records of commit(s) {sorted(commits)}, this code is "
                         f"{commit}: pass --at with theirs, or write to another figure name")
