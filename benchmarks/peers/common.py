"""What every peer script shares: its arguments, the wall clock, the curve, the scoring.

A peer script trains another library's learner on the PettingZoo form of the task for a
wall-clock budget and gives this module an *actor* (``actor(env, observations) ->
actions`` for :class:`~itdt_rl.envs.pettingzoo.ITDTParallelEnv`, deterministic). The
run then has, in ``--out``:

- ``curve.csv``: ``minutes,frames,updates,utility`` rows, one per validation (the
  validation episodes of our trainer: ``train.eval_episodes`` = 16 episodes seeded
  ``train.eval_seed`` = 777), the validations' time counted in the budget, as ours; the
  clock starts at the first validation, once the learner is built (a library's start-up,
  such as Ray's processes, is not counted);
- ``summary.json``: the peer, its version and settings, frames (slots sampled), updates,
  wall clock, and the final policy's and the best-validation policy's scores on the 16
  scoring episodes of ``python -m itdt_rl.evaluate`` (seed 12345), through
  :func:`itdt_rl.pettingzoo_scoring.score_parallel`, which gives greedy's +423.6 there;
- the policies, in the peer's own format (the script says where).
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import time
from pathlib import Path

from itdt_rl.envs import ITDTConfig
from itdt_rl.metrics import SCORING_SEED, VALIDATION_SEED
from itdt_rl.pettingzoo_scoring import score_parallel

#: The validation protocol of our trainer (``train.eval_episodes``, ``train.eval_seed``).
VALIDATION_EPISODES = 16


def parse_args(description: str, argv=None, extra=None) -> argparse.Namespace:
    """The arguments of every peer script; ``extra(parser)`` adds the peer's own."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--minutes", type=float, default=27.0,
                        help="wall-clock budget (our trainer's default train.max_minutes)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, required=True, help="the run's directory")
    parser.add_argument("--num-uavs", type=int, default=5)
    parser.add_argument("--num-sensors", type=int, default=40)
    parser.add_argument("--eval-every", type=float, default=2.0,
                        help="minutes between validations")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    if extra is not None:
        extra(parser)
    args = parser.parse_args(argv)
    if not args.minutes > 0:
        parser.error(f"--minutes must be positive, got {args.minutes}")
    if not args.eval_every > 0:
        parser.error(f"--eval-every must be positive, got {args.eval_every}")
    os.environ.setdefault("OMP_NUM_THREADS", str(args.threads))
    return args


class PeerRun:
    """The clock, the curve and the scores of one peer run.

    Args:
        args: the parsed arguments of :func:`parse_args`.
        peer: the learner's name (``"rllib-ppo"``).
        version: the library's version.
        settings: the learner's settings, as written to ``summary.json``.
    """

    def __init__(self, args: argparse.Namespace, peer: str, version: str, settings: dict):
        self.args, self.peer, self.version, self.settings = args, peer, version, settings
        self.config = ITDTConfig(num_uavs=args.num_uavs, num_sensors=args.num_sensors)
        self.out = Path(args.out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.start: float | None = None  # the first validation starts the clock
        self.validating = 0.0  # seconds spent validating: not training, not counted
        self.next_validation = 0.0  # minutes: the first right away (our iteration 0)
        self.best: tuple[float, object] | None = None
        self._curve = (self.out / "curve.csv").open("w", newline="")
        self._writer = csv.writer(self._curve)
        self._writer.writerow(["minutes", "frames", "updates", "utility"])

    @property
    def minutes(self) -> float:
        """Training minutes since the first validation: the library's start-up and the
        validations (our scoring loop over the dict API, not the peer's cost) are not
        counted."""
        if self.start is None:
            return 0.0
        return (time.perf_counter() - self.start - self.validating) / 60.0

    def out_of_time(self) -> bool:
        return self.minutes >= self.args.minutes

    def validate_if_due(self, actor, frames: int, updates: int, snapshot=None) -> float | None:
        """Scores ``actor`` on the validation episodes when one is due; keeps the best
        ``snapshot()`` (the peer's policy state) by validation utility."""
        if self.start is None:
            self.start = time.perf_counter()
        if self.minutes < self.next_validation and not self.out_of_time():
            return None
        began = time.perf_counter()
        utility = score_parallel(actor, self.config, episodes=VALIDATION_EPISODES,
                                 seed=VALIDATION_SEED)["utility_mean"]
        self.validating += time.perf_counter() - began
        self._writer.writerow([f"{self.minutes:.3f}", frames, updates, f"{utility:.3f}"])
        self._curve.flush()
        print(f"[{self.peer}] {self.minutes:6.2f} min, {frames:>9,} frames, {updates:>7,} "
              f"updates: validation utility {utility:+.1f} per slot", flush=True)
        if snapshot is not None and (self.best is None or utility > self.best[0]):
            self.best = (utility, snapshot())
        self.next_validation = self.minutes + self.args.eval_every
        return utility

    def finish(self, final_actor, frames: int, updates: int, best_actor=None,
               extra: dict | None = None) -> dict:
        """Scores the final (and best-validation) policy on the 16 scoring episodes and
        writes ``summary.json``; returns it."""
        wall = self.minutes
        self._curve.close()
        scores = {"final": score_parallel(final_actor, self.config, seed=SCORING_SEED)}
        if best_actor is not None:
            scores["best_validation"] = score_parallel(best_actor, self.config, seed=SCORING_SEED)
        summary = {
            "peer": self.peer, "version": self.version, "seed": self.args.seed,
            "budget_minutes": self.args.minutes, "train_minutes": wall,
            "env": {"num_uavs": self.config.num_uavs, "num_sensors": self.config.num_sensors},
            "frames": frames, "updates": updates,
            "frames_per_second": frames / (wall * 60.0),
            "updates_per_second": updates / (wall * 60.0),
            "settings": self.settings,
            "scoring": {"episodes": 16, "seed": SCORING_SEED},
            **{f"{name}_utility_mean": s["utility_mean"] for name, s in scores.items()},
            **{f"{name}_utility_ci95": s["utility_ci95"] for name, s in scores.items()},
            **{f"{name}_return_mean": s["return_mean"] for name, s in scores.items()},
            **(extra or {}),
        }
        (self.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        print(f"[{self.peer}] {frames:,} frames, {updates:,} updates in {wall:.2f} min; scoring "
              + ", ".join(f"{k} {s['utility_mean']:+.1f} +- {s['utility_ci95']:.1f}"
                          for k, s in scores.items()), flush=True)
        return summary
