"""Fig. 10: a trained policy's UAV trajectories beside greedy's and the optimum's.

Runs the trained policy (a policy file of ``scripts/results_runs.py``, or a run
directory), greedy and the exact per-slot optimum on the same 16 scoring episodes (seed
12345) of the policy's own environment, draws episode 0 of each
(``<out>/trained.png``, ``greedy.png``, ``optimum.png``), and measures the paper's claim
that the UAVs move toward the sensor-dense regions: the coverage distance, the mean over
sensors of the distance to the nearest UAV, at the start of the episode and after its
last slot. The verdict: "reproduced" if the trained policy's end distance is below its
start distance by a paired t test over the 16 episodes with p < 0.05, "refuted" if it
is above, else "not significant". Writes ``<out>/summary.json`` (read by
``scripts/results_page.py``).

Usage::

    python scripts/fig10_trajectories.py docs/results/fig4a/runs/su_hatd3_seed0.policy.pt
"""
from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

import numpy as np
from scipy import stats

from itdt_rl.baselines import make_baseline
from itdt_rl.metrics import evaluate_policy
from itdt_rl.plotting.trajectories import plot_trajectories, rollout_trajectories
from itdt_rl.training.policy_file import load_policy

ROOT = Path(__file__).resolve().parents[1]
EPISODES, SEED, ALPHA = 16, 12345, 0.05


def coverage_distance(sensors: np.ndarray, uavs: np.ndarray) -> float:
    """The mean over sensors ``[R, 2]`` of the distance to the nearest of the UAVs ``[N, 2]``.

    Examples:
        >>> coverage_distance(np.array([[0.0, 0.0], [10.0, 0.0]]), np.array([[0.0, 3.0]]))
        6.7201...
    """
    d = np.linalg.norm(sensors[:, None, :] - uavs[None, :, :], axis=-1)
    return float(d.min(axis=1).mean())


def start_end(rollout, episodes: int) -> tuple[list[float], list[float]]:
    """The coverage distance at the start and at the end of each episode of a rollout."""
    start, end = [], []
    for b in range(episodes):
        sensors, path = rollout_trajectories(rollout, b)
        start.append(coverage_distance(sensors, path[0]))
        end.append(coverage_distance(sensors, path[-1]))
    return start, end


def paired_verdict(start: list[float], end: list[float], alpha: float = ALPHA) -> tuple[str, float]:
    """The verdict on "the end distance is below the start's" and its paired t test's p.

    Examples:
        >>> paired_verdict([10.0, 11.0, 12.5], [5.0, 6.5, 7.0])
        ('reproduced', 0.0033...)
    """
    p = float(stats.ttest_rel(end, start).pvalue)
    if p >= alpha:
        return f"not significant at n={len(start)} episodes", p
    return ("reproduced" if np.mean(end) < np.mean(start) else "refuted"), p


def run(policy: Path, out: Path, *, episodes: int = EPISODES, seed: int = SEED) -> dict:
    """Rolls out the three policies, draws episode 0 of each, writes and returns the summary."""
    trained, config = load_policy(policy)
    out.mkdir(parents=True, exist_ok=True)
    summary: dict = {"policy": str(policy), "episodes": episodes, "seed": seed,
                     "env": config.to_dict(), "policies": {}}
    for name in ("trained", "greedy", "optimum"):
        module = trained if name == "trained" else make_baseline(name, config, seed)
        _, rollout = evaluate_policy(module, config, episodes=episodes, seed=seed)
        start, end = start_end(rollout, episodes)
        summary["policies"][name] = {"start_mean": float(np.mean(start)),
                                     "end_mean": float(np.mean(end)), "start": start, "end": end}
        sensors, path = rollout_trajectories(rollout, 0)
        plot_trajectories(sensors, path, config.area_size, out / f"{name}.png",
                          title=f"{name}: episode 0 (N={config.num_uavs}, R={config.num_sensors})")
    t = summary["policies"]["trained"]
    summary["verdict"], summary["paired_p"] = paired_verdict(t["start"], t["end"])
    summary["commit"] = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True,
                                       text=True, cwd=ROOT).stdout.strip()
    record = Path(str(policy).removesuffix(".policy.pt") + ".json")
    if record.is_file():  # a results_runs record: say which learner and budget
        r = json.loads(record.read_text())
        summary["learner"] = f"structured defaults @ {r['commit'][:7]} ({record.stem})"
        summary["budget"] = (f"{r['frames'] / 1000:,.0f}k / {r['updates']:,} / "
                             f"{r['wall_minutes']:.0f}")
    else:
        summary["learner"] = str(policy)
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    return summary


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", type=Path, help="a policy file or run directory")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "fig10")
    parser.add_argument("--episodes", type=int, default=EPISODES)
    args = parser.parse_args(argv)
    if not args.policy.exists():
        parser.error(f"no policy at {str(args.policy)!r}")
    if args.episodes < 2:
        parser.error(f"--episodes must be at least 2 (a paired test), got {args.episodes}")
    s = run(args.policy, args.out, episodes=args.episodes)
    print("coverage distance, start -> end: " + ", ".join(
        f"{k} {v['start_mean']:.0f} -> {v['end_mean']:.0f} m" for k, v in s["policies"].items())
        + f"; {s['verdict']} (p={s['paired_p']:.3g})")


if __name__ == "__main__":
    main()
