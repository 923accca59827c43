"""Behaviour terms: how far the actors' decisions lie from a reference's, and TD3+BC's
regularized actor loss built on it.

Two users: the behaviour-cloning fit before the RL updates (``train.clone_from``,
:mod:`itdt_rl.training.behaviour_cloning`), and, when ``train.clone_regularization`` is
set, every actor update after it (:class:`BehaviourRegularizer`), so that the updates
improve on the reference's decisions without leaving them (Fujimoto & Gu, "A Minimalist
Approach to Offline Reinforcement Learning", NeurIPS 2021). Both options are beyond the
paper and off by default.
"""
from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torch import nn

from itdt_rl.modules import actor_network


def uav_action_error(actions: torch.Tensor, reference: torch.Tensor) -> torch.Tensor:
    """The mean squared error of UAV actions ``[*, 2 + R]`` (heading, speed, step
    weights) against the reference's, with the heading's error wrapped into [-1, 1): the
    heading is ``action * pi``, so -0.99 and +0.99 are two headings 3.6 degrees apart, not
    1.98 apart. A plain squared error would pull a fit of west-pointing headings (targets
    near -1 and near +1) toward their mean, 0, which flies east.

    Examples:
        >>> a, b = torch.tensor([[0.99, 0.5]]), torch.tensor([[-0.99, 0.5]])
        >>> round(uav_action_error(a, b).item(), 6)  # (0.02^2 + 0^2) / 2
        0.0002
    """
    error = actions - reference
    heading = torch.remainder(error[..., :1] + 1.0, 2.0) - 1.0
    return torch.cat([heading, error[..., 1:]], dim=-1).pow(2).mean()


def behaviour_losses(policy: nn.Module, frames: TensorDictBase,
                     groups: Sequence[str] = ("sensor", "uav")) -> dict[str, torch.Tensor]:
    """Per group in ``groups``, how far the joint policy's actors decide from the
    reference's decisions in ``frames`` (reference transitions ``[b]``):

    - ``"sensor"``: the cross-entropy between the sensors' scores over the N UAVs (the
      body's output, before the offloading head) and the UAV the reference offloads to;
    - ``"uav"``: :func:`uav_action_error` of the UAV actor's actions (head included) on
      the UAV observations that the reference's offloading builds.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules import ModelConfig, build_joint_policy
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3, episode_length=4)
        >>> policy = build_joint_policy(cfg, ModelConfig([8], [8], sensor_actor_cells=[8]))
        >>> frames = ITDTEnv(cfg, batch_size=[4], seed=0).rollout(4, policy).reshape(-1)
        >>> sorted(behaviour_losses(policy, frames, ["uav"]))
        ['uav']
    """
    unknown = [g for g in groups if g not in ("sensor", "uav")]
    if unknown:
        raise ValueError(f"behaviour_losses: unknown group(s) {unknown}; the groups are "
                         "'sensor' and 'uav'")
    losses = {}
    if "sensor" in groups:
        scores = actor_network(policy.sensor_actor, "sensor").body(
            frames["sensor", "observation"])  # [b, R, N]
        chosen = frames["sensor", "action"].argmax(-1)  # [b, R]: the reference's choice
        losses["sensor"] = nn.functional.cross_entropy(scores.flatten(0, -2), chosen.flatten())
    if "uav" in groups:
        actions = actor_network(policy.uav_actor, "uav")(frames["uav", "observation"])
        losses["uav"] = uav_action_error(actions, frames["uav", "action"])
    return losses


class BehaviourRegularizer:
    """TD3+BC's actor loss on a reference's frames: a unit's actor loss ``L`` (``-mean
    Q``) becomes ``lambda * L + B``, where ``B`` is its group's :func:`behaviour_losses`
    on ``batch_size`` reference frames drawn at random and ``lambda = alpha / mean|Q|``
    (detached), so that ``alpha`` weighs the critic's term against the fit whatever the
    scale of Q (TD3+BC's 2.5 in the paper above). Adam's steps do not depend on the
    scale of a loss, so ``alpha`` alone sets the balance. Attached to an updater as its
    ``behaviour`` (:class:`~itdt_rl.updaters.base.ActorCriticUpdater`); with per-agent
    units (``algo.updater.unit=agent``) the term is the whole group's, and only the
    unit's slice of the parameters steps.

    Args:
        frames: the reference's transitions ``[F]``.
        alpha: the weight of the critic's term, > 0; larger leaves the reference sooner.
        batch_size: reference frames per actor loss.
        seed: the seed of the draws.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules import ModelConfig, build_joint_policy
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3, episode_length=4)
        >>> policy = build_joint_policy(cfg, ModelConfig([8], [8], sensor_actor_cells=[8]))
        >>> frames = ITDTEnv(cfg, batch_size=[4], seed=0).rollout(4, policy).reshape(-1)
        >>> regularizer = BehaviourRegularizer(frames, alpha=2.5, batch_size=8)
        >>> q = torch.full((8,), -4.0)  # mean |Q| = 4: lambda = 2.5 / 4
        >>> fit = regularizer(policy, torch.tensor(1.0), q, "uav") - 2.5 / 4
        >>> bool(fit >= 0)
        True
    """

    def __init__(self, frames: TensorDictBase | None = None, *, alpha: float, batch_size: int,
                 seed: int = 0) -> None:
        if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not alpha > 0:
            raise ValueError(f"BehaviourRegularizer: alpha (train.clone_regularization) must "
                             f"be positive, got {alpha!r}")
        self.frames: TensorDictBase | None = None
        self.alpha, self.batch_size = float(alpha), batch_size
        self.generator = torch.Generator().manual_seed(seed)
        if frames is not None:
            self.load(frames)

    def load(self, frames: TensorDictBase) -> None:
        """Takes the reference's frames (a regularizer is built with its updater, before
        the reference is rolled out; its frames arrive as a replay buffer's do)."""
        if frames.numel() == 0:
            raise ValueError("BehaviourRegularizer needs at least one reference frame")
        self.frames = frames.reshape(-1)

    def __call__(self, policy: nn.Module, actor_loss: torch.Tensor, value: torch.Tensor,
                 group: str) -> torch.Tensor:
        """``lambda * actor_loss`` plus ``group``'s fit on a random reference batch."""
        if self.frames is None:
            raise RuntimeError("BehaviourRegularizer: no reference frames loaded (load them "
                               "before the first actor update)")
        idx = torch.randint(self.frames.numel(), (min(self.batch_size, self.frames.numel()),),
                            generator=self.generator)
        fit = behaviour_losses(policy, self.frames[idx].to(actor_loss.device), [group])[group]
        weight = self.alpha / value.detach().abs().mean().clamp_min(1e-6)
        return weight * actor_loss + fit
