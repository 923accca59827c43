"""What can a sensor policy class hold? Distil the exact per-slot optimum into it, no RL.

The optimum's decisions are collected exactly as ``train.clone_from=optimum`` collects
them (:func:`~itdt_rl.training.behaviour_cloning.reference_rollouts`: ``D / T``
environments of the scenario for ``D`` frames, seeded by ``--data-seed``), solved once
per ``D`` and seed and cached on disk (``--cache``). The joint policy (the sensor actor
of the class under test, the default UAV actor) is fitted to them by the library's
behaviour-cloning losses (:func:`~itdt_rl.objectives.behaviour.behaviour_losses`:
cross-entropy of the sensors' scores to the optimum's UAV, squared error of the UAVs'
actions), with Adam on batches of 256 slots. Every ``--eval-every`` steps the policy is
scored on the 16 validation episodes (seed 777, as the trainer's evaluations); the
policy with the best validation utility is kept (early stopping: ``--patience``
evaluations without improvement end the fit). That policy is then scored on the 16
scoring episodes (seed 12345, exactly as ``python -m itdt_rl.evaluate`` seeds them),
which no choice here looks at.

Per class and ``D`` it reports: the score ``(J - J_random) / (J_optimum - J_random)``
(``J`` the utility per slot; at N=5, R=40 the references are -879.7 and +950.3), the
share of sensors choosing the optimum's UAV on the optimum's own scoring episodes (its
rollout solved once and cached), the penalty, nearest share and fidelity of the
distilled policy's scoring episodes, the sensor actor's parameter count and the fit time.

Usage::

    python benchmarks/distill.py                                   # every class, D = 800 8000
    python benchmarks/distill.py --classes per_uav --frames 8000   # the current class
    python benchmarks/distill.py --frames 32000 --out /tmp/distill

The solver runs on one thread; a first run at D = 8,000 spends about 5 minutes on it
(D = 32,000: about 20), later runs read the cache.
"""
from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from itdt_rl.baselines import make_baseline
from itdt_rl.baselines.heuristics import greedy_weights
from itdt_rl.baselines.optimum import slot_instances, steps_to_weights
from itdt_rl.baselines.slot_program import best_steps
from itdt_rl.envs import ITDTConfig
from itdt_rl.metrics import SCORING_SEED, VALIDATION_SEED, evaluate_policy
from itdt_rl.modules import JointPolicy, ModelConfig, actor_network, build_joint_policy
from itdt_rl.modules.builders import NETWORKS
from itdt_rl.objectives.behaviour import behaviour_losses
from itdt_rl.training.behaviour_cloning import reference_rollouts
from itdt_rl.utils.markdown import markdown_header, markdown_row

#: The utility per slot of the random policy and of the per-slot optimum on the 16
#: scoring episodes at N=5, R=40 (``python -m itdt_rl.evaluate policy=random|optimum``).
REFERENCE_UTILITY = {"random": -879.7, "optimum": 950.3}
DEFAULT_CACHE = Path("~/.cache/itdt_rl/distill")
EPISODES = 16  #: validation and scoring episodes (as the trainer and the evaluate app)
#: What the fit reads of a frame: the observations and the optimum's actions.
FRAME_KEYS = [("sensor", "observation"), ("sensor", "action"), ("uav", "observation"),
              ("uav", "action")]


def _cached(path: Path, make) -> TensorDictBase:
    """The tensordict memory-mapped at ``path``, made by ``make()`` and written there first
    if absent (into a temporary directory renamed at the end, so a killed run leaves no
    half-written cache)."""
    if (path / "meta.json").is_file():
        return TensorDict.load_memmap(path)
    data = make()
    partial = path.with_name(path.name + ".partial")
    data.memmap(partial)
    partial.rename(path)
    return TensorDict.load_memmap(path)


