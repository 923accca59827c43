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
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from itdt_rl.reporting.campaign import Campaign, check_arguments
from itdt_rl.reporting.learner import Learner, checkout
from itdt_rl.reporting.record_fields import check_one_learner

ROOT = Path(__file__).resolve().parents[1]
#: The release budget in frames: the 27-minute default run's 250 iterations on one core.
FRAMES = 800_000
#: The library this process imports (its tree's): it learns unless ``--at`` names a commit.
LIBRARY = ROOT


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
    try:
        check_arguments(args)
    except ValueError as error:
        parser.error(str(error))
    # this tree's library (references scored in this process), or a worktree of --at's
    learner = (Learner(LIBRARY, in_process=True) if args.at is None
               else Learner(checkout(args.at, args.work, ROOT)))
    campaign = Campaign(ROOT, learner)
    if args.zero_shot:
        points = ([(p[0], p[1:]) for p in args.point] if args.point is not None
                  else [(args.tag, args.overrides)])
        for tag, overrides in points:
            for seed in args.seeds:
                for algo in args.algos:
                    record = campaign.zero_shot_one(args.figure, algo, seed, overrides, tag,
                                                    args.work / args.figure)
                    print(f"{record['name']} zero-shot: {record['score']['utility_mean']:+.1f} "
                          "per slot", flush=True)
        return
    if args.references:
        out = ROOT / "docs" / "results" / args.figure / "references"
        out.mkdir(parents=True, exist_ok=True)
        work = args.work / args.figure / "references"
        work.mkdir(parents=True, exist_ok=True)
        for policy in args.references:  # one at a time
            name = f"{policy}{args.tag}"
            record = campaign.reference_one(args.figure, policy, args.overrides, name, work, out)
            print(f"{name}: {record['score']['utility_mean']:+.1f} per slot "
                  f"({record['wall_seconds']:.0f} s)", flush=True)
        return
    out = ROOT / "docs" / "results" / args.figure / "runs"
    out.mkdir(parents=True, exist_ok=True)
    check_one_learner(str(out), {json.loads(p.read_text())["commit"] for p in out.glob("*.json")},
                      learner.commit())
    # every source is checked before the first run starts
    warm = {(a, s): campaign.warm_source(a, s, args.warm_tag) for s in args.seeds
            for a in args.algos} if args.warm_from else {}
    if warm and "init_from" not in (learner.code / "itdt_rl" / "training" / "config.py").read_text():
        raise SystemExit(f"--warm-from: the learner at {learner.commit()[:7]} has no "
                         "train.init_from (from commit 1ab3af9 on)")
    work = args.work / args.figure
    work.mkdir(parents=True, exist_ok=True)
    # seed-major order: a campaign cut short still has the same seeds of every algorithm
    jobs = [(a, s) for s in args.seeds for a in args.algos]

    def one(job):
        algo, seed = job
        name = f"{algo}_seed{seed}{args.tag}"
        record = campaign.run_one(args.figure, algo, seed, args.frames, args.overrides, name,
                                  work, out, warm=warm.get(job))
        print(f"{name}: {record['score']['utility_mean']:+.1f} per slot", flush=True)
        return record

    with ThreadPoolExecutor(args.jobs) as pool:
        list(pool.map(one, jobs))


if __name__ == "__main__":
    main()
