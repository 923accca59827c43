"""The cost of an update under levers that change it, measured side by side.

Each variant is the default trainer (``python -m itdt_rl.train``, N=5, R=40) with a set of
overrides (``"train.compile=true"``, ``"replay.batch_size=128"``, ...). All variants are
built in one process, filled with the same collected frames, and timed in alternating
blocks of updates, so that every variant sees the same machine at the same moments: the
ratios are what to read (absolute times vary with the machine and its load). The
pseudo-override ``autocast=bf16``, not a config key, runs the updates under
``torch.autocast("cpu", torch.bfloat16)``.

Prints, per variant: ms per update, updates/s, ms per frame trained (the updates of one
iteration over its frames), and the speed-up over the first variant.

    python benchmarks/update_cost.py                                   # the lever set below
    python benchmarks/update_cost.py "" train.compile=true --blocks 2 --updates 32
    python benchmarks/update_cost.py "" "replay.batch_size=128 algo.updater.policy_delay=4"
"""
from __future__ import annotations

import argparse
import contextlib
import tempfile
import time

import torch
from train_throughput import run_config  # noqa: E402  (benchmarks/ is the script's folder)

from itdt_rl.training.trainer import Trainer  # noqa: E402
from itdt_rl.utils.markdown import markdown_table
from itdt_rl.utils.performance import keep_freed_memory

#: The levers on the cost of an update, one at a time ("" is the defaults).
LEVERS = ("", "train.compile=true", "autocast=bf16", "model.pair_chunks=4",
          "replay.batch_size=128",
          "algo.updater.policy_delay=4", "train.updates_per_iteration=32")


def _trainer(variant: str, updates: int) -> tuple[Trainer, contextlib.AbstractContextManager]:
    overrides = [o for o in variant.split() if not o.startswith("autocast=")]
    autocast = next((o.split("=", 1)[1] for o in variant.split() if o.startswith("autocast=")),
                    None)
    if autocast not in (None, "bf16"):
        raise SystemExit(f"autocast takes bf16 only, got {autocast!r}")
    torch.manual_seed(0)
    trainer = Trainer(run_config("su_hatd3", 64, updates, 1, tuple(overrides)),
                      tempfile.mkdtemp())
    context = (torch.autocast("cpu", dtype=torch.bfloat16) if autocast
               else contextlib.nullcontext())
    return trainer, context


def measure(variants: list[str], updates: int, blocks: int) -> list[dict]:
    built = [_trainer(v, updates) for v in variants]
    from torchrl.collectors import Collector

    first = built[0][0]
    collector = Collector(first.env, first.algo.exploration,
                          frames_per_batch=first.frames_per_iteration, total_frames=-1,
                          auto_register_policy_transforms=False)
    data = next(iter(collector)).reshape(-1)
    collector.shutdown()
    for trainer, _ in built:
        trainer.replay.extend(data)
    for trainer, context in built:  # warm-up (and compile, for train.compile)
        with context:
            for _ in range(4):
                trainer.algo.updater.update(trainer.replay.sample())
    seconds = [0.0] * len(built)
    counts = [0] * len(built)
    for _ in range(blocks):
        for i, (trainer, context) in enumerate(built):
            n = trainer.run.train.updates_per_iteration
            batches = [trainer.replay.sample() for _ in range(n)]
            start = time.perf_counter()
            with context:
                for b in batches:
                    trainer.algo.updater.update(b)
            seconds[i] += time.perf_counter() - start
            counts[i] += n
    rows = []
    for variant, (trainer, _), s, n in zip(variants, built, seconds, counts):
        per_update = s / n
        per_iteration = per_update * trainer.run.train.updates_per_iteration
        rows.append({"variant": variant or "defaults", "ms/update": 1e3 * per_update,
                     "updates/s": 1 / per_update,
                     "ms/frame": 1e3 * per_iteration / trainer.frames_per_iteration})
    for row in rows:
        row["speed-up per frame"] = rows[0]["ms/frame"] / row["ms/frame"]
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("variants", nargs="*", default=list(LEVERS),
                        help='override sets, one string each ("" is the defaults)')
    parser.add_argument("--updates", type=int, default=64,
                        help="updates per block (the defaults' updates per iteration)")
    parser.add_argument("--blocks", type=int, default=3)
    args = parser.parse_args(argv)
    keep_freed_memory()
    torch.set_num_threads(1)
    rows = measure(args.variants, args.updates, args.blocks)
    print(markdown_table(
        ["variant", "ms/update", "updates/s", "ms of updates per frame", "speed-up per frame"],
        ([f"`{r['variant']}`", f"{r['ms/update']:.1f}", f"{r['updates/s']:.2f}",
          f"{r['ms/frame']:.2f}", f"{r['speed-up per frame']:.2f}x"] for r in rows)))


if __name__ == "__main__":
    main()
