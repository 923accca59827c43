"""Training throughput at paper scale (N=5, R=40): frames/s and updates/s.

Runs a few iterations of the real Trainer per algorithm, timing collection and updates
separately, and prints a markdown table. Each algorithm is the one the CLI trains: its
yaml of ``itdt_rl/conf/algo/`` composed with Hydra's compose API into the full run config
(``python -m itdt_rl.train algo=<name>``), with the benchmark's sizes as overrides.

    python benchmarks/train_throughput.py --algos su_hatd3 matd3 --iterations 3
    python benchmarks/train_throughput.py --algos maddpg --iterations 1 --num-envs 2 \
        --updates 2 --override env.num_sensors=5 env.episode_length=5   # a quick check
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from itdt_rl.registry import register
from itdt_rl.training.config import RunConfig
from itdt_rl.training.trainer import Trainer
from itdt_rl.utils.performance import keep_freed_memory

CONF = Path(__file__).resolve().parents[1] / "itdt_rl" / "conf"
#: The algorithms of conf/algo/ (one yaml each), as the CLI's ``algo=<name>`` sees them.
ALGOS = sorted(p.stem for p in (CONF / "algo").glob("*.yaml"))


def run_config(algo: str, num_envs: int, updates: int, threads: int,
               overrides: tuple[str, ...] = ()) -> RunConfig:
    """The CLI's run config of ``algo=<algo>``, sized for the benchmark.

    Examples:
        >>> run = run_config("matd3", 4, 8, 1, ("env.num_uavs=2",))
        >>> run.algo.name, run.algo.updater.kind, run.train.num_envs, run.env.num_uavs
        ('matd3', 'simultaneous', 4, 2)
    """
    sizes = [f"algo={algo}", "algo.exploration.warmup_frames=0", f"train.num_envs={num_envs}",
             "train.total_frames=1000000000", f"train.updates_per_iteration={updates}",
             "train.progress=false", f"train.threads={threads}", "replay.capacity=200000"]
    register()  # the parts' defaults, which conf/ composes
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=[*sizes, *overrides])
    return RunConfig.from_mapping(OmegaConf.to_container(cfg, resolve=True))


def measure(algo: str, iterations: int, num_envs: int, updates: int, threads: int,
            overrides: tuple[str, ...] = ()) -> dict:
    """Collection frames/s, updates/s and their mix per iteration of one algorithm."""
    run = run_config(algo, num_envs, updates, threads, overrides)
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
        "algo": run.algo.name,
        "run": run,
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
    parser.add_argument("--override", nargs="*", default=[], metavar="KEY=VALUE",
                        help="further Hydra overrides of the run config, e.g. env.num_uavs=2")
    args = parser.parse_args()
    torch.manual_seed(0)
    keep_freed_memory()  # as the training entry point does
    rows = [measure(a, args.iterations, args.num_envs, args.updates, args.threads,
                    tuple(args.override)) for a in args.algos]
    run = rows[0]["run"]
    print(f"N={run.env.num_uavs}, R={run.env.num_sensors}, B={args.num_envs} envs x "
          f"{run.env.episode_length} slots per iteration, {args.updates} updates of batch "
          f"{run.replay.batch_size} per iteration, {args.threads} threads\n")
    print("| algo | collection frames/s | updates/s | training frames/s | s/iteration |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['algo']} | {r['collect_frames_per_s']:,.0f} | {r['updates_per_s']:.1f} | "
              f"{r['train_frames_per_s']:,.0f} | {r['iteration_s']:.2f} |")


if __name__ == "__main__":
    main()