def solved_frames(config: ITDTConfig, frames: int, seed: int, cache: Path) -> TensorDictBase:
    """The optimum's decisions on ``frames`` frames in ``frames / T`` environments seeded
    by ``seed`` (as ``train.clone_from=optimum train.clone_frames=D train.clone_envs=D/T``),
    ``[frames']``, read from ``cache`` once solved."""
    if frames % config.episode_length:
        raise ValueError(f"--frames must be whole episodes of {config.episode_length} slots, "
                         f"got {frames}")
    name = f"optimum_N{config.num_uavs}_R{config.num_sensors}_D{frames}_seed{seed}"

    def solve() -> TensorDictBase:
        data = reference_rollouts("optimum", config, frames,
                                  num_envs=frames // config.episode_length, seed=seed)
        return data.select(*FRAME_KEYS)

    return _cached(cache.expanduser() / name, solve)


def optimum_scoring_rollout(config: ITDTConfig, cache: Path) -> TensorDictBase:
    """The optimum's rollout of the 16 scoring episodes ``[16, T]`` (as ``python -m
    itdt_rl.evaluate policy=optimum`` runs it), read from ``cache`` once solved."""
    name = f"optimum_N{config.num_uavs}_R{config.num_sensors}_scoring{SCORING_SEED}"

    def solve() -> TensorDictBase:
        optimum = make_baseline("optimum", config, SCORING_SEED)
        return evaluate_policy(optimum, config, episodes=EPISODES, seed=SCORING_SEED)[1]

    return _cached(cache.expanduser() / name, solve)


def sensor_classes() -> list[str]:
    """The sensor actor classes: the options of ``model.sensor_actor``, the default first."""
    return list(NETWORKS["sensor_actor"])


def distillable_policy(kind: str, config: ITDTConfig, seed: int, **arguments) -> JointPolicy:
    """The joint policy of a run with ``model.sensor_actor=kind`` (its factory's
    ``arguments`` set too) and the default UAV actor, initialized from ``seed``."""
    torch.manual_seed(seed)
    model = ModelConfig(sensor_actor=kind).with_arguments("sensor_actor", **arguments)
    return build_joint_policy(config, model)


def validation_utility(policy: JointPolicy, config: ITDTConfig) -> float:
    """The policy's utility per slot on the 16 validation episodes (seed 777)."""
    return evaluate_policy(policy, config, episodes=EPISODES, seed=VALIDATION_SEED)[0]["utility"]


def distil(policy: JointPolicy, data: TensorDictBase, config: ITDTConfig, *, max_steps: int,
           eval_every: int, patience: int, batch_size: int = 256, lr: float = 1e-3,
           seed: int = 0, fit_uav: bool = True) -> dict[str, float]:
    """Fits ``policy``'s actors to the decisions in ``data`` (the behaviour-cloning
    losses, Adam on random batches), scoring it on the validation episodes every
    ``eval_every`` steps; leaves it at its best validation utility (early stopping:
    ``patience`` evaluations without a better one end the fit). Without ``fit_uav`` the
    UAV actor is left as it is (only the sensors are fitted). The fit's record."""
    sensor, uav = actor_network(policy.sensor_actor, "sensor"), actor_network(policy.uav_actor, "uav")
    groups = ["sensor", "uav"] if fit_uav else ["sensor"]
    fitted = [*sensor.body.parameters(), *(uav.parameters() if fit_uav else [])]
    optimizer = torch.optim.Adam(fitted, lr=lr)
    generator = torch.Generator().manual_seed(seed)
    best = {"validation_utility": validation_utility(policy, config), "best_step": 0}
    best_state, waited, start, step = copy.deepcopy(policy.state_dict()), 0, time.perf_counter(), 0
    while step < max_steps and waited < patience:
        for _ in range(eval_every):
            idx = torch.randint(data.numel(), (min(batch_size, data.numel()),), generator=generator)
            losses = behaviour_losses(policy, data[idx], groups)
            optimizer.zero_grad()
            sum(losses.values()).backward()
            optimizer.step()
        step += eval_every
        utility = validation_utility(policy, config)
        if utility > best["validation_utility"]:
            best, best_state, waited = {"validation_utility": utility, "best_step": step}, \
                copy.deepcopy(policy.state_dict()), 0
        else:
            waited += 1
        print(f"  step {step}: validation {utility:+.1f} (best {best['validation_utility']:+.1f}"
              f" at {best['best_step']}), losses {[round(v.item(), 4) for v in losses.values()]}",
              flush=True)
    policy.load_state_dict(best_state)
    return {**best, "steps": step, "fit_s": time.perf_counter() - start}


def optimum_agreement(policy: JointPolicy, optimum: TensorDictBase) -> dict[str, float]:
    """On the optimum's own frames: the share of sensors whose highest score is the
    optimum's UAV, and the cross-entropy of the scores to it."""
    with torch.no_grad():
        scores = actor_network(policy.sensor_actor, "sensor").body(optimum["sensor", "observation"])
    chosen = optimum["sensor", "action"].argmax(-1)
    return {"optimum_share": (scores.argmax(-1) == chosen).double().mean().item(),
            "cross_entropy": nn.functional.cross_entropy(scores.flatten(0, -2), chosen.flatten()).item()}


class ExactUAVs(TensorDictModuleBase):
    """A diagnostic policy: the sensors choose by ``sensor_actor``; the UAVs then take the
    optimal steps for that assignment (:func:`~itdt_rl.baselines.slot_program.best_steps`,
    greedy's where C3 cannot hold) and fly as the optimum does (toward their sensors'
    centroid). Its score is what the sensor class alone holds of the optimum."""

    def __init__(self, sensor_actor: nn.Module, config: ITDTConfig) -> None:
        super().__init__()
        self.sensor_actor, self.config = sensor_actor, config
        self.reference = make_baseline("greedy", config)  # writes a decision like the optimum
        self.in_keys, self.out_keys = self.reference.in_keys, self.reference.out_keys

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        uav_index = self.sensor_actor(td).get(("sensor", "action")).argmax(-1)
        s_max = td.get(("sensor", "s_max"))
        found = [best_steps(inst, idx) for inst, idx in
                 zip(slot_instances(td, self.config), uav_index.numpy())]
        steps = torch.stack([torch.as_tensor(np.nan_to_num(f if f is not None else np.zeros(
            len(idx))), dtype=s_max.dtype) for f, idx in zip(found, uav_index)])
        exact = steps_to_weights(steps, uav_index, s_max, self.config)
        missing = torch.tensor([f is None for f in found]).unsqueeze(-1)
        weight = torch.where(missing, greedy_weights(td, uav_index, self.config), exact)
        return self.reference.write(td, uav_index, weight)


class OptimumSensors(TensorDictModuleBase):
    """A diagnostic policy: the sensors offload as the optimum does, the UAVs act by
    ``uav_actor`` on the UAV observation that offloading builds. Its score is what the
    UAV actor alone holds of the optimum."""

    def __init__(self, uav_actor: nn.Module, config: ITDTConfig) -> None:
        super().__init__()
        self.uav_actor, self.optimum = uav_actor, make_baseline("optimum", config)
        self.in_keys, self.out_keys = self.optimum.in_keys, self.optimum.out_keys

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        return self.uav_actor(self.optimum(td))


def score(utility: float) -> float:
    """``(J - J_random) / (J_optimum - J_random)`` at N=5, R=40."""
    low, high = REFERENCE_UTILITY["random"], REFERENCE_UTILITY["optimum"]
    return (utility - low) / (high - low)


def parameter_count(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


COLUMNS = ["class", "D", "score", "utility", "score, exact UAVs", "score, optimum's sensors", "validation", "optimum's UAV", "cross-entropy",
           "penalty", "nearest share", "fidelity", "sensor params", "steps (best)", "fit s"]


def _row(r: dict) -> list:
    return [r["class"], r["frames"], f"{r['score']:.3f}", f"{r['utility']:+.1f}",
            f"{r['score_exact_uavs']:.3f}",
            "-" if r["score_optimum_sensors"] is None else f"{r['score_optimum_sensors']:.3f}",
            f"{r['validation_utility']:+.1f}", f"{r['optimum_share']:.3f}",
            f"{r['cross_entropy']:.3f}", f"{r['penalty']:.1f}", f"{r['nearest_share']:.3f}",
            f"{r['fidelity']:.1f}", r["parameters"], f"{r['steps']} ({r['best_step']})",
            f"{r['fit_s']:.0f}"]


def _state_name(kind: str, frames: int) -> str:
    return f"{kind}_D{frames}.pt"


#: The fit's part of a row (kept when ``--reuse`` re-scores a saved policy).
FIT_KEYS = ("arguments", "uav_from", "validation_utility", "best_step", "steps", "fit_s")


def fitted_policy(kind: str, frames: int, args: argparse.Namespace, config: ITDTConfig,
                  arguments: dict, previous: dict | None) -> tuple[JointPolicy, dict]:
    """Class ``kind`` distilled from the optimum's ``frames`` frames (or, with a
    ``previous`` row, its saved policy), and the fit's record."""
    policy = distillable_policy(kind, config, args.seed, **arguments)
    saved = args.out / _state_name(kind, frames)
    if previous is not None:
        policy.load_state_dict(torch.load(saved, weights_only=True))
        return policy, {key: previous[key] for key in FIT_KEYS}
    uav_from = None if args.uav_from is None else args.uav_from / _state_name("per_uav", frames)
    if uav_from is not None:  # that run's UAV actor, fixed: only the sensors are fitted
        state = torch.load(uav_from, weights_only=True)
        policy.uav_actor.load_state_dict(
            {k[len("uav_actor."):]: v for k, v in state.items() if k.startswith("uav_actor.")})
    print(f"{kind} at D={frames}:", flush=True)
    data = solved_frames(config, frames, args.data_seed, args.cache).to_tensordict()
    record = distil(policy, data, config, max_steps=args.max_steps, eval_every=args.eval_every,
                    patience=args.patience, seed=args.seed, fit_uav=uav_from is None)
    torch.save(policy.state_dict(), saved)
    return policy, {"arguments": arguments,
                    "uav_from": None if uav_from is None else str(uav_from), **record}


def scored_row(kind: str, frames: int, policy: JointPolicy, record: dict, config: ITDTConfig,
               cache: Path) -> dict:
    """The row of a distilled policy: its scoring episodes, its agreement with the
    optimum, and the two diagnostics (exact UAVs; the optimum's sensors, only where the
    UAV actor was fitted here)."""
    metrics = evaluate_policy(policy, config, episodes=EPISODES, seed=SCORING_SEED)[0]
    exact = evaluate_policy(ExactUAVs(policy.sensor_actor, config), config, episodes=EPISODES,
                            seed=SCORING_SEED)[0]["utility"]
    ceiling = None if record["uav_from"] is not None else score(evaluate_policy(  # solver: ~30 s
        OptimumSensors(policy.uav_actor, config), config, episodes=EPISODES,
        seed=SCORING_SEED)[0]["utility"])
    sensor_body = actor_network(policy.sensor_actor, "sensor").body
    return {"class": kind, "frames": frames, **record, "score": score(metrics["utility"]),
            "score_exact_uavs": score(exact), "score_optimum_sensors": ceiling, **metrics,
            **optimum_agreement(policy, optimum_scoring_rollout(config, cache)),
            "parameters": parameter_count(sensor_body)}


def _arguments(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--classes", nargs="+", default=sensor_classes(),
                        choices=sensor_classes())
    parser.add_argument("--frames", type=int, nargs="+", default=[800, 8000])
    parser.add_argument("--arguments", type=json.loads, default={},
                        help="JSON: the sensor actor factory's arguments, per class name")
    parser.add_argument("--max-steps", type=int, default=10_000)
    parser.add_argument("--eval-every", type=int, default=500)
    parser.add_argument("--patience", type=int, default=4,
                        help="validation evaluations without improvement before stopping")
    parser.add_argument("--seed", type=int, default=0, help="the network's and batches' seed")
    parser.add_argument("--data-seed", type=int, default=3, help="the solved frames' seed")
    parser.add_argument("--cache", type=Path, default=DEFAULT_CACHE)
    parser.add_argument("--out", type=Path, default=Path("outputs/distill"),
                        help="where distill.md, distill.json and the fitted policies go; "
                             "rows of other classes or D already there are kept")
    parser.add_argument("--uav-from", type=Path, default=None,
                        help="a directory of this script's output: load its per_uav run's "
                             "UAV actor at each D, fixed, and fit the sensors alone")
    parser.add_argument("--reuse", action="store_true",
                        help="re-score the policies saved in --out instead of fitting them")
    args = parser.parse_args(argv)
    for name, value in (("--max-steps", args.max_steps), ("--eval-every", args.eval_every),
                        ("--patience", args.patience)):
        if value < 1:
            parser.error(f"{name} must be a positive integer, got {value}")
    unknown = sorted(set(args.arguments) - set(sensor_classes()))
    if unknown:
        parser.error(f"--arguments names unknown classes {unknown}")
    for frames in args.frames if args.uav_from is not None else []:
        if not (args.uav_from / _state_name("per_uav", frames)).is_file():
            parser.error(f"--uav-from {args.uav_from}: no {_state_name('per_uav', frames)}")
    return args


def main() -> None:
    args = _arguments()
    torch.set_num_threads(1)
    config = ITDTConfig()
    for kind in args.classes:  # bad arguments fail here, before any solve
        distillable_policy(kind, config, args.seed, **args.arguments.get(kind, {}))
    args.out.mkdir(parents=True, exist_ok=True)
    results = args.out / "distill.json"
    for frames in args.frames:
        for kind in args.classes:
            previous = _rows(results).get((kind, frames)) if args.reuse else None
            if args.reuse and previous is None:
                raise SystemExit(f"--reuse: no {kind} row at D={frames} in {results}")
            policy, record = fitted_policy(kind, frames, args, config,
                                           args.arguments.get(kind, {}), previous)
            rows = _rows(results)  # as it is now: another run may have added rows
            rows[kind, frames] = scored_row(kind, frames, policy, record, config, args.cache)
            ordered = sorted(rows.values(), key=lambda r: (
                r["frames"], sensor_classes().index(r["class"])))
            results.write_text(json.dumps(ordered, indent=2) + "\n")
            table = "\n".join([markdown_header(COLUMNS), *(markdown_row(_row(r)) for r in ordered)])
            (args.out / "distill.md").write_text(table + "\n")
            print(table, flush=True)


def _rows(results: Path) -> dict[tuple[str, int], dict]:
    """The rows of ``results`` (``distill.json``) by class and D."""
    rows = json.loads(results.read_text()) if results.is_file() else []
    return {(r["class"], r["frames"]): r for r in rows}


if __name__ == "__main__":
    main()
