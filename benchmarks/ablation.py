"""Which lever makes the learner learn? The paper-literal learner, each lever alone, the defaults.

Every variant is SU-HATD3 trained for the same wall-clock budget (``train.max_minutes``,
one core per run) on the same seeds, then scored by ``python -m itdt_rl.evaluate`` on
the 16 seeded evaluation episodes (see ``benchmarks/learning.py``, whose train-and-score
step this reuses). The table gives, per variant, the mean utility per slot with its 95%
confidence half-width over seeds (Student t), the optimality score
``(J - J_random) / (J_optimum - J_random)`` of that mean, and the mean wall clock.

A lever "alone" is the paper-literal learner (``+preset=paper_literal``: flat networks,
shared reward, tanh scores, last iterate) with that one part switched to the default's
choice. The per-UAV value heads need the pooled critic, so that row has both.

Usage::

    python benchmarks/ablation.py --minutes 5                 # every variant, seeds 0 1 2
    python benchmarks/ablation.py --variants paper_literal defaults --seeds 0
    python benchmarks/ablation.py commands --minutes 5 > runs.txt   # one run per line:
    xargs -P 2 -I{} sh -c {} < runs.txt                            # ... in any scheduler
    python benchmarks/ablation.py table --out outputs/benchmarks/ablation
"""
from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from learning import reference_utilities, score, train_and_score

from itdt_rl.modules import ModelConfig
from itdt_rl.plotting.aggregate import mean_ci
from itdt_rl.utils.markdown import markdown_header, markdown_row


def default_model(*keys: str) -> list[str]:
    """Overrides that set ``model.<key>`` back to its default (read from ModelConfig,
    the one place it is written), over the paper-literal preset.

    Examples:
        >>> default_model("critic", "critic_cells")
        ['model.critic=pooled', 'model.critic_cells=[64,64]']
    """
    defaults = asdict(ModelConfig())
    written = {k: v if isinstance(v, str) else json.dumps(v).replace(" ", "")
               for k, v in defaults.items()}
    return [f"model.{k}={written[k]}" for k in keys]


PAPER = ["+preset=paper_literal"]
POOLED = default_model("critic", "critic_cells", "pair_cells", "offloading_temperature")
STRUCTURED_ACTORS = default_model("sensor_actor", "uav_actor", "actor_cells",
                                  "sensor_actor_cells", "distance_prior", "centroid_prior")

#: name -> (what it is, train overrides). Order = the table's rows.
VARIANTS: dict[str, tuple[str, list[str]]] = {
    "paper_literal": ("flat actors and critics, shared reward, tanh scores, last iterate",
                      PAPER),
    "pooled_critic": ("+ the pooled critic (shared reward)", PAPER + POOLED),
    "per_uav_heads": ("+ the pooled critic with per-UAV heads on the reward shares",
                      PAPER + POOLED + ["algo.objective.reward=per_uav"]),
    "structured_actors": ("+ per-UAV score and per-sensor step actors with their priors",
                          PAPER + STRUCTURED_ACTORS),
    "gumbel": ("+ Gumbel offloading exploration", PAPER + ["model.offloading_head=gumbel"]),
    "polyak_policy": ("+ the Polyak-averaged delivered policy",
                      PAPER + ["train.eval_policy=target"]),
    "defaults": ("the defaults: every lever", []),
}


def run_one(variant: str, seed: int, minutes: float, out: Path, episodes: int) -> dict:
    """Trains and scores one (variant, seed); writes and returns its record."""
    root = out / variant
    root.mkdir(parents=True, exist_ok=True)
    record = train_and_score("su_hatd3", seed, minutes, root, episodes, VARIANTS[variant][1])
    record["variant"] = variant
    (root / f"seed{seed}.json").write_text(json.dumps(record, indent=2))
    return record


def references(out: Path, episodes: int) -> dict[str, float]:
    """The references' utility per slot on the evaluation episodes (cached in ``out``)."""
    cache = out / "references.json"
    if cache.exists():
        return json.loads(cache.read_text())
    refs = reference_utilities(out, episodes, [])
    cache.write_text(json.dumps(refs, indent=2))
    return refs


def table(out: Path, minutes: float | None, episodes: int) -> str:
    """The ablation table of every finished run under ``out`` (markdown)."""
    refs = references(out, episodes)
    budget = f"{minutes:g} min of training per run, " if minutes else ""
    lines = [f"SU-HATD3, {budget}utility per slot on {episodes} seeded episodes",
             "", markdown_header(["variant", "what", "seeds", "utility per slot (mean +- 95% CI)",
                                  "per seed", "score", "wall (min)"])]
    for name, (what, _) in VARIANTS.items():
        records = [json.loads(p.read_text()) for p in sorted((out / name).glob("seed*.json"))]
        if not records:
            continue
        utilities = [r["utility"] for r in records]
        mean, half, n = mean_ci(utilities)
        per_seed = ", ".join(f"{u:+.0f}" for u in utilities)
        wall = sum(r["wall_minutes"] for r in records) / n
        ci = f"+- {half:.0f}" if n > 1 else ""
        lines.append(markdown_row([name, what, n, f"{mean:+.0f} {ci}", per_seed,
                                   f"{score(mean, refs):.3f}", f"{wall:.1f}"]))
    for name, utility in refs.items():
        lines.append(markdown_row([name, "reference", "", f"{utility:+.1f}", "",
                                   f"{score(utility, refs):.3f}", ""]))
    text = "\n".join(lines)
    (out / "ablation.md").write_text(text + "\n")
    return text


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", nargs="?", default="all", choices=("all", "run", "commands",
                                                                     "table"))
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--minutes", type=float, default=5.0, help="train.max_minutes per run")
    parser.add_argument("--jobs", type=int, default=2, help="runs at once (one core each)")
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--out", type=Path, default=Path("outputs/benchmarks/ablation"))
    args = parser.parse_args(argv)
    unknown = [v for v in args.variants if v not in VARIANTS]
    if unknown:
        parser.error(f"unknown variant(s) {unknown}; known: {list(VARIANTS)}")
    if args.action == "commands":
        for variant in args.variants:
            for seed in args.seeds:
                print(shlex.join([sys.executable, __file__, "run", "--variants", variant,
                                  "--seeds", str(seed), "--minutes", f"{args.minutes:g}",
                                  "--episodes", str(args.episodes), "--out", str(args.out)]))
        return
    args.out.mkdir(parents=True, exist_ok=True)
    if args.action in ("all", "run"):
        start = time.perf_counter()
        pairs = [(v, s) for v in args.variants for s in args.seeds]
        with ThreadPoolExecutor(args.jobs) as pool:
            list(pool.map(lambda p: run_one(*p, args.minutes, args.out, args.episodes), pairs))
        print(f"{len(pairs)} runs in {(time.perf_counter() - start) / 60:.1f} min")
    if args.action in ("all", "table"):
        print(table(args.out, args.minutes, args.episodes))


if __name__ == "__main__":
    main()
