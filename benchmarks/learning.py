"""Does a learner learn? Train with a wall-clock budget, then score as a user would.

For each seed, ``python -m itdt_rl.train`` runs with ``train.max_minutes`` (one core per
run, ``--jobs`` runs at once), then ``python -m itdt_rl.evaluate policy=<run dir>`` scores
the trained policy on the seeded evaluation episodes, next to the random, greedy and
per-slot optimum references on the same episodes. It prints (and writes as
``<out>/learning.md`` and ``learning.json``) the utility per slot of each run and its
optimality score ``(J - J_random) / (J_optimum - J_random)`` (greedy: about 0.71 at
N=5, R=40).

Usage::

    python benchmarks/learning.py                              # SU-HATD3, seeds 0 1 2, 27 min
    python benchmarks/learning.py --minutes 10 --seeds 0 --algo matd3
    python benchmarks/learning.py --minutes 5 -- model=paper algo.objective.reward=shared
    python benchmarks/learning.py --minutes 13.5 --references docs/results/fig4a/references

``--references DIR`` reads the references' scores from the records of
``scripts/results_runs.py --references`` (``<DIR>/<policy>.json``, scored on the same 16
seeded episodes at the same scenario) instead of scoring them again (the optimum takes
minutes); a record of another scenario or episode set is refused.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from itdt_rl.metrics import SCORING_SEED
from itdt_rl.utils.markdown import markdown_header, markdown_row

REFERENCES = ("random", "greedy", "optimum")


def _run(args: list[str], log: Path) -> None:
    with log.open("w") as out:
        subprocess.run([sys.executable, *args], check=True, stdout=out, stderr=subprocess.STDOUT)


def evaluate(policy: str, out: Path, episodes: int, overrides: list[str]) -> dict:
    """Scores ``policy`` (a reference or a run directory) into ``out``; its summary."""
    _run(["-m", "itdt_rl.evaluate", f"policy={policy}", f"episodes={episodes}",
          "plot_trajectories=false", f"hydra.run.dir={out}", *overrides], out.with_suffix(".log"))
    return json.loads((out / "summary.json").read_text())


def reference_utilities(root: Path, episodes: int, overrides: list[str],
                        names: tuple[str, ...] = REFERENCES) -> dict[str, float]:
    """The references' utility per slot on the evaluation episodes, scored into ``root``."""
    return {name: evaluate(name, root / f"ref_{name}", episodes, overrides)["utility_mean"]
            for name in names}


def train_and_score(algo: str, seed: int, minutes: float, root: Path, episodes: int,
                    overrides: list[str]) -> dict:
    """One training run with a wall-clock budget, then its evaluation."""
    run_dir = root / f"{algo}_seed{seed}"
    start = time.perf_counter()
    _run(["-m", "itdt_rl.train", f"algo={algo}", f"seed={seed}", "train.threads=1",
          "train.progress=false", f"train.max_minutes={minutes}", f"hydra.run.dir={run_dir}",
          *overrides], root / f"{algo}_seed{seed}.log")
    wall = time.perf_counter() - start
    trained = json.loads((run_dir / "summary.json").read_text())
    scored = evaluate(str(run_dir), root / f"{algo}_seed{seed}_eval", episodes, [])
    curve = dict(_scalars(run_dir, "eval_utility"))
    return {"seed": seed, "wall_minutes": wall / 60, "frames": trained["frames"],
            "updates": trained["updates"], "iterations": trained["iterations"],
            "utility": scored["utility_mean"], "return": scored["return_mean"],
            "delivered_iteration": trained.get("delivered_iteration"),
            "best_iteration": trained.get("best_iteration"),
            # the validation utility (train.eval_seed's episodes) of the best evaluation
            "best_validation_utility": (curve.get(trained["best_iteration"])
                                        if trained.get("best_iteration") is not None else None),
            "final_validation_utility": curve[max(curve)] if curve else None}


def _scalars(run_dir: Path, name: str) -> list[tuple[int, float]]:
    rows = (run_dir / "csv" / "scalars" / f"{name}.csv").read_text().split()
    return [(int(a), float(b)) for a, b in (r.split(",") for r in rows)]


def _checked_utility(path: Path, episodes: int, seed: int, overrides: list[str]) -> float:
    """The utility per slot of the reference record at ``path``, refused unless it was
    scored on ``episodes`` episodes at ``seed`` with these ``env.*`` overrides."""
    record = json.loads(path.read_text())
    if (record["episodes"], record["seed"], sorted(record["overrides"])) != (
            episodes, seed, sorted(overrides)):
        raise SystemExit(f"{path}: {record['episodes']} episodes at seed {record['seed']} "
                         f"with {record['overrides']}, not {episodes} at {seed} with {overrides}")
    return record["score"]["utility_mean"]


