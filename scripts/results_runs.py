"""Trains and scores the runs behind docs/results.md, one per-seed record at a time.

Each (figure, algorithm, seed, overrides) is one training run at a stated frame budget,
then ``python -m itdt_rl.evaluate`` on the 16 seeded scoring episodes (seed 12345), then
a small policy file (``itdt_rl.export``); the run's replay-holding checkpoint is
deleted. Its record (training counters, the scoring summary, the evaluation curve) is
written to ``docs/results/<figure>/runs/<name>.json``. A record that exists is skipped,
so a campaign cut short is continued by the same command, which runs only what is missing.

``--at COMMIT`` trains and scores with the library as it was at that commit (a git
worktree under ``--work``), so that the runs of one figure, made at different times while
the library changes, all come from one learner: every record names its commit, and a
figure's records must share it.

With ``--references``, the named reference policies (random, greedy, optimum,
upper_bound) are scored instead, on the same 16 episodes and at the environment of the
``env.*`` overrides, one record per policy in ``docs/results/<figure>/references/``
(``<policy><tag>.json``: the evaluate summary's ``_mean/_std/_ci95`` as ``score``, its
wall time, the solver's statistics); one at a time, as an exact optimum is the costly one.

Usage::

    python scripts/results_runs.py fig4a --at 23fa7f8 --algos su_hatd3 haddpg matd3 maddpg --seeds 0 1 2 3 4
    python scripts/results_runs.py fig4a --at 23fa7f8 --algos hasac masac --seeds 0 1 2
    python scripts/results_runs.py fig6a --algos su_hatd3 --seeds 0 --tag _N3 -- env.num_uavs=3
    python scripts/results_runs.py fig6a --references random greedy optimum --tag _N3 -- env.num_uavs=3
    python scripts/results_runs.py fig6a --zero-shot --algos su_hatd3 --seeds 0 1 2 --tag _N3 -- env.num_uavs=3
    python scripts/results_runs.py fig6a --zero-shot --seeds 0 1 --point _N3 env.num_uavs=3 --point _N7 env.num_uavs=7

With ``--warm-from fig4a``, each run starts from Fig. 4a's policy file of the same
algorithm and seed (``train.init_from``: its actors; the critics start fresh) and trains
``--frames`` more at the figure's point; its record holds ``warm_start_from=fig4a``
among its overrides and names the source (``init_from``, ``source_commit``,
``source_frames``). ``--warm-tag _per_task`` takes the sources trained under that reading.

    python scripts/results_runs.py fig6a --at <commit> --warm-from fig4a --frames 96000 --algos su_hatd3 --seeds 0 1 2 --tag _N3 -- env.num_uavs=3

With ``--zero-shot``, Fig. 4a's policy files (``--algos`` x ``--seeds``) are scored at the
environment of the ``env.*`` overrides without training (``python -m itdt_rl.evaluate``'s
zero-shot transfer of a set-based policy), one record each in
``docs/results/<figure>/zero_shot/``, naming the source run's commit and budget. Each
``--point TAG OVERRIDE...`` is one more grid point scored in the same process (starting
one costs more than scoring a policy).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from itdt_rl.reporting.constants import WARM_START, ZERO_SHOT  # the records' setting markers
from itdt_rl.reporting.records import env_mapping

ROOT = Path(__file__).resolve().parents[1]
#: The release budget in frames: the 27-minute default run's 250 iterations on one core.
FRAMES = 800_000


#: Where the library that trains and scores lives (``--at``: a worktree of that commit).
CODE = ROOT
#: The library this process imports (its tree's): references of it are scored in-process.
LIBRARY = ROOT


def _run(args: list[str], log: Path) -> None:
    with log.open("w") as out:
        subprocess.run([sys.executable, *args], check=True, stdout=out, stderr=subprocess.STDOUT,
                       cwd=CODE, env={**os.environ, "PYTHONPATH": str(CODE)})


def checkout(commit: str, work: Path) -> Path:
    """A worktree of ``commit`` under ``work`` (made once), to train and score with."""
    full = subprocess.run(["git", "rev-parse", "--verify", f"{commit}^{{commit}}"], cwd=ROOT,
                          capture_output=True, text=True)
    if full.returncode != 0:
        raise SystemExit(f"--at {commit!r}: not a commit of this repository")
    path = work / f"code-{full.stdout.strip()[:12]}"
    if not path.exists():
        subprocess.run(["git", "worktree", "add", "--detach", str(path), full.stdout.strip()],
                       cwd=ROOT, check=True, capture_output=True)
    return path


def _scalars(run_dir: Path, name: str) -> list[tuple[int, float]]:
    path = run_dir / "csv" / "scalars" / f"{name}.csv"
    rows = [r.split(",") for r in path.read_text().splitlines() if r]
    return [(int(s), float(v)) for s, v in rows]


def _commit() -> str:
    return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                          cwd=CODE).stdout.strip()


def run_one(figure: str, algo: str, seed: int, frames: int, overrides: list[str],
            name: str, work: Path, out: Path, *, warm: dict | None = None) -> dict:
    """Trains, scores and exports one run; its record (skipped if it exists). ``warm``
    (:func:`warm_source`): the run starts from that policy file (``train.init_from``),
    and its record names the source and holds ``WARM_START`` among its overrides."""
    record_path = out / f"{name}.json"
    if record_path.exists():
        return json.loads(record_path.read_text())
    run_dir = work / name
    if run_dir.exists():
        shutil.rmtree(run_dir)  # an interrupted run: start it again
    start = time.perf_counter()
    _run(["-m", "itdt_rl.train", f"algo={algo}", f"seed={seed}", "train.threads=1",
          "train.progress=false", "train.max_minutes=null", f"train.total_frames={frames}",
          "train.checkpoint_every=100000", f"hydra.run.dir={run_dir}", *overrides,
          *([f"train.init_from={ROOT / warm['init_from']}"] if warm else [])],
         work / f"{name}.train.log")
    wall = time.perf_counter() - start
    env_overrides = [o for o in overrides if o.startswith("env.")]
    _run(["-m", "itdt_rl.evaluate", f"policy={run_dir}", "episodes=16", "seed=12345",
          "plot_trajectories=false", f"hydra.run.dir={run_dir}/score", *env_overrides],
         work / f"{name}.eval.log")
    policy_file = out / f"{name}.policy.pt"
    _run(["-m", "itdt_rl.export", str(run_dir), str(policy_file)], work / f"{name}.export.log")
    trained = json.loads((run_dir / "summary.json").read_text())
    scored = json.loads((run_dir / "score" / "summary.json").read_text())
    fps = dict(_scalars(run_dir, "frames_per_s"))
    frames_at = dict(_scalars(run_dir, "frames"))
    seconds, elapsed = {}, 0.0
    for step in sorted(fps):
        elapsed += (frames_at[step] - frames_at.get(step - 1, 0.0)) / fps[step]
        seconds[step] = elapsed
    curve = [{"iteration": s, "frames": int(frames_at[s]),  # step 0 (a started policy): 0 s
              "train_seconds": round(seconds.get(s, 0.0), 2),
              "utility": v} for s, v in _scalars(run_dir, "eval_utility")]
    record = {
        "figure": figure, "name": name, "algo": algo, "seed": seed,
        "overrides": [*overrides, *([WARM_START] if warm else [])],
        **(warm or {}), "commit": _commit(), "budget_frames": frames,
        "iterations": trained["iterations"],
        "frames": trained["frames"], "updates": trained["updates"],
        "wall_minutes": round(wall / 60, 2),
        "score": {k: v for k, v in scored.items() if k.endswith(("_mean", "_std", "_ci95"))},
        "curve": curve,
    }
    record_path.write_text(json.dumps(record, indent=1) + "\n")
    (run_dir / "checkpoints" / "last.pt").unlink(missing_ok=True)  # the replay: gigabytes
    return record


def warm_source(algo: str, seed: int, tag: str = "") -> dict:
    """Fig. 4a's policy file of ``algo``, ``seed`` (and ``tag``) that a warm-started run
    starts from, and what its record says of it: the path, the source run's learner
    (commit) and budget. A SystemExit if the file or its record is missing."""
    runs = ROOT / "docs" / "results" / "fig4a" / "runs"
    name = f"{algo}_seed{seed}{tag}"
    source, policy = runs / f"{name}.json", runs / f"{name}.policy.pt"
    if not source.is_file() or not policy.is_file():
        raise SystemExit(f"no Fig. 4a policy {str(policy)!r} (and its record) to warm-start from")
    src = json.loads(source.read_text())
    return {"init_from": str(policy.relative_to(ROOT)), "source_commit": src["commit"],
            "source_frames": src["frames"], "source_updates": src["updates"]}


def reference_one(figure: str, policy: str, overrides: list[str], name: str, work: Path,
                  out: Path, extra: dict | None = None) -> dict:
    """Scores the reference ``policy`` on the 16 scoring episodes; its record (updated with
    ``extra``), skipped if it exists."""
    record_path = out / f"{name}.json"
    if record_path.exists():
        return json.loads(record_path.read_text())
    run_dir = work / name
    work.mkdir(parents=True, exist_ok=True)
    if CODE == LIBRARY:  # this library: in this process (a fresh one per reference costs more)
        from itdt_rl.evaluate import evaluate
        scored = evaluate(policy, env_mapping(overrides), 16, 12345, run_dir,
                          plot_trajectories=False)
    else:
        _run(["-m", "itdt_rl.evaluate", f"policy={policy}", "episodes=16", "seed=12345",
              "plot_trajectories=false", f"hydra.run.dir={run_dir}", *overrides],
             work / f"{name}.eval.log")
        scored = json.loads((run_dir / "summary.json").read_text())
    record = {
        "figure": figure, "name": name, "policy": policy, "overrides": overrides,
        "commit": _commit(), "episodes": scored["episodes"], "seed": scored["seed"],
        "env": scored["env"], "wall_seconds": round(scored["wall_time_s"], 1),
        "solver": scored.get("solver"),
        "score": {k: v for k, v in scored.items() if k.endswith(("_mean", "_std", "_ci95"))},
        **({"transfer": scored["transfer"]} if scored.get("transfer") else {}),
        **(extra or {}),
    }
    record_path.write_text(json.dumps(record, indent=1) + "\n")
    return record


def zero_shot_one(figure: str, algo: str, seed: int, overrides: list[str], tag: str,
                  work: Path) -> dict:
    """Scores Fig. 4a's ``algo`` seed ``seed`` policy file zero-shot at the env of
    ``overrides``; its record in ``docs/results/<figure>/zero_shot/``, with the source
    run's learner (commit) and budget, so that the page names them."""
    runs = ROOT / "docs" / "results" / "fig4a" / "runs"
    source, policy = runs / f"{algo}_seed{seed}.json", runs / f"{algo}_seed{seed}.policy.pt"
    if not source.is_file() or not policy.is_file():
        raise SystemExit(f"no Fig. 4a policy {str(policy)!r} (and its record) to score zero-shot")
    src = json.loads(source.read_text())
    out = ROOT / "docs" / "results" / figure / "zero_shot"
    out.mkdir(parents=True, exist_ok=True)
    extra = {"algo": algo, "seed": seed, "overrides": [*overrides, ZERO_SHOT],
             "source": str(policy.relative_to(ROOT)), "scored_with": _commit(),
             "commit": src["commit"], **{k: src[k] for k in ("frames", "updates", "wall_minutes")}}
    return reference_one(figure, str(policy), overrides, f"{algo}_seed{seed}{tag}",
                         work / "zero_shot", out, extra)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("figure")
    parser.add_argument("--algos", nargs="+", default=["su_hatd3"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--frames", type=int, default=FRAMES)
    parser.add_argument("--tag", default="", help="appended to each record's name")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--at", default=None,
                        help="train with the library at this commit (default: the working tree)")
    parser.add_argument("--work", type=Path, default=ROOT / "outputs" / "results")
    parser.add_argument("--references", nargs="+", default=None, metavar="POLICY",
                        help="score these reference policies instead of training")
    parser.add_argument("--zero-shot", action="store_true",
                        help="score Fig. 4a's policy files of --algos and --seeds at the env "
                             "overrides instead of training (no --at: this tree's evaluate)")
    parser.add_argument("--point", nargs="+", action="append", default=None,
                        metavar="TAG OVERRIDE",
                        help="with --zero-shot: a grid point, its tag and its env.* overrides "
                             "(repeatable; instead of --tag and the overrides after --)")
    parser.add_argument("--warm-from", choices=["fig4a"], default=None,
                        help="start each run from Fig. 4a's policy file of the same algorithm "
                             "and seed (train.init_from; the learner at --at must have it)")
    parser.add_argument("--warm-tag", default="", metavar="TAG",
                        help="with --warm-from: the source runs' tag (_per_task: the runs "
                             "trained under that reading)")
    parser.add_argument("overrides", nargs="*", help="train overrides, after --")
    argv = list(sys.argv[1:] if argv is None else argv)
    # what follows "--" is overrides (argparse alone cannot take them after options)
    cut = argv.index("--") if "--" in argv else len(argv)
    args = parser.parse_args(argv[:cut])
    args.overrides += argv[cut + 1:]
    global CODE
    if args.warm_tag and not args.warm_from:
        parser.error(f"--warm-tag {args.warm_tag!r} goes with --warm-from")
    if args.warm_from and (args.zero_shot or args.references):
        parser.error("--warm-from trains: not with --zero-shot or --references")
    if args.point is not None and not args.zero_shot:
        parser.error("--point goes with --zero-shot")
    if args.point is not None and (args.overrides or args.tag):
        parser.error(f"--point replaces --tag and the overrides after --, got --tag "
                     f"{args.tag!r} and {args.overrides}")
    if args.zero_shot:
        points = ([(p[0], p[1:]) for p in args.point] if args.point is not None
                  else [(args.tag, args.overrides)])
        bad = [o for _, overrides in points for o in overrides if not o.startswith("env.")]
        if bad or args.at is not None:
            parser.error(f"--zero-shot takes env.* overrides only and no --at, got {bad}")
        for tag, overrides in points:
            for seed in args.seeds:
                for algo in args.algos:
                    record = zero_shot_one(args.figure, algo, seed, overrides, tag,
                                           args.work / args.figure)
                    print(f"{record['name']} zero-shot: {record['score']['utility_mean']:+.1f} "
                          "per slot", flush=True)
        return
    if args.at is not None:
        CODE = checkout(args.at, args.work)
    if args.references:
        bad = [o for o in args.overrides if not o.startswith("env.")]
        if bad:
            parser.error(f"a reference takes env.* overrides only, got {bad}")
        out = ROOT / "docs" / "results" / args.figure / "references"
        out.mkdir(parents=True, exist_ok=True)
        work = args.work / args.figure / "references"
        work.mkdir(parents=True, exist_ok=True)
        for policy in args.references:  # one at a time
            name = f"{policy}{args.tag}"
            record = reference_one(args.figure, policy, args.overrides, name, work, out)
            print(f"{name}: {record['score']['utility_mean']:+.1f} per slot "
                  f"({record['wall_seconds']:.0f} s)", flush=True)
        return
    out = ROOT / "docs" / "results" / args.figure / "runs"
    out.mkdir(parents=True, exist_ok=True)
    commits = {json.loads(p.read_text())["commit"] for p in out.glob("*.json")}
    if commits and commits != {_commit()}:
        raise SystemExit(f"{out} holds records of commit(s) {sorted(commits)}, this code is "
                         f"{_commit()}: pass --at with theirs, or write to another figure name")
    # every source is checked before the first run starts
    warm = {(a, s): warm_source(a, s, args.warm_tag) for s in args.seeds for a in args.algos
            } if args.warm_from else {}
    if warm and "init_from" not in (CODE / "itdt_rl" / "training" / "config.py").read_text():
        raise SystemExit(f"--warm-from: the learner at {_commit()[:7]} has no train.init_from "
                         "(from commit 1ab3af9 on)")
    work = args.work / args.figure
    work.mkdir(parents=True, exist_ok=True)
    # seed-major order: a campaign cut short still has the same seeds of every algorithm
    jobs = [(a, s) for s in args.seeds for a in args.algos]

    def one(job):
        algo, seed = job
        name = f"{algo}_seed{seed}{args.tag}"
        record = run_one(args.figure, algo, seed, args.frames, args.overrides, name, work, out,
                         warm=warm.get(job))
        print(f"{name}: {record['score']['utility_mean']:+.1f} per slot", flush=True)
        return record

    with ThreadPoolExecutor(args.jobs) as pool:
        list(pool.map(one, jobs))


if __name__ == "__main__":
    main()
