"""What a run keeps on disk: the checkpoint's size and write time at the defaults.

Builds the default trainer (N=5, R=40, replay capacity 1e6), fills its replay with
``--frames`` synthetic transitions (one collected episode batch, repeated: the size and
the write time depend on the number of transitions, not their values), and writes

- ``single_file``: the checkpoint as itdt_rl wrote it before the replay had its own file
  (one ``last.pt`` holding the replay);
- ``periodic``: a checkpoint of a run that can still be resumed (``last.pt`` and
  ``replay-<iteration>.pt``);
- ``final``: the last checkpoint of a finished run (``train.keep_replay=false``:
  ``last.pt`` alone).

Usage::

    python benchmarks/checkpoint_size.py                     # 1e6 transitions (a full replay)
    python benchmarks/checkpoint_size.py --frames 800000     # the 27-minute default run's
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from itdt_rl.training import checkpoint as ckpt
from itdt_rl.training.config import RunConfig
from itdt_rl.training.trainer import Trainer


def _mb(paths) -> float:
    return sum(p.stat().st_size for p in paths) / 1e6


def measure(frames: int, out: Path) -> dict:
    trainer = Trainer(RunConfig.from_mapping({"train": {"progress": False}}), out / "run")
    env = trainer.env
    batch = env.rollout(env.config.episode_length, trainer.algo.exploration).reshape(-1)
    while len(trainer.replay) < frames:
        trainer.replay.extend(batch[: frames - len(trainer.replay)])
    trainer.state.iteration = 1
    results = {"transitions": len(trainer.replay)}
    directory = out / "run" / ckpt.CHECKPOINT_DIR

    def timed(name, write):
        start = time.perf_counter()
        write()
        seconds = time.perf_counter() - start
        files = sorted(directory.iterdir())
        results[name] = {"seconds": round(seconds, 2), "MB": round(_mb(files), 2),
                         "files": {p.name: round(_mb([p]), 2) for p in files}}
        for path in files:
            path.unlink()

    def single_file():
        trainer.save_checkpoint()  # then the same state with its replay inside last.pt
        path = ckpt.checkpoint_path(out / "run")
        state = ckpt.safe_load(path)
        state["replay"] = ckpt.load_replay(state, path)
        for extra in directory.glob(ckpt.REPLAY_GLOB):
            extra.unlink()
        start = time.perf_counter()
        ckpt.save_atomic(state, path)
        results["single_file_write_seconds"] = round(time.perf_counter() - start, 2)

    timed("single_file", single_file)
    results["single_file"]["seconds"] = results.pop("single_file_write_seconds")
    timed("periodic", trainer.save_checkpoint)
    timed("final", lambda: trainer.save_checkpoint(final=True))
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=1_000_000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        print(json.dumps(measure(args.frames, Path(tmp)), indent=2))


if __name__ == "__main__":
    main()
