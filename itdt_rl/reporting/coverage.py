"""Fig. 10's measurement: whether a policy's UAVs move toward the sensor-dense regions.

The coverage distance (the mean over sensors of the distance to the nearest UAV) at the
start of each episode and after its last slot, for a trained policy, greedy and the exact
per-slot optimum on the same seeded episodes, with a paired t test over the episodes and
each policy's episode 0 drawn (``python scripts/fig10_trajectories.py``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import stats
from tensordict.nn import TensorDictModuleBase

from itdt_rl.baselines import make_baseline
from itdt_rl.envs import ITDTConfig
from itdt_rl.metrics import evaluate_policy
from itdt_rl.plotting.trajectories import plot_trajectories, rollout_trajectories

#: The results page's scoring episodes and the test's level.
EPISODES, SEED, ALPHA = 16, 12345, 0.05


def coverage_distance(sensors: np.ndarray, uavs: np.ndarray) -> float:
    """The mean over sensors ``[R, 2]`` of the distance to the nearest of the UAVs ``[N, 2]``.

    Examples:
        >>> coverage_distance(np.array([[0.0, 0.0], [10.0, 0.0]]), np.array([[0.0, 3.0]]))
        6.7201...
    """
    d = np.linalg.norm(sensors[:, None, :] - uavs[None, :, :], axis=-1)
    return float(d.min(axis=1).mean())


def start_end(rollout, episodes: int) -> tuple[list[float], list[float]]:
    """The coverage distance at the start and at the end of each episode of a rollout.

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=1, num_sensors=2, episode_length=2), batch_size=[3])
        >>> start, end = start_end(env.rollout(2), 3)
        >>> len(start), len(end)
        (3, 3)
    """
    start, end = [], []
    for b in range(episodes):
        sensors, path = rollout_trajectories(rollout, b)
        start.append(coverage_distance(sensors, path[0]))
        end.append(coverage_distance(sensors, path[-1]))
    return start, end


def paired_verdict(start: list[float], end: list[float], alpha: float = ALPHA) -> tuple[str, float]:
    """The verdict on "the end distance is below the start's" and its paired t test's p.

    Examples:
        >>> paired_verdict([10.0, 11.0, 12.5], [5.0, 6.5, 7.0])
        ('reproduced', 0.0033...)
    """
    p = float(stats.ttest_rel(end, start).pvalue)
    if p >= alpha:
        return f"not significant at n={len(start)} episodes", p
    return ("reproduced" if np.mean(end) < np.mean(start) else "refuted"), p


def measure(trained: TensorDictModuleBase, config: ITDTConfig, out: Path, *,
            episodes: int = EPISODES, seed: int = SEED) -> dict:
    """Rolls out ``trained``, greedy and the optimum on the same episodes, draws episode 0
    of each into ``out`` (``trained.png``, ``greedy.png``, ``optimum.png``) and returns the
    coverage distances with the verdict on the trained policy's.

    Examples:
        >>> import tempfile
        >>> from itdt_rl.baselines import GreedyPolicy
        >>> cfg = ITDTConfig(num_uavs=1, num_sensors=2, episode_length=2)
        >>> s = measure(GreedyPolicy(cfg), cfg, Path(tempfile.mkdtemp()), episodes=2)
        >>> sorted(s["policies"]), s["policies"]["trained"] == s["policies"]["greedy"]
        (['greedy', 'optimum', 'trained'], True)
    """
    out.mkdir(parents=True, exist_ok=True)
    summary: dict = {"episodes": episodes, "seed": seed, "env": config.to_dict(), "policies": {}}
    for name in ("trained", "greedy", "optimum"):
        module = trained if name == "trained" else make_baseline(name, config, seed)
        _, rollout = evaluate_policy(module, config, episodes=episodes, seed=seed)
        start, end = start_end(rollout, episodes)
        summary["policies"][name] = {"start_mean": float(np.mean(start)),
                                     "end_mean": float(np.mean(end)), "start": start, "end": end}
        sensors, path = rollout_trajectories(rollout, 0)
        plot_trajectories(sensors, path, config.area_size, out / f"{name}.png",
                          title=f"{name}: episode 0 (N={config.num_uavs}, R={config.num_sensors})")
    t = summary["policies"]["trained"]
    summary["verdict"], summary["paired_p"] = paired_verdict(t["start"], t["end"])
    return summary
