"""Scores a policy on seeded episodes: ``python -m itdt_rl.evaluate`` (a Hydra app).

The policy is a reference of :data:`itdt_rl.baselines.BASELINES` (``random``, ``greedy``,
``optimum``, ``upper_bound``) or a training checkpoint (``.../checkpoints/last.pt``, or
its run directory). It runs on ``episodes`` parallel episodes of an environment seeded by
``seed`` (:func:`itdt_rl.metrics.evaluate_policy`), so the same seed and number of
episodes score every policy on the same situations. Into its output directory it writes
``episodes.csv`` (the metrics of :data:`itdt_rl.metrics.METRICS` per episode),
``summary.json`` (policy, episodes, seed, env config, and ``<metric>_mean`` /
``<metric>_std`` / ``<metric>_ci95``) and ``trajectories.png`` (episode 0, like Fig. 10).

A checkpoint is evaluated in the environment it was trained in (its config comes from
the checkpoint), unless ``env.*`` values given on the command line differ: a set-based
policy (the default structured actors) is then scored zero-shot in that environment,
another N, R or any other env value, and ``summary.json``'s ``transfer`` lists what
changed; a flat policy is refused with a :class:`ValueError` naming the keys
(:func:`policy_env`).

Examples (shell)::

    python -m itdt_rl.evaluate policy=greedy env.num_uavs=2 env.num_sensors=4 episodes=2
    python -m itdt_rl.evaluate policy=outputs/su_hatd3/2026-12-14/10-00-00
    python -m itdt_rl.evaluate policy=outputs/su_hatd3/2026-12-14/10-00-00 env.num_sensors=80
    python -m itdt_rl.evaluate -m policy=random,greedy,optimum,upper_bound
"""
from __future__ import annotations

import csv
import json
import logging
import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from hydra.utils import to_absolute_path
from omegaconf import DictConfig, OmegaConf
from scipy import stats

from itdt_rl.baselines import BASELINES, UPPER_BOUND_KEY, make_baseline
from itdt_rl.envs import ITDTConfig
from itdt_rl.metrics import METRICS, ScoringConfig, evaluate_policy, rollout_metrics
from itdt_rl.registry import register
from itdt_rl.reporting.scale_references import references_for
from itdt_rl.training.checkpoint import checkpoint_path
from itdt_rl.training.policy_file import (
    flat_parts,
    load_policy_state,
    policy_configs,
    policy_from_state,
)
from itdt_rl.utils.cli import short_errors
from itdt_rl.utils.config import to_container

logger = logging.getLogger(__name__)

register()  # the defaults of conf/evaluate.yaml's defaults list (env/itdt: itdt_rl.registry)

COLUMNS = ("episode", *METRICS)
#: The metrics that the upper bound reports (a bound on the return and per-slot reward).
BOUND_METRICS = ("return", "utility")


def resolve_policy(policy: str) -> Path | None:
    """None for a baseline name, else the checkpoint file that ``policy`` names.

    Raises:
        ValueError: ``policy`` is neither a baseline nor a path.
        FileNotFoundError: ``policy`` is a path without a checkpoint.

    Examples:
        >>> resolve_policy("greedy") is None
        True
        >>> resolve_policy("smart")
        Traceback (most recent call last):
        ...
        ValueError: unknown policy 'smart': not a baseline (known: ['random', 'greedy', 'optimum', 'upper_bound']) nor a checkpoint file or run directory
    """
    if not isinstance(policy, str) or not policy:
        raise ValueError(f"policy must be a baseline name or a checkpoint path, got {policy!r}")
    if policy in BASELINES:
        return None
    path = Path(policy).expanduser()
    if path.is_dir():
        path = checkpoint_path(path)
    if path.is_file():
        return path
    if "/" in policy or path.suffix == ".pt":
        raise FileNotFoundError(f"policy={policy!r}: no checkpoint at {str(path)!r}")
    raise ValueError(f"unknown policy {policy!r}: not a baseline (known: {list(BASELINES)}) "
                     "nor a checkpoint file or run directory")


def _env_config(env_config: ITDTConfig | Mapping | None) -> ITDTConfig:
    if isinstance(env_config, ITDTConfig):
        return env_config
    return ITDTConfig.from_mapping(to_container(env_config) or {})


