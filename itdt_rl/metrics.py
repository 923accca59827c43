"""Episode metrics of a rollout, the same for training, evaluation and baselines."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from itdt_rl.envs import ITDTConfig, ITDTEnv

#: The metrics of :func:`rollout_metrics`, with their meaning (used for docs and CSVs).
METRICS = {
    "return": "episode return: the sum over slots of the shared reward, mean over episodes",
    "utility": "system utility U_t per slot (eq. 13), mean over slots",
    "fidelity": "fidelity F_r of a task, mean over tasks",
    "delay": "delay D_r charged to a task (s), mean over tasks",
    "penalty": "sum over sensors of the penalties rho_r per slot, mean over slots",
    "violations": "fraction of tasks with a positive penalty (C2 or C4 violated)",
}


def rollout_metrics(rollout: TensorDictBase) -> dict[str, float]:
    """Metrics of a rollout ``[B, steps]`` made of whole episodes.

    Examples:
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3, episode_length=4),
        ...               batch_size=[2], seed=0)
        >>> m = rollout_metrics(env.rollout(4))
        >>> sorted(m) == sorted(METRICS)
        True
    """
    nxt = rollout.get("next")
    reward = nxt.get("reward")
    episodes = max(int(nxt.get("truncated").sum() + nxt.get("terminated").sum()), 1)
    penalty = nxt.get(("sensor", "penalty"))
    return {
        "return": reward.sum().item() / episodes,
        "utility": nxt.get("utility").mean().item(),
        "fidelity": nxt.get(("sensor", "fidelity")).mean().item(),
        "delay": nxt.get(("sensor", "delay")).mean().item(),
        "penalty": penalty.sum(-1).mean().item(),
        "violations": (penalty > 0).float().mean().item(),
    }


@torch.no_grad()
def evaluate_policy(
    policy, config: ITDTConfig, *, episodes: int = 8, seed: int = 12345
) -> tuple[dict[str, float], TensorDictBase]:
    """Runs ``episodes`` seeded episodes in parallel with a deterministic policy.

    The same ``seed`` always gives the same episodes, so evaluations over a run (and
    across algorithms) score the same situations. Modules are put in eval mode (no
    Gumbel sampling) for the rollout and restored after.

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
    was_training = getattr(policy, "training", False)
    if hasattr(policy, "eval"):
        policy.eval()
    try:
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            rollout = env.rollout(config.episode_length, policy, break_when_any_done=False)
    finally:
        if was_training:
            policy.train()
    return rollout_metrics(rollout), rollout