def validation_references(folder: Path, episodes: int, seed: int,
                          overrides: list[str]) -> dict[str, float]:
    """The references' utility per slot on the validation episodes (the runs'
    ``train.eval_seed``), read from ``folder``'s records or scored into them."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in REFERENCES:
        path = folder / f"{name}.json"
        if not path.exists():
            scored = evaluate(name, Path(tempfile.mkdtemp()) / name, episodes,
                              [*overrides, f"seed={seed}"])
            path.write_text(json.dumps({
                "policy": name, "episodes": scored["episodes"], "seed": scored["seed"],
                "overrides": overrides, "wall_seconds": round(scored["wall_time_s"], 1),
                "score": {k: v for k, v in scored.items() if k.endswith(("_mean", "_ci95"))},
            }, indent=1) + "\n")
    return {name: _checked_utility(folder / f"{name}.json", episodes, seed, overrides)
            for name in REFERENCES}


def stored_references(folder: Path, episodes: int, overrides: list[str]) -> dict[str, float]:
    """The references' utility per slot from ``folder``'s records, checked to be of this
    scenario (its ``env.*`` overrides) and these episodes (at the scoring seed)."""
    missing = [n for n in REFERENCES if not (folder / f"{n}.json").exists()]
    if missing:
        raise SystemExit(f"--references {folder}: no {', '.join(f'{n}.json' for n in missing)}")
    return {name: _checked_utility(folder / f"{name}.json", episodes, SCORING_SEED, overrides)
            for name in REFERENCES}


def score(utility: float, refs: dict[str, float]) -> float:
    """The optimality score of a utility per slot (NaN without the optimum).

    Examples:
        >>> score(424.0, {"random": -880.0, "optimum": 950.0})
        0.7125...
        >>> score(424.0, {"random": -880.0, "greedy": 400.0})
        nan
    """
    if "optimum" not in refs or "random" not in refs:
        return float("nan")
    return (utility - refs["random"]) / (refs["optimum"] - refs["random"])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", default="su_hatd3")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--minutes", type=float, default=27.0,
                        help="training budget per run (train.max_minutes; the default run's)")
    parser.add_argument("--jobs", type=int, default=2, help="runs at once (one core each)")
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--out", type=Path, default=Path("outputs/benchmarks/learning"))
    parser.add_argument("--skip-optimum", action="store_true",
                        help="score random and greedy only (the optimum takes hours at N=10, "
                             "R=80); the optimality score is then not given")
    parser.add_argument("--references", type=Path, default=None, metavar="DIR",
                        help="read the references' scores from these records")
    parser.add_argument("--validation-references", type=Path, default=None, metavar="DIR",
                        help="the references on the validation episodes (train.eval_seed), "
                             "read from or scored into these records: the table then gives "
                             "each run's best validation score beside its delivered score")
    parser.add_argument("--validation-seed", type=int, default=777,
                        help="the runs' train.eval_seed (the default's)")
    parser.add_argument("overrides", nargs="*", help="train overrides, after --")
    args = parser.parse_args(argv)
    root = args.out / time.strftime("%Y-%m-%d_%H-%M-%S")
    root.mkdir(parents=True, exist_ok=True)
    env_overrides = [o for o in args.overrides if o.startswith("env.")]
    with ThreadPoolExecutor(args.jobs) as pool:
        runs = list(pool.map(
            lambda s: train_and_score(args.algo, s, args.minutes, root, args.episodes,
                                      args.overrides), args.seeds))
    refs = (stored_references(args.references, args.episodes, env_overrides) if args.references
            else reference_utilities(root, args.episodes, env_overrides,
                                     REFERENCES[:2] if args.skip_optimum else REFERENCES))
    val_refs = (validation_references(args.validation_references, args.episodes,
                                      args.validation_seed, env_overrides)
                if args.validation_references else None)
    lines = [f"{args.algo}, {args.minutes:g} min per run, overrides {args.overrides or 'none'}",
             "", markdown_header(["policy", "seed", "wall (min)", "iterations", "updates",
                                  "utility per slot", "score",
                                  "best validation score (iteration)", "delivered - best"])]
    for run in runs:
        run["score"] = score(run["utility"], refs)
        best = ["", ""]
        if val_refs and run["best_validation_utility"] is not None:
            run["best_validation_score"] = score(run["best_validation_utility"], val_refs)
            best = [f"{run['best_validation_score']:.3f} ({run['best_iteration']})",
                    f"{run['score'] - run['best_validation_score']:+.3f}"]
        lines.append(markdown_row([args.algo, run["seed"], f"{run['wall_minutes']:.1f}",
                                   run["iterations"], f"{run['updates']:,}",
                                   f"{run['utility']:+.1f}", f"{run['score']:.3f}", *best]))
    for name, utility in refs.items():
        lines.append(markdown_row([name, "", "", "", "", f"{utility:+.1f}",
                                   f"{score(utility, refs):.3f}", "", ""]))
    text = "\n".join(lines)
    print(text)
    (root / "learning.md").write_text(text + "\n")
    (root / "learning.json").write_text(json.dumps(
        {"runs": runs, "references": refs, "validation_references": val_refs}, indent=2))


if __name__ == "__main__":
    main()
