"""Which lever makes the learner learn, and which makes it learn sooner? Sets of variants
of SU-HATD3, each trained for the same wall-clock budget on the same seeds.

Every variant is SU-HATD3 trained for ``train.max_minutes`` (one core per run), then
scored by ``python -m itdt_rl.evaluate`` on the 16 seeded scoring episodes (see
``benchmarks/learning.py``, whose train-and-score step this reuses). The table gives, per
variant, the mean utility per slot with its 95% confidence half-width over seeds (Student
t), the optimality score ``(J - J_random) / (J_optimum - J_random)`` of that mean, the
mean updates and wall clock, and, with ``--validation-references``, how far each seed's
delivered score lies from its best validation score (the stability target: within 0.05).

Two sets (``--set``):

- ``ablation`` (5 minutes a run by default): the paper-literal learner
  (``+preset=paper_literal``: flat networks, shared reward, tanh scores, last iterate)
  with one part switched to the default's choice, and the defaults. The per-UAV value
  heads need the pooled critic, so that row has both.
- ``levers`` (13.5 minutes, the "faster" target's budget): the defaults with one lever
  on the time to a good policy changed, each alone, and together. The learning-rate
  decay's horizon is in updates (``algo.updater.lr_decay_updates``): the mean updates
  that the ``defaults`` runs made in the same budget on this machine (run them first),
  or ``--lr-decay-updates``.

Usage::

    python benchmarks/ablation.py --minutes 5                 # every ablation variant, seeds 0 1 2
    python benchmarks/ablation.py --variants paper_literal defaults --seeds 0
    python benchmarks/ablation.py --set levers --validation-references docs/results/fig4a/references_validation
    python benchmarks/ablation.py commands --minutes 5 > runs.txt   # one run per line:
    xargs -P 2 -I{} sh -c {} < runs.txt                            # ... in any scheduler
    python benchmarks/ablation.py table --out outputs/benchmarks/ablation

A (variant, seed) whose record exists under ``--out`` is not run again: a campaign cut
short is continued by the same command.
"""
from __future__ import annotations

import argparse
import json
import shlex
import shutil
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict
from pathlib import Path

