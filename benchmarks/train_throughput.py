"""Training throughput at paper scale (N=5, R=40): frames/s and updates/s.

Runs a few iterations of the real Trainer per algorithm, timing collection and updates
separately, and prints a markdown table.

    python benchmarks/train_throughput.py --algos su_hatd3 matd3 --iterations 3
"""
from __future__ import annotations

import argparse
import tempfile
import time

import torch

from itdt_rl.training.config import RunConfig
from itdt_rl.training.trainer import Trainer

ALGOS = {
    "su_hatd3": {"objective": {"kind": "td3"}, "updater": {"kind": "sequential", "teammates": "policy"}},
    "haddpg": {"objective": {"kind": "ddpg", "num_critics": 1, "policy_noise": 0.0, "noise_clip": 0.0},
               "updater": {"kind": "sequential", "teammates": "policy", "policy_delay": 1}},
    "matd3": {"objective": {"kind": "td3"}, "updater": {"kind": "simultaneous", "teammates": "buffer"}},
    "maddpg": {"objective": {"kind": "ddpg", "num_critics": 1, "policy_noise": 0.0, "noise_clip": 0.0},
               "updater": {"kind": "simultaneous", "teammates": "buffer", "policy_delay": 1}},
}


def measure(algo: str, iterations: int, num_envs: int, updates: int, threads: int) -> dict:
    run = RunConfig.from_mapping(
        {
            "algo": {"name": algo, **ALGOS[algo], "exploration": {"warmup_frames": 0}},
            "train": {"num_envs": num_envs, "total_frames": 10**9, "updates_per_iteration": updates,
                      "progress": False, "threads": threads},
            "replay": {"capacity": 200_000},
        }
    )
    trainer = Trainer(run, tempfile.mkdtemp())
    # collection alone
    from torchrl.collectors import Collector

    collector = Collector(trainer.env, trainer.algo.exploration,
                          frames_per_batch=trainer.frames_per_iteration, total_frames=-1,
                          auto_register_policy_transforms=False)
    batches = iter(collector)
    trainer.replay.extend(next(batches).reshape(-1))
    start = time.perf_counter()
    for _ in range(iterations):
        trainer.replay.extend(next(batches).reshape(-1))
    collect = (time.perf_counter() - start) / iterations
    collector.shutdown()
    updater = trainer.algo.updater
    for _ in range(2):
        updater.update(trainer.replay.sample())
    start = time.perf_counter()
    n = updates * iterations
    for _ in range(n):
        updater.update(trainer.replay.sample())
    per_update = (time.perf_counter() - start) / n
    frames = trainer.frames_per_iteration
    iteration = collect + updates * per_update
    return {
        "algo": algo,
        "collect_frames_per_s": frames / collect,
        "updates_per_s": 1.0 / per_update,
        "train_frames_per_s": frames / iteration,
        "iteration_s": iteration,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--algos", nargs="+", default=["su_hatd3", "matd3"], choices=sorted(ALGOS))
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--updates", type=int, default=64, help="updates per iteration")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.manual_seed(0)
    rows = [measure(a, args.iterations, args.num_envs, args.updates, args.threads) for a in args.algos]
    print(f"N=5, R=40, B={args.num_envs} envs x 50 slots per iteration, {args.updates} updates "
          f"of batch 256 per iteration, {args.threads} threads\n")
    print("| algo | collection frames/s | updates/s | training frames/s | s/iteration |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['algo']} | {r['collect_frames_per_s']:,.0f} | {r['updates_per_s']:.1f} | "
              f"{r['train_frames_per_s']:,.0f} | {r['iteration_s']:.2f} |")


if __name__ == "__main__":
    main()
