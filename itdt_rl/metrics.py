"""Episode metrics of a rollout, the same for training, evaluation and baselines."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.envs.physics import distances, per_uav_sum

#: The seed of the 16 scoring episodes that ``python -m itdt_rl.evaluate`` scores every
#: policy and reference on. Training never selects on them: its evaluations use
#: ``train.eval_seed`` (:data:`VALIDATION_SEED` by default).
SCORING_SEED = 12345
#: The seed of the validation episodes that a run evaluates during training (its curve,
#: and the best policy it keeps), distinct from :data:`SCORING_SEED`.
VALIDATION_SEED = 777


@dataclass(frozen=True)
class ScoringConfig:
    """The scoring protocol's defaults: those of :func:`itdt_rl.evaluate.evaluate` and of
    ``python -m itdt_rl.evaluate`` (registered as its ``evaluate_defaults`` by
    :mod:`itdt_rl.registry`), written once, here.

    Args:
        episodes: parallel episodes, the same for every policy given the seed.
        seed: the episodes' seed (:data:`SCORING_SEED`: the 16 scoring episodes).
        plot_trajectories: write ``trajectories.png``, the UAV paths of episode 0 (Fig. 10).
        time_limit: the per-slot solver limit (s) of ``optimum`` and ``upper_bound``;
            ``None``: exact.

    Examples:
        >>> ScoringConfig().episodes, ScoringConfig().seed
        (16, 12345)
    """

    episodes: int = 16
    seed: int = SCORING_SEED
    plot_trajectories: bool = True
    time_limit: float | None = None

#: The metrics of :func:`rollout_metrics`, with their meaning (used for docs and CSVs).
METRICS = {
    "return": "episode return: the sum over slots of the shared reward, mean over episodes",
    "utility": "system utility U_t per slot (eq. 13), mean over slots",
    "fidelity": "fidelity F_r of a task, mean over tasks",
    "delay": "delay D_r charged to a task (s), mean over tasks",
    "penalty": "sum over sensors of the penalties rho_r per slot, mean over slots",
    "violations": "fraction of tasks with a positive penalty (C2 or C4 violated)",
    "load_max": "tasks of the most loaded UAV per slot, mean over slots (an even split: R / N)",
    "load_imbalance": "share of the tasks that would have to move for an even split, "
    "sum_n |k_n - R/N| / 2R, mean over slots (0: even; 1 - 1/N: all on one UAV)",
    "nearest_share": "share of the tasks sent to the sensor's nearest UAV",
    "step_fraction": "requested step weight w_n(r),r of a task in [0, 1], mean over tasks",
    "delay_share": "utility lost to delay: phi2 sum_r D_r / (phi1 sum_r F_r) over the rollout "
    "(above 1: the delays cost more than the fidelity earns)",
}


def rollout_metrics(rollout: TensorDictBase, config: ITDTConfig) -> dict[str, float]:
    """Metrics of a rollout ``[B, steps]`` made of whole episodes (see :data:`METRICS`).

    Examples:
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3, episode_length=4)
        >>> env = ITDTEnv(cfg, batch_size=[2], seed=0)
        >>> m = rollout_metrics(env.rollout(4), cfg)
        >>> sorted(m) == sorted(METRICS)
        True
        >>> 1.5 <= m["load_max"] <= 3 and 0 <= m["nearest_share"] <= 1
        True
    """
    nxt = rollout.get("next")
    reward = nxt.get("reward")
    episodes = max(int(nxt.get("truncated").sum() + nxt.get("terminated").sum()), 1)
    penalty = nxt.get(("sensor", "penalty"))
    fidelity, delay = nxt.get(("sensor", "fidelity")), nxt.get(("sensor", "delay"))
    return {
        "return": reward.sum().item() / episodes,
        "utility": nxt.get("utility").mean().item(),
        "fidelity": fidelity.mean().item(),
        "delay": delay.mean().item(),
        "penalty": penalty.sum(-1).mean().item(),
        "violations": (penalty > 0).float().mean().item(),
        **decision_metrics(rollout, config),
        "delay_share": (config.phi_delay * delay.double().sum()
                        / (config.phi_fidelity * fidelity.double().sum()).clamp_min(1e-12)).item(),
    }


def decision_metrics(rollout: TensorDictBase, config: ITDTConfig) -> dict[str, float]:
    """The offloading and step metrics of :data:`METRICS` (load, nearest share, steps).

    Examples:
        >>> from tensordict import TensorDict
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=4)
        >>> td = TensorDict({   # 3 tasks on UAV 0, 1 on UAV 1; UAV 0 is nearest to all
        ...     ("sensor", "position"): torch.zeros(1, 4, 2),
        ...     ("uav", "position"): torch.tensor([[[0.0, 0.0], [500.0, 0.0]]]),
        ...     ("uav", "action"): torch.tensor([[[0.0, 0.0, 1.0, 1.0, -1.0, 0.0],
        ...                                       [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]]),
        ...     ("next", "sensor", "uav_index"): torch.tensor([[0, 0, 0, 1]])}, [1])
        >>> decision_metrics(td, cfg)  # |3-2| + |1-2| = 2 of 2R = 8 tasks; w = 1, 1, 0, 0.5
        {'load_max': 3.0, 'load_imbalance': 0.25, 'nearest_share': 0.75, 'step_fraction': 0.625}
    """
    index = rollout.get(("next", "sensor", "uav_index"))
    load = per_uav_sum(torch.ones_like(index, dtype=torch.float32), index, config.num_uavs)
    even = config.num_sensors / config.num_uavs
    nearest = distances(rollout.get(("uav", "position")), rollout.get(("sensor", "position")),
                        config.altitude).argmin(-2)
    action = rollout.get(("uav", "action"))[..., 2:].clamp(-1.0, 1.0)
    weight = (action.gather(-2, index.unsqueeze(-2)).squeeze(-2) + 1.0) / 2.0
    return {
        "load_max": load.max(-1).values.mean().item(),
        "load_imbalance": ((load - even).abs().sum(-1) / (2 * config.num_sensors)).mean().item(),
        "nearest_share": (nearest == index).float().mean().item(),
        "step_fraction": weight.mean().item(),
    }


@torch.no_grad()
def evaluate_policy(
    policy, config: ITDTConfig, *, episodes: int = 8, seed: int = SCORING_SEED
) -> tuple[dict[str, float], TensorDictBase]:
    """Runs ``episodes`` seeded episodes in parallel with a deterministic policy.

    The same ``seed`` always gives the same episodes, so evaluations over a run (and
    across algorithms) score the same situations. Modules are put in eval mode (no
    Gumbel sampling) for the rollout and restored after. The environment steps on the
    CPU; a policy whose parameters are elsewhere (``train.device=cuda``) gets each step's
    data on its device and its actions back on the CPU (TorchRL's
    ``rollout(auto_cast_to_device=True)``), so the rollout is on the CPU.

    Returns:
        The metrics and the rollout ``[episodes, T]``.

    Examples:
        >>> from itdt_rl.modules import ModelConfig, build_joint_policy
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3, episode_length=5)
        >>> policy = build_joint_policy(cfg, ModelConfig([8], [8]))
        >>> metrics, rollout = evaluate_policy(policy, cfg, episodes=2, seed=0)
        >>> rollout.shape
        torch.Size([2, 5])
    """
    env = ITDTEnv(config, batch_size=[episodes], seed=seed)
    first = next(policy.parameters(), None) if isinstance(policy, torch.nn.Module) else None
    cast = first is not None and first.device != env.device
    was_training = getattr(policy, "training", False)
    if hasattr(policy, "eval"):
        policy.eval()
    try:
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            rollout = env.rollout(config.episode_length, policy, break_when_any_done=False,
                                  auto_cast_to_device=cast)
    finally:
        if was_training:
            policy.train()
    return rollout_metrics(rollout, config), rollout