def policy_env(requested: ITDTConfig | Mapping | None, saved: ITDTConfig,
               model: Mapping) -> tuple[ITDTConfig, dict[str, list]]:
    """The environment a trained policy is scored in, and what differs from its own.

    ``requested`` env values (the command line's ``env.*``) override the ones the policy
    was trained with. A set-based policy (its actors shared over the agents of a group,
    :func:`itdt_rl.training.policy_file.flat_parts` empty) runs in any environment: the
    differing keys are returned as ``{key: [trained, evaluated]}`` (a zero-shot transfer).
    A flat policy's networks are sized for its N and R, so it is scored in its own
    environment only: other values are refused.

    Examples:
        >>> saved = ITDTConfig(num_uavs=2)
        >>> set_based = {"sensor_actor": "per_uav", "uav_actor": "per_sensor"}
        >>> env, transfer = policy_env({"num_uavs": 3}, saved, set_based)
        >>> env.num_uavs, transfer
        (3, {'num_uavs': [2, 3]})
        >>> policy_env({"num_uavs": 3}, saved, {"sensor_actor": "mlp", "uav_actor": "mlp"})
        Traceback (most recent call last):
        ...
        ValueError: the checkpoint was trained with other env values: env.num_uavs=3 (checkpoint: 2), and its policy is flat (model.sensor_actor='mlp', model.uav_actor='mlp': networks sized for its N and R), so it is scored in its own environment only: drop these overrides
    """
    if requested is None:
        return saved, {}
    values = requested.to_dict() if isinstance(requested, ITDTConfig) else dict(
        to_container(requested))
    old = saved.to_dict()
    merged = ITDTConfig.from_mapping({**old, **values})  # validates keys, values
    new = merged.to_dict()
    transfer = {k: [old[k], new[k]] for k in values if new[k] != old[k]}
    if not transfer:
        return saved, {}
    flat = flat_parts(model)
    if flat:
        diff = ", ".join(f"env.{k}={b!r} (checkpoint: {a!r})" for k, (a, b) in transfer.items())
        raise ValueError(f"the checkpoint was trained with other env values: {diff}, and its "
                         f"policy is flat ({', '.join(flat)}: networks sized for its N and R), "
                         "so it is scored in its own environment only: drop these overrides")
    return merged, transfer


def _check_args(episodes, seed, time_limit) -> None:
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes <= 0:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    if time_limit is not None and not (isinstance(time_limit, (int, float)) and time_limit > 0):
        raise ValueError(f"time_limit must be null or a positive number, got {time_limit!r}")


def episode_rows(rollout, config: ITDTConfig, *, bound: bool = False) -> list[dict[str, float]]:
    """One row of :data:`COLUMNS` per episode of a rollout ``[episodes, T]``.

    Each row is :func:`itdt_rl.metrics.rollout_metrics` of that episode alone. With
    ``bound`` (the upper bound's rollout), ``return`` is the episode's summed bound,
    ``utility`` its mean per slot, and the other metrics are NaN (not meaningful).

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=1, num_sensors=2, episode_length=3),
        ...               batch_size=[2], seed=0)
        >>> rows = episode_rows(env.rollout(3), env.config)
        >>> len(rows), sorted(rows[0]) == sorted(["episode", *METRICS])
        (2, True)
    """
    rows = []
    for i in range(rollout.batch_size[0]):
        if bound:
            values = rollout[i].get(UPPER_BOUND_KEY).double()
            metrics = {name: math.nan for name in METRICS}
            metrics.update({"return": values.sum().item(), "utility": values.mean().item()})
        else:
            metrics = rollout_metrics(rollout[i : i + 1], config)
        rows.append({"episode": i, **metrics})
    return rows


def summarize(rows: list[dict[str, float]]) -> dict[str, float | None]:
    """``<metric>_mean``, ``_std`` (sample) and ``_ci95`` (Student t half-width) per metric.

    Undefined values (NaN metrics, the spread of one episode) are None.

    Examples:
        >>> s = summarize([{"return": 1.0}, {"return": 3.0}])
        >>> s["return_mean"], s["return_std"], round(s["return_ci95"], 3)
        (2.0, 1.4142135623730951, 12.706)
    """
    out: dict[str, float | None] = {}
    for name in (c for c in rows[0] if c != "episode"):
        values = torch.tensor([row[name] for row in rows], dtype=torch.float64)
        n, finite = len(values), bool(torch.isfinite(values).all())
        mean = values.mean().item() if finite else None
        std = values.std().item() if finite and n > 1 else None
        ci = float(stats.t.ppf(0.975, n - 1)) * std / math.sqrt(n) if std is not None else None
        out.update({f"{name}_mean": mean, f"{name}_std": std, f"{name}_ci95": ci})
    return out


