"""One policy at every scale: a trained set-based policy scored zero-shot, and after a
short warm-started run, at each N and R of a grid, against that scale's references.

For each (N, R): the random, greedy and per-slot optimum references and the policy's
zero-shot score on the 16 scoring episodes (``python -m itdt_rl.evaluate``, seed 12345);
with ``--minutes``, also a run of that many minutes warm-started from the policy
(``train.init_from``, one core) and its score. Each result is cached as a JSON file under
``--out`` (a rerun skips what exists) and the table is written to ``transfer.md`` and
``transfer.json``. A reference that the results page has already scored at that scale
(a record of ``scripts/results_runs.py --references`` under ``--stored-references``, on
the same 16 episodes at the default scenario but N and R) is read from that record
instead of being scored again: the exact optimum takes minutes to hours a scale.

    python benchmarks/transfer.py docs/results/fig4a/runs/su_hatd3_seed0.policy.pt
    python benchmarks/transfer.py <run dir> --uavs 3 5 10 --sensors 20 40 80 --minutes 5
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

from learning import score

from itdt_rl.envs import ITDTConfig
from itdt_rl.metrics import SCORING_SEED
from itdt_rl.utils.markdown import markdown_table

REFERENCES = ("random", "greedy", "optimum")


def _evaluate(policy: str, out: Path, n: int, r: int) -> dict:
    if not (out / "summary.json").exists():
        with out.with_suffix(".log").open("w") as log:
            subprocess.run([sys.executable, "-m", "itdt_rl.evaluate", f"policy={policy}",
                            "episodes=16", "seed=12345", "plot_trajectories=false",
                            f"env.num_uavs={n}", f"env.num_sensors={r}", f"hydra.run.dir={out}"],
                           check=True, stdout=log, stderr=subprocess.STDOUT)
    return json.loads((out / "summary.json").read_text())


def stored_reference(folder: Path, policy: str, n: int, r: int) -> float | None:
    """The utility per slot of ``policy`` from a reference record under ``folder``
    (``<figure>/references/<policy>*.json``) scored on the 16 scoring episodes at the
    default scenario with ``N = n`` and ``R = r`` (every other ``env`` value the
    default's), or None if there is none."""
    want = json.loads(json.dumps(asdict(ITDTConfig(num_uavs=n, num_sensors=r))))
    for path in sorted(folder.glob(f"*/references/{policy}*.json")):
        record = json.loads(path.read_text())
        if (record.get("policy"), record.get("episodes"), record.get("seed"),
                record.get("env")) == (policy, 16, SCORING_SEED, want):
            return record["score"]["utility_mean"]
    return None


def _warm_started(policy: str, out: Path, n: int, r: int, minutes: float, seed: int) -> str:
    run_dir = out / f"warm_N{n}_R{r}_{minutes:g}min_seed{seed}"
    if not (run_dir / "summary.json").exists():
        with run_dir.with_suffix(".log").open("w") as log:
            subprocess.run([sys.executable, "-m", "itdt_rl.train", f"train.init_from={policy}",
                            f"env.num_uavs={n}", f"env.num_sensors={r}", f"seed={seed}",
                            "train.threads=1", "train.progress=false",
                            f"train.max_minutes={minutes}", f"hydra.run.dir={run_dir}"],
                           check=True, stdout=log, stderr=subprocess.STDOUT)
    return str(run_dir)


def _cell(column: str, value) -> str:
    if value is None:
        return "not run"
    if isinstance(value, float):
        return f"{value:.2f}" if "score" in column else f"{value:+.1f}"
    return str(value)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", help="a run directory, checkpoint or policy file")
    parser.add_argument("--uavs", type=int, nargs="+", default=[3, 5, 10])
    parser.add_argument("--sensors", type=int, nargs="+", default=[20, 40, 80])
    parser.add_argument("--minutes", type=float, default=None,
                        help="also a warm-started run of this many minutes per scale")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--references", nargs="+", default=list(REFERENCES), choices=REFERENCES,
                        help="the references to score at each scale (the optimum costs minutes "
                             "a scale at R=40 and about half an hour at R=80); one that an "
                             "earlier call scored is read from --out all the same")
    parser.add_argument("--stored-references", type=Path, default=Path("docs/results"),
                        metavar="DIR", help="read a reference from the results page's records "
                                            "here when one matches the scale")
    parser.add_argument("--out", type=Path, default=Path("outputs/benchmarks/transfer"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for n in args.uavs:
        for r in args.sensors:
            refs = {}
            for name in REFERENCES:
                cached = args.out / f"ref_{name}_N{n}_R{r}"
                stored = (None if (cached / "summary.json").exists()
                          else stored_reference(args.stored_references, name, n, r))
                if stored is not None:
                    refs[name] = stored
                elif name in args.references or (cached / "summary.json").exists():
                    refs[name] = _evaluate(name, cached, n, r)["utility_mean"]
            zero = _evaluate(args.policy, args.out / f"zero_shot_N{n}_R{r}", n, r)["utility_mean"]
            row = {"num_uavs": n, "num_sensors": r, **{k: refs.get(k) for k in REFERENCES},
                   "zero_shot": zero, "zero_shot_minus_greedy": zero - refs["greedy"]}
            if "optimum" in refs:
                row.update({"zero_shot_score": score(zero, refs),
                            "greedy_score": score(refs["greedy"], refs)})
            if args.minutes is not None:
                run = _warm_started(args.policy, args.out, n, r, args.minutes, args.seed)
                warm = _evaluate(run, args.out / f"warm_N{n}_R{r}_score", n, r)["utility_mean"]
                row.update({"warm_minutes": args.minutes, "warm": warm,
                            "warm_minus_greedy": warm - refs["greedy"]})
                if "optimum" in refs:
                    row["warm_score"] = score(warm, refs)
            rows.append(row)
            print(json.dumps(row), flush=True)
    cols = ["num_uavs", "num_sensors", *REFERENCES, "zero_shot", "zero_shot_minus_greedy",
            "zero_shot_score", "greedy_score"]
    if args.minutes is not None:
        cols += ["warm", "warm_minus_greedy", "warm_score"]
    lines = [f"policy {args.policy}; utility per slot on the 16 scoring episodes (seed 12345)", "",
             markdown_table(cols, ([_cell(c, row.get(c)) for c in cols] for row in rows))]
    (args.out / "transfer.md").write_text("\n".join(lines) + "\n")
    (args.out / "transfer.json").write_text(json.dumps({"policy": args.policy, "rows": rows}, indent=1))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
