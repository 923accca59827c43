"""Behaviour cloning of a reference before the RL updates (``train.clone_from``).

An option beyond the paper, never the default of its four algorithms: the actors start
from a reference policy's decisions instead of from scratch. The reference (greedy, or
the exact per-slot optimum) is rolled out in ``num_envs`` environments of the run's
scenario for ``frames`` frames; the actors are then fitted to its decisions by
``steps`` Adam steps on batches of ``batch_size`` slots:

- the sensors by cross-entropy between their scores over the N UAVs (the body's output,
  before the offloading head) and the UAV the reference offloads to;
- the UAVs by the squared error between their actions (heading, speed, one step weight
  per sensor slot; the whole actor, head included) and the reference's, on the UAV
  observations that the reference's offloading builds (:func:`uav_action_error`: the
  heading's error wraps around, since an action of -1 and one of +1 both fly west).

The target actors are set to the fitted actors, and the reference's transitions go into
the replay buffer, so that the critics' first updates see what the actors now do.
Nothing else is fitted: the critics start untrained, as in a run from scratch.
"""
from __future__ import annotations

import logging

import torch
from tensordict import TensorDictBase
from torch import nn

from itdt_rl.baselines.policies import make_baseline
from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.modules import actor_network
from itdt_rl.objectives.behaviour import BehaviourRegularizer, behaviour_losses, uav_action_error

__all__ = ["CLONE_REFERENCES", "behaviour_regularizer", "clone_actors", "reference_rollouts",
           "run_reference_frames", "uav_action_error"]

logger = logging.getLogger(__name__)

#: The references a run can clone (the random policy has nothing to teach; the upper
#: bound's decisions are not a policy's).
CLONE_REFERENCES = ("greedy", "optimum")


def reference_rollouts(reference: str, env_config: ITDTConfig, frames: int, *,
                       num_envs: int = 64, seed: int = 0) -> TensorDictBase:
    """``reference``'s transitions, ``[frames']`` with ``frames' >= frames`` whole episodes.

    Examples:
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3, episode_length=4)
        >>> data = reference_rollouts("greedy", cfg, 20, num_envs=2)
        >>> data.batch_size, data["sensor", "action"].shape
        (torch.Size([24]), torch.Size([24, 3, 2]))
    """
    if reference not in CLONE_REFERENCES:
        raise ValueError(f"train.clone_from must be one of {list(CLONE_REFERENCES)} or null, "
                         f"got {reference!r}")
    env = ITDTEnv(env_config, batch_size=[num_envs], seed=seed)
    policy = make_baseline(reference, env_config)
    episodes = []
    while sum(e.numel() for e in episodes) < frames:
        episodes.append(env.rollout(env_config.episode_length, policy).reshape(-1))
    return torch.cat(episodes)


def run_reference_frames(run) -> TensorDictBase:
    """A run's cloned reference frames: ``train.clone_from`` rolled out for
    ``train.clone_frames`` in ``train.clone_envs`` (else ``train.num_envs``) environments
    of the run's scenario, seeded by the run's seed (so the same frames on resume).

    Examples:
        >>> from itdt_rl.training.config import RunConfig
        >>> run = RunConfig.from_mapping({"env": {"num_uavs": 2, "num_sensors": 3,
        ...     "episode_length": 4}, "train": {"clone_from": "greedy", "clone_frames": 10,
        ...     "clone_envs": 2}})
        >>> run_reference_frames(run).numel()  # whole episodes of 2 x 4 frames: 16 >= 10
        16
    """
    t = run.train
    return reference_rollouts(t.clone_from, run.env, t.clone_frames,
                              num_envs=t.clone_envs or t.num_envs, seed=run.seed)


def behaviour_regularizer(run) -> BehaviourRegularizer | None:
    """TD3+BC's term for a run with ``train.clone_regularization`` (batches of
    ``replay.batch_size``, seeded by the run's seed), its frames loaded later
    (:meth:`BehaviourRegularizer.load`); ``None`` without it.

    Examples:
        >>> from itdt_rl.training.config import RunConfig
        >>> run = RunConfig.from_mapping({"env": {"num_uavs": 2, "num_sensors": 3,
        ...     "episode_length": 4}, "train": {"clone_from": "greedy", "clone_frames": 8,
        ...     "clone_envs": 2, "clone_regularization": 2.5}})
        >>> regularizer = behaviour_regularizer(run)
        >>> regularizer.alpha, regularizer.frames is None
        (2.5, True)
    """
    alpha = run.train.clone_regularization
    if alpha is None:
        return None
    return BehaviourRegularizer(alpha=alpha, batch_size=run.replay.batch_size, seed=run.seed)


def clone_actors(policy: nn.Module, data: TensorDictBase, *, steps: int = 500,
                 batch_size: int = 256, lr: float = 1e-3, seed: int = 0) -> dict[str, float]:
    """Fits the joint policy's actors to the decisions in ``data``; the final losses.

    Examples:
        >>> from itdt_rl.modules import ModelConfig, build_joint_policy
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3, episode_length=4)
        >>> data = reference_rollouts("greedy", cfg, 64, num_envs=4)
        >>> policy = build_joint_policy(cfg, ModelConfig([16], [16], sensor_actor_cells=[16]))
        >>> first = clone_actors(policy, data, steps=1)
        >>> last = clone_actors(policy, data, steps=300)
        >>> last["sensor"] < first["sensor"] and last["uav"] < first["uav"]
        True
    """
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise ValueError(f"train.clone_steps must be a positive integer, got {steps!r}")
    sensor = actor_network(policy.sensor_actor, "sensor")
    uav = actor_network(policy.uav_actor, "uav")
    optimizer = torch.optim.Adam([*sensor.body.parameters(), *uav.parameters()], lr=lr)
    generator = torch.Generator().manual_seed(seed)
    for _ in range(steps):
        idx = torch.randint(data.numel(), (min(batch_size, data.numel()),), generator=generator)
        losses = behaviour_losses(policy, data[idx])
        optimizer.zero_grad()
        sum(losses.values()).backward()
        optimizer.step()
    return {group: loss.item() for group, loss in losses.items()}
