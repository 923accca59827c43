"""Where the time of a training iteration goes, at the defaults (N=5, R=40).

Times the real Trainer's parts by wrapping them, so nothing is re-implemented: one
iteration's collection (64 envs x 50 slots), the replay's extend, the 64 updates split
into replay sampling, critic loss (forward), critic backward, critic optimizer step,
each actor group's loss (forward), backward and optimizer step, the soft target update;
the evaluation (16 episodes) and a checkpoint write. Inside the losses, forward hooks
time each network (sensor actor, UAV actor, UAV observation builder, critics). Prints a
markdown table per thread count.

    python benchmarks/profile_training.py --threads 1 2
    python benchmarks/profile_training.py --threads 1 --iterations 1 --updates 8   # quick
"""
from __future__ import annotations

import argparse
import functools
import tempfile
import time
from collections import defaultdict

import torch
from train_throughput import run_config  # noqa: E402  (benchmarks/ is the script's folder)

from itdt_rl.training.trainer import Trainer  # noqa: E402
from itdt_rl.utils.markdown import markdown_table
from itdt_rl.utils.performance import keep_freed_memory


class Clock:
    """Named wall-clock accumulators (the CPU runs synchronously: wall time is cost)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._open: dict[int, float] = {}
        self.hooks_on = False  # the networks' hooks count inside updates only

    def wrap(self, owner, attribute: str, name: str) -> None:
        inner = getattr(owner, attribute)

        @functools.wraps(inner)
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                self.seconds[name] += time.perf_counter() - start
                self.calls[name] += 1

        setattr(owner, attribute, timed)

    def hook(self, module: torch.nn.Module, name: str) -> None:
        def pre(mod, args):
            if self.hooks_on:
                self._open[id(mod)] = time.perf_counter()

        def post(mod, args, out):
            if id(mod) in self._open:
                self.seconds[name] += time.perf_counter() - self._open.pop(id(mod))
                self.calls[name] += 1

        module.register_forward_pre_hook(pre)
        module.register_forward_hook(post)


def profile(threads: int, iterations: int, updates: int) -> tuple[dict, dict, int]:
    run = run_config("su_hatd3", 64, updates, threads)
    trainer = Trainer(run, tempfile.mkdtemp())
    torch.set_num_threads(threads)
    algo, clock = trainer.algo, Clock()
    from torchrl.collectors import Collector

    collector = Collector(trainer.env, algo.exploration, frames_per_batch=trainer.frames_per_iteration,
                          total_frames=-1, auto_register_policy_transforms=False)
    batches = iter(collector)
    for _ in range(7):  # fill the replay past the default 20k-frame warm-up
        trainer.replay.extend(next(batches).reshape(-1))
    updater, loss = algo.updater, algo.loss
    clock.wrap(trainer.replay, "sample", "replay sample")
    clock.wrap(loss, "value_loss", "critic loss forward")
    clock.wrap(loss, "actor_loss", "actor losses forward")
    clock.wrap(updater, "_step", "backward + optimizer steps")
    for group, optimizer in updater.actor_optimizers.items():
        clock.wrap(optimizer, "step", f"{group} actor optimizer step")
    clock.wrap(updater.critic_optimizer, "step", "critic optimizer step")
    clock.wrap(updater.target_updater, "step", "soft target update")
    policy = loss.actor_network
    clock.hook(policy.sensor_actor, "  sensor actor forward")
    clock.hook(policy.uav_actor, "  UAV actor forward")
    clock.hook(policy.uav_observation, "  UAV observation builder")
    clock.hook(loss.qvalue_network, "  critics forward")
    phases: dict[str, float] = defaultdict(float)
    for _ in range(iterations):
        start = time.perf_counter()
        data = next(batches)
        phases["collection (64 envs x 50 slots)"] += time.perf_counter() - start
        start = time.perf_counter()
        trainer.replay.extend(data.reshape(-1))
        phases["replay extend"] += time.perf_counter() - start
        start, clock.hooks_on = time.perf_counter(), True
        for _ in range(updates):
            updater.update(trainer.replay.sample())
        phases[f"{updates} updates"] += time.perf_counter() - start
        clock.hooks_on = False
        start = time.perf_counter()
        trainer._evaluate()
        phases["evaluation (16 episodes)"] += time.perf_counter() - start
    start = time.perf_counter()
    trainer.save_checkpoint()
    phases[f"checkpoint write ({len(trainer.replay):,} frames of replay)"] = time.perf_counter() - start
    collector.shutdown()
    return ({k: v / iterations for k, v in phases.items()},
            {k: v / (iterations * updates) for k, v in clock.seconds.items()}, len(trainer.replay))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--iterations", type=int, default=2)
    parser.add_argument("--updates", type=int, default=64)
    args = parser.parse_args(argv)
    keep_freed_memory()
    results = {t: profile(t, args.iterations, args.updates) for t in args.threads}
    heads = ["part", *(f"{t} thread{'s' * (t > 1)}" for t in args.threads)]
    print(f"\nPer iteration (mean of {args.iterations}; seconds)\n")
    print(markdown_table(heads, ([key, *(f"{results[t][0].get(key, float('nan')):.2f}"
                                         for t in args.threads)]
                                 for key in results[args.threads[0]][0])))
    print(f"\nPer update (mean of {args.iterations * args.updates}; milliseconds; indented: "
          "inside the line above)\n")
    order = ["replay sample", "critic loss forward", "actor losses forward",
             "backward + optimizer steps", "critic optimizer step", "sensor actor optimizer step",
             "uav actor optimizer step", "soft target update"]
    hooks = [k for k in results[args.threads[0]][1] if k.startswith("  ")]
    print(markdown_table(heads, ([key, *(f"{1e3 * results[t][1].get(key, float('nan')):.1f}"
                                         for t in args.threads)] for key in order + hooks)))
    print("(the indented networks' forwards are inside the two loss forwards)")


if __name__ == "__main__":
    main()