def evaluate(policy: str, env_config: ITDTConfig | Mapping | None = None,
             episodes: int = ScoringConfig.episodes, seed: int = ScoringConfig.seed,
             out_dir: Path | str = ".", *,
             plot_trajectories: bool = ScoringConfig.plot_trajectories,
             time_limit: float | None = ScoringConfig.time_limit) -> dict[str, Any]:
    """Scores ``policy`` on ``episodes`` seeded episodes and writes its results to ``out_dir``.

    Everything is validated before any episode runs.

    Args:
        policy: a baseline name or a checkpoint file / run directory.
        env_config: the environment (config or mapping; None: the defaults). For a
            checkpoint, None or values that override the checkpoint's (:func:`policy_env`).
        episodes: number of episodes (run in parallel).
        seed: the episodes' seed (and the random policy's).
        out_dir: where ``episodes.csv``, ``summary.json`` and ``trajectories.png`` go.

    Keyword Args:
        plot_trajectories: draw ``trajectories.png`` (episode 0).
        time_limit: per-slot solver limit (s) of ``optimum`` and ``upper_bound``.

    Returns:
        The summary (as written to ``summary.json``).

    Examples:
        >>> import tempfile
        >>> s = evaluate("greedy", {"num_uavs": 2, "num_sensors": 3, "episode_length": 3},
        ...              episodes=2, seed=0, out_dir=tempfile.mkdtemp(), plot_trajectories=False)
        >>> s["policy"], s["episodes"], sorted(k for k in s if k.startswith("return"))
        ('greedy', 2, ['return_ci95', 'return_mean', 'return_std'])
    """
    _check_args(episodes, seed, time_limit)
    checkpoint = resolve_policy(policy)
    transfer: dict[str, list] = {}
    if checkpoint is None:
        config = _env_config(env_config)
        module = make_baseline(policy, config, seed, time_limit=time_limit)
    else:
        state = load_policy_state(checkpoint)
        env_map, model_map = policy_configs(state)
        config, transfer = policy_env(env_config, ITDTConfig.from_mapping(env_map), model_map)
        module, config = policy_from_state(state, checkpoint, env=config)
        if transfer:
            logger.info("a zero-shot transfer: %s (trained, evaluated)", transfer)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    logger.info("evaluating %s on %d episodes (seed %d), N=%d R=%d T=%d", policy, episodes, seed,
                config.num_uavs, config.num_sensors, config.episode_length)

    start = time.perf_counter()
    _, rollout = evaluate_policy(module, config, episodes=episodes, seed=seed)
    wall = time.perf_counter() - start
    rows = episode_rows(rollout, config, bound=policy == "upper_bound")
    summary: dict[str, Any] = {
        "policy": policy,
        "kind": "checkpoint" if checkpoint else "baseline",
        "checkpoint": str(checkpoint) if checkpoint else None,
        "episodes": episodes,
        "seed": seed,
        "env": config.to_dict(),
        "transfer": transfer,
        **summarize(rows),
        "wall_time_s": wall,
        "seconds_per_slot": wall / (episodes * config.episode_length),
    }
    if hasattr(module, "statuses"):
        times = module.solve_times
        summary["solver"] = {"solves": len(times), "mean_s": sum(times) / len(times),
                             "max_s": max(times), "time_limit": time_limit,
                             "not_optimal": sum(s != "optimal" for s in module.statuses)}
    with open(out / "episodes.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if plot_trajectories:
        from itdt_rl.plotting.trajectories import plot_trajectories as draw
        from itdt_rl.plotting.trajectories import policy_label, rollout_trajectories

        sensors, path = rollout_trajectories(rollout, 0)
        label = policy_label(policy, checkpoint)
        draw(sensors, path, config.area_size, out / "trajectories.png",
             title=f"{label}: episode 0 (N={config.num_uavs}, R={config.num_sensors})")
    logger.info("%s: utility per slot %s over %d episodes; results in %s", policy,
                _number(summary["utility_mean"], summary["utility_ci95"], 1), episodes, out)
    return summary


def _number(mean: float | None, ci: float | None, digits: int, sign: str = "+") -> str:
    if mean is None:
        return "n/a"
    text = f"{mean:{sign},.{digits}f}"
    return text if ci is None else f"{text} +- {ci:,.{digits}f}"


def report(summary: Mapping[str, Any], where: Path | str | None = None) -> str:
    """What ``python -m itdt_rl.evaluate`` prints: the utility per slot with its 95%
    interval, fidelity and delay, rounded for reading, and the optimality score against
    random's and the optimum's utility where the results page scored them on the same
    episodes of the same environment (:func:`itdt_rl.reporting.scale_references.references_for`).
    ``summary.json`` keeps every number at full precision.

    Examples:
        >>> s = {"policy": "greedy", "episodes": 16, "seed": 12345, "env": ITDTConfig().to_dict(),
        ...      "utility_mean": 423.622, "utility_ci95": 21.34, "fidelity_mean": 55.08,
        ...      "fidelity_ci95": 1.21, "delay_mean": 8.7214, "delay_ci95": 0.102}
        >>> print(report(s))
        greedy on 16 episodes (seed 12345), N=5 R=40:
          utility per slot  +423.6 +- 21.3 (95% CI)
          fidelity          55.1 +- 1.2
          delay             8.72 +- 0.10 s
          score             0.71 (random -879.7, greedy +423.6, optimum +950.3 on these episodes)
        >>> print(report({**s, "episodes": 2}).splitlines()[-1])
          score             n/a: no references known for this scale on 2 episodes (seed 12345)
    """
    env = ITDTConfig.from_mapping(summary["env"])
    lines = [f"{summary['policy']} on {summary['episodes']} episodes (seed {summary['seed']}), "
             f"N={env.num_uavs} R={env.num_sensors}:",
             f"  utility per slot  {_number(summary['utility_mean'], summary['utility_ci95'], 1)}"
             " (95% CI)",
             "  fidelity          "
             + _number(summary["fidelity_mean"], summary["fidelity_ci95"], 1, ""),
             "  delay             "
             + _number(summary["delay_mean"], summary["delay_ci95"], 2, "") + " s"]
    refs = references_for(env, summary["episodes"], summary["seed"])
    if refs and summary["utility_mean"] is not None:
        score = (summary["utility_mean"] - refs["random"]) / (refs["optimum"] - refs["random"])
        known = ", ".join(f"{name} {value:+,.1f}" for name, value in refs.items())
        lines.append(f"  score             {score:.2f} ({known} on these episodes)")
    else:
        lines.append(f"  score             n/a: no references known for this scale on "
                     f"{summary['episodes']} episodes (seed {summary['seed']})")
    if where is not None:
        lines.append(f"every number at full precision: {where}")
    return "\n".join(lines)


def _env_override_keys(overrides: list[str]) -> list[str]:
    """The ``env.*`` keys set on the command line: ``["env.num_uavs=2"]`` -> ``["num_uavs"]``.

    Examples:
        >>> _env_override_keys(["policy=x", "env.num_uavs=2", "++env.seed=1", "episodes=2"])
        ['num_uavs', 'seed']
    """
    keys = [o.lstrip("~+").split("=", 1)[0] for o in overrides]
    return [k[len("env."):] for k in keys if k.startswith("env.")]


@hydra.main(config_path="conf", config_name="evaluate", version_base="1.3")
@short_errors  # a bad value: its message, naming the key; HYDRA_FULL_ERROR=1: the traceback
def main(cfg: DictConfig) -> float | None:
    """The Hydra app; returns the mean episode return (for sweepers)."""
    container = OmegaConf.to_container(cfg, resolve=True)
    container.pop("hydra", None)
    policy, env = container["policy"], container["env"]
    if isinstance(policy, str) and policy not in BASELINES:
        if Path(to_absolute_path(policy)).exists():  # relative to where the app was started
            policy = to_absolute_path(policy)
        given = _env_override_keys(list(HydraConfig.get().overrides.task))
        env = {k: env[k] for k in given if k in env} or None
    summary = evaluate(policy, env, container["episodes"], container["seed"],
                       HydraConfig.get().runtime.output_dir,
                       plot_trajectories=container["plot_trajectories"],
                       time_limit=container["time_limit"])
    print(report(summary, Path(HydraConfig.get().runtime.output_dir) / "summary.json"))
    return summary["return_mean"]


if __name__ == "__main__":
    main()