from learning import (  # benchmarks/ is the script's folder
    reference_utilities,
    score,
    train_and_score,
    validation_references,
)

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
ABLATION: dict[str, tuple[str, list[str]]] = {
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

#: Stands for the learning-rate decay's horizon in updates (``--lr-decay-updates``).
HORIZON = "{lr_decay_updates}"
SMALL_BATCH = ["replay.batch_size=128"]
HALF_UPDATES = ["train.updates_per_iteration=32"]
FEWER_ACTOR_ROUNDS = ["algo.updater.policy_delay=4"]
CLONE = ["train.clone_from=greedy"]
#: The exact per-slot optimum's decisions on one episode in 16 environments (800 frames:
#: about 3 minutes of solver and fit on one core at N=5, R=40, inside the budget).
CLONE_OPTIMUM = ["train.clone_from=optimum", "train.clone_frames=800", "train.clone_envs=16"]
CRITIC_FIRST = ["algo.updater.critic_warmup_updates=1000"]
#: The optimum's clone, critics first, then TD3+BC: the library's preset, named, so the
#: benchmark's rows and ``itdt_rl/conf/preset/clone_optimum_bc.yaml`` are one learner.
CLONE_OPTIMUM_BC = ["+preset=clone_optimum_bc"]

#: The levers on the time to a good policy, on the defaults (same layout as ABLATION).
LEVERS: dict[str, tuple[str, list[str]]] = {
    "defaults": ("the defaults", []),
    "batch_128": ("batch 128 instead of 256 (1.3x faster an update)", SMALL_BATCH),
    "half_updates": ("32 updates an iteration instead of 64 (half the update-to-data ratio)",
                     HALF_UPDATES),
    "policy_delay_4": ("an actor round every 4 critic updates, not 2", FEWER_ACTOR_ROUNDS),
    "lr_cosine": (("the rates decay (cosine) to 0.1 of their start over the updates the "
                   "defaults make in the budget"),
                  ["algo.updater.lr_decay=cosine", f"algo.updater.lr_decay_updates={HORIZON}"]),
    "weak_prior": ("the sensors' distance prior at 12 instead of 20",
                   ["model.distance_prior=12"]),
    "compiled": ("torch.compile on the forwards that need no gradient (1.1x an update)",
                 ["train.compile=true"]),
    "clone_greedy": ("the actors first fitted to greedy's decisions (beyond the paper)", CLONE),
    "clone_critic_first": (("the greedy clone, its first 1,000 updates training the critics "
                            "alone (beyond the paper)"),
                           CLONE + CRITIC_FIRST),
    "clone_optimum": (("the actors first fitted to the per-slot optimum's decisions on 800 "
                       "frames (beyond the paper)"), CLONE_OPTIMUM),
    "clone_optimum_critic_first": (("the optimum's clone, its first 1,000 updates training "
                                    "the critics alone (beyond the paper)"),
                                   CLONE_OPTIMUM + CRITIC_FIRST),
    "clone_optimum_bc": (("the optimum's clone, critics first, then TD3+BC's actor loss "
                          "(alpha 2.5) on its frames (beyond the paper)"),
                         CLONE_OPTIMUM_BC),
    "together": (("the optimum's clone with TD3+BC, batch 128 and the compiled forwards: the "
                  "levers that buy updates a minute without lowering the validation curve "
                  "per update (beyond the paper)"),
                 CLONE_OPTIMUM_BC + SMALL_BATCH + ["train.compile=true"]),
}

#: --set: its variants and its default budget in minutes.
SETS: dict[str, tuple[dict[str, tuple[str, list[str]]], float]] = {
    "ablation": (ABLATION, 5.0), "levers": (LEVERS, 13.5)}


def run_one(variant: str, seed: int, minutes: float, out: Path, episodes: int,
            variants: dict = ABLATION, horizon: int | None = None) -> dict:
    """Trains and scores one (variant, seed); writes and returns its record (an existing
    record is returned as it is, so a campaign adds up across calls). ``horizon`` fills
    the learning-rate decay's horizon (:data:`HORIZON`) where a variant has it."""
    root = out / variant
    if (root / f"seed{seed}.json").exists():
        return json.loads((root / f"seed{seed}.json").read_text())
    shutil.rmtree(root / f"su_hatd3_seed{seed}", ignore_errors=True)  # an interrupted run
    root.mkdir(parents=True, exist_ok=True)
    overrides = [o.replace(HORIZON, str(horizon)) for o in variants[variant][1]]
    record = train_and_score("su_hatd3", seed, minutes, root, episodes, overrides)
    record["variant"] = variant
    (root / f"seed{seed}.json").write_text(json.dumps(record, indent=2))
    return record


def decay_horizon(out: Path, given: int | None) -> int:
    """The learning-rate decay's horizon: ``given``, else the mean updates of the finished
    ``defaults`` runs under ``out`` (what the defaults make in the budget on this
    machine); a SystemExit if neither is there."""
    if given is not None:
        if given < 1:
            raise SystemExit(f"--lr-decay-updates must be a positive integer, got {given}")
        return given
    updates = [json.loads(p.read_text())["updates"]
               for p in sorted((out / "defaults").glob("seed*.json"))]
    if not updates:
        raise SystemExit(f"lr_cosine decays over the updates of the defaults' runs, and {out} "
                         "has none: run --variants defaults first, or pass --lr-decay-updates")
    return round(sum(updates) / len(updates))


def references(out: Path, episodes: int) -> dict[str, float]:
    """The references' utility per slot on the evaluation episodes (cached in ``out``)."""
    cache = out / "references.json"
    if cache.exists():
        return json.loads(cache.read_text())
    print(f"scoring random, greedy and the optimum on the {episodes} scoring episodes into "
          f"{out} (minutes: the optimum solves a MILP per slot); cached in {cache}",
          file=sys.stderr)
    refs = reference_utilities(out, episodes, [])
    cache.write_text(json.dumps(refs, indent=2))
    return refs


def delivered_minus_best(records: list[dict], refs: dict[str, float],
                         validation_refs: dict[str, float]) -> list[float]:
    """Per record, its delivered score (scoring episodes) minus its best validation score
    (the validation episodes' references); records without a best evaluation are left out."""
    return [score(r["utility"], refs) - score(r["best_validation_utility"], validation_refs)
            for r in records if r.get("best_validation_utility") is not None]


def table(out: Path, minutes: float | None, episodes: int, variant_set: str = "ablation",
          validation_refs: dict[str, float] | None = None) -> str:
    """The table of every finished run of ``variant_set`` under ``out`` (markdown, also
    written to ``<out>/<variant_set>.md``); with ``validation_refs``, a column of each
    seed's delivered minus best validation score."""
    variants = SETS[variant_set][0]
    refs = references(out, episodes)
    budget = f"{minutes:g} min of training per run, " if minutes else ""
    columns = ["variant", "what", "seeds", "utility per slot (mean +- 95% CI)", "per seed",
               "score", "updates", "wall (min)"]
    if validation_refs:
        columns.append("delivered - best validation score (per seed)")
    lines = [f"SU-HATD3, {budget}utility per slot on {episodes} seeded episodes",
             "", markdown_header(columns)]
    for name, (what, _) in variants.items():
        records = [json.loads(p.read_text()) for p in sorted((out / name).glob("seed*.json"))]
        if not records:
            continue
        utilities = [r["utility"] for r in records]
        mean, half, n = mean_ci(utilities)
        per_seed = ", ".join(f"{u:+.0f}" for u in utilities)
        wall = sum(r["wall_minutes"] for r in records) / n
        updates = [r["updates"] for r in records if "updates" in r]
        ci = f"+- {half:.0f}" if n > 1 else ""
        row = [name, what, n, f"{mean:+.0f} {ci}", per_seed, f"{score(mean, refs):.3f}",
               f"{sum(updates) / len(updates):,.0f}" if updates else "", f"{wall:.1f}"]
        if validation_refs:
            row.append(", ".join(f"{d:+.3f}" for d in
                                 delivered_minus_best(records, refs, validation_refs)))
        lines.append(markdown_row(row))
    for name, utility in refs.items():
        blank = [""] * (len(columns) - 6)
        lines.append(markdown_row([name, "reference", "", f"{utility:+.1f}", "",
                                   f"{score(utility, refs):.3f}", *blank]))
    text = "\n".join(lines)
    (out / f"{variant_set}.md").write_text(text + "\n")
    return text


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", nargs="?", default="all", choices=("all", "run", "commands",
                                                                     "table"))
    parser.add_argument("--set", dest="variant_set", default="ablation", choices=list(SETS))
    parser.add_argument("--variants", nargs="+", default=None,
                        help="the set's variants to run (default: all of them)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--minutes", type=float, default=None,
                        help="train.max_minutes per run (default: the set's, 5 or 13.5)")
    parser.add_argument("--jobs", type=int, default=2, help="runs at once (one core each)")
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--out", type=Path, default=None,
                        help="default: outputs/benchmarks/<set>")
    parser.add_argument("--validation-references", type=Path, default=None, metavar="DIR",
                        help="the references on the validation episodes (the runs' "
                             "train.eval_seed), read from or scored into these records")
    parser.add_argument("--validation-seed", type=int, default=777,
                        help="the runs' train.eval_seed (the default's)")
    parser.add_argument("--lr-decay-updates", type=int, default=None, metavar="N",
                        help="lr_cosine's horizon (default: the mean updates of the finished "
                             "defaults runs under --out)")
    args = parser.parse_args(argv)
    variants, default_minutes = SETS[args.variant_set]
    names = args.variants or list(variants)
    unknown = [v for v in names if v not in variants]
    if unknown:
        parser.error(f"unknown variant(s) {unknown} of --set {args.variant_set}; "
                     f"known: {list(variants)}")
    minutes = default_minutes if args.minutes is None else args.minutes
    if not minutes > 0:
        parser.error(f"--minutes must be positive, got {minutes:g}")
    out = args.out or Path("outputs/benchmarks") / args.variant_set
    needs_horizon = args.action in ("all", "run", "commands") and any(
        any(HORIZON in o for o in variants[v][1]) for v in names)
    horizon = decay_horizon(out, args.lr_decay_updates) if needs_horizon else None
    if args.action == "commands":
        for variant in names:
            for seed in args.seeds:
                print(shlex.join([sys.executable, __file__, "run", "--set", args.variant_set,
                                  "--variants", variant, "--seeds", str(seed),
                                  "--minutes", f"{minutes:g}", "--episodes", str(args.episodes),
                                  "--out", str(out),
                                  *(["--lr-decay-updates", str(horizon)] if horizon else [])]))
        return
    out.mkdir(parents=True, exist_ok=True)
    # read (and checked against these episodes) before any run starts
    validation = (validation_references(args.validation_references, args.episodes,
                                        args.validation_seed, [])
                  if args.validation_references and args.action != "run" else None)
    if args.action in ("all", "run"):
        start = time.perf_counter()
        pairs = [(v, s) for v in names for s in args.seeds]
        with ThreadPoolExecutor(args.jobs) as pool:
            list(pool.map(lambda p: run_one(*p, minutes, out, args.episodes, variants, horizon),
                          pairs))
        print(f"{len(pairs)} runs in {(time.perf_counter() - start) / 60:.1f} min")
    if args.action in ("all", "table"):
        print(table(out, minutes, args.episodes, args.variant_set, validation))


if __name__ == "__main__":
    main()
