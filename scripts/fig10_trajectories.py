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

from itdt_rl.reporting.coverage import EPISODES, SEED, measure
from itdt_rl.training.policy_file import load_policy

ROOT = Path(__file__).resolve().parents[1]


def run(policy: Path, out: Path, *, episodes: int = EPISODES, seed: int = SEED) -> dict:
    """Measures ``policy`` (:func:`itdt_rl.reporting.coverage.measure`), names its learner,
    budget and this checkout's commit, writes and returns the summary."""
    trained, config = load_policy(policy)
    summary = {"policy": str(policy), **measure(trained, config, out, episodes=episodes,
                                                seed=seed)}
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
