"""The shared off-policy update step: critic every step, actors every ``policy_delay``."""
from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from typing import Literal

import torch
from tensordict import TensorDictBase
from torchrl.objectives import SoftUpdate

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.modules.policy import GROUPS
from itdt_rl.objectives.actor_critic import MultiGroupActorCriticLoss
from itdt_rl.objectives.behaviour import BehaviourRegularizer
from itdt_rl.updaters.steps import (
    adam,
    check_round_options,
    clipped_step,
    group_learning_rates,
)
from itdt_rl.updaters.units import Unit, make_units, round_order

#: The learning-rate schedules (``lr_decay``) by name.
LR_DECAYS = ("constant", "linear", "cosine")


def decay_factor(kind: str, update: int, horizon: int | None, final: float) -> float:
    """The factor on the initial learning rates at update ``update`` (0: the first):
    ``constant`` 1; ``linear`` and ``cosine`` from 1 down to ``final`` over ``horizon``
    updates, then ``final``.

    Examples:
        >>> [round(decay_factor("linear", u, 100, 0.1), 3) for u in (0, 50, 100, 500)]
        [1.0, 0.55, 0.1, 0.1]
        >>> [round(decay_factor("cosine", u, 100, 0.0), 3) for u in (0, 25, 50, 100)]
        [1.0, 0.854, 0.5, 0.0]
    """
    if kind == "constant":
        return 1.0
    done = min(update / horizon, 1.0)
    if kind == "linear":
        return 1.0 - (1.0 - final) * done
    return final + (1.0 - final) * 0.5 * (1.0 + math.cos(math.pi * done))


class ActorCriticUpdater(abc.ABC):
    """One update step, read top to bottom: critic loss and step; every ``policy_delay``
    steps an actor round (what the subclass defines), a temperature step when the loss
    has one, and a soft target update.

    A loss with entropy temperatures (the soft actor-critic's) has ``alpha_loss(batch)``
    and ``alpha_parameters()`` (and optionally ``alpha_lr``, default ``actor_lr``): the
    updater then keeps an ``alpha_optimizer`` (Adam) and steps it after each actor round.

    Args:
        loss: the multi-group loss.
        env_config: the environment's config (its numbers of sensors and UAVs: the agents
            of each group).

    Keyword Args:
        actor_lr: learning rate of every actor's Adam optimizer (one per group).
        sensor_actor_lr: the sensor group's own rate (``None``: ``actor_lr``); 3x the
            actors' rate by default: the offloading must move away from the distance
            prior faster than the flight and steps change (docs/learning.md).
        critic_lr: learning rate of the critics' Adam optimizer.
        policy_delay: an actor round every ``policy_delay`` critic updates.
        tau: the soft target update rate (TorchRL's :class:`~torchrl.objectives.SoftUpdate`).
        unit: ``"group"`` or ``"agent"``: what one actor update covers.
        order: the order of groups in a round.
        shuffle: shuffle the units at every round (HARL's default) instead of ``order``.
        teammates: where the non-live agents' actions come from: ``"policy"`` (current
            parameters) or ``"buffer"`` (the replay batch).
        max_grad_norm: clip each optimizer's gradient norm (``None``: no clipping).
        lr_decay: the schedule of the critics' and actors' rates over the updates
            (:func:`decay_factor`): ``"constant"`` (the paper's), ``"linear"`` or
            ``"cosine"`` from the rates above down to ``lr_final_fraction`` of them over
            ``lr_decay_updates`` updates. It is a function of :attr:`num_updates`, so a
            resumed run continues it; the entropy temperature's rate does not decay.
        lr_decay_updates: the updates over which the rates decay (a positive integer,
            needed by a schedule other than ``"constant"``).
        lr_final_fraction: the rates' final fraction of their initial values, in [0, 1].
        critic_warmup_updates: the first this many updates train the critics alone (no
            actor round; the targets still follow every ``policy_delay`` updates), so that
            actors that start from a fit (``train.clone_from``) or another run's weights
            are first judged by critics that have seen their data, not by untrained ones.
            0 (the paper's): actor rounds from the first update on. Beyond the paper.
        behaviour: TD3+BC's term on a reference's frames, added to each actor unit's loss
            (``train.clone_regularization``; :class:`BehaviourRegularizer`, whose frames
            may be loaded after construction); ``None``: no term. Given by the trainer,
            not a config key.

    Examples:
        Subclasses define :meth:`update_actors`; see
        :class:`~itdt_rl.updaters.SequentialUpdater` and
        :class:`~itdt_rl.updaters.SimultaneousUpdater`.

        >>> sorted(ActorCriticUpdater.__abstractmethods__)
        ['update_actors']
    """

    def __init__(
        self,
        loss: MultiGroupActorCriticLoss,
        env_config: ITDTConfig,
        *,
        actor_lr: float = 1e-4,
        sensor_actor_lr: float | None = 3e-4,
        critic_lr: float = 1e-3,
        policy_delay: int = 2,
        tau: float = 0.005,
        unit: Literal["group", "agent"] = "group",
        order: Sequence[str] = ("sensor", "uav"),
        shuffle: bool = False,
        teammates: Literal["policy", "buffer"] = "policy",
        max_grad_norm: float | None = None,
        lr_decay: Literal["constant", "linear", "cosine"] = "constant",
        lr_decay_updates: int | None = None,
        lr_final_fraction: float = 0.1,
        critic_warmup_updates: int = 0,
        behaviour: BehaviourRegularizer | None = None,
    ) -> None:
        lrs = group_learning_rates(actor_lr, sensor_actor_lr, critic_lr, GROUPS)
        check_round_options(shuffle, max_grad_norm)
        if isinstance(policy_delay, bool) or not isinstance(policy_delay, int) or policy_delay < 1:
            raise ValueError(f"policy_delay must be a positive integer, got {policy_delay!r}")
        if not 0 < tau <= 1:
            raise ValueError(f"tau must be in (0, 1], got {tau!r}")
        if teammates not in ("policy", "buffer"):
            raise ValueError(f"teammates must be 'policy' or 'buffer', got {teammates!r}")
        if lr_decay not in LR_DECAYS:
            raise ValueError(f"lr_decay must be one of {list(LR_DECAYS)}, got {lr_decay!r}")
        if lr_decay != "constant" and (isinstance(lr_decay_updates, bool) or not isinstance(
                lr_decay_updates, int) or lr_decay_updates < 1):
            raise ValueError(f"lr_decay_updates must be a positive integer with lr_decay="
                             f"{lr_decay!r}, got {lr_decay_updates!r}")
        if not 0.0 <= lr_final_fraction <= 1.0:
            raise ValueError(f"lr_final_fraction must be in [0, 1], got {lr_final_fraction!r}")
        if (isinstance(critic_warmup_updates, bool) or not isinstance(critic_warmup_updates, int)
                or critic_warmup_updates < 0):
            raise ValueError("critic_warmup_updates must be a non-negative integer, got "
                             f"{critic_warmup_updates!r}")
        self.critic_warmup_updates = critic_warmup_updates
        self.lr_decay, self.lr_decay_updates = lr_decay, lr_decay_updates
        self.lr_final_fraction = float(lr_final_fraction)
        self.loss = loss
        policy = loss.policy
        self.n_agents = {"sensor": env_config.num_sensors, "uav": env_config.num_uavs}
        self.units: list[Unit] = make_units(self.n_agents, kind=unit, order=order)
        self.shuffle = bool(shuffle)
        self.teammates = teammates
        self.policy_delay = policy_delay
        self.max_grad_norm = max_grad_norm
        self.critic_optimizer = adam(loss.qvalue_network_params.values(True, True), critic_lr)
        self.actor_optimizers = {g: adam(policy.actor(g).parameters(), lrs[g]) for g in GROUPS}
        self.alpha_optimizer: torch.optim.Optimizer | None = None
        if callable(getattr(loss, "alpha_loss", None)):
            self.alpha_optimizer = adam(loss.alpha_parameters(), getattr(loss, "alpha_lr", actor_lr))
        self.target_updater = SoftUpdate(loss, tau=tau)
        self.num_updates = 0
        #: TD3+BC's term on a reference's frames, added to each actor unit's loss when
        #: set (``train.clone_regularization``; :class:`BehaviourRegularizer`).
        self.behaviour = behaviour
        self._initial_lrs = {id(o): [g["lr"] for g in o.param_groups]
                             for o in (self.critic_optimizer, *self.actor_optimizers.values())}

    def _schedule_learning_rates(self) -> float:
        """Sets the critics' and actors' rates for the next update (``lr_decay``); returns
        their factor on the initial rates."""
        if self.lr_decay == "constant":
            return 1.0
        factor = decay_factor(self.lr_decay, self.num_updates, self.lr_decay_updates,
                              self.lr_final_fraction)
        for optimizer in (self.critic_optimizer, *self.actor_optimizers.values()):
            for group, lr in zip(optimizer.param_groups, self._initial_lrs[id(optimizer)]):
                group["lr"] = lr * factor
        return factor

    def _step(self, optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> None:
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self._clipped_step(optimizer)

    def _clipped_step(self, optimizer: torch.optim.Optimizer) -> None:
        """Clips the optimizer's gradient norm (if configured), then steps it."""
        clipped_step(optimizer, self.max_grad_norm)

    def round_units(self) -> list[Unit]:
        """The units of the next actor round, in order (shuffled with torch's RNG)."""
        return round_order(self.units, self.shuffle)

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """One update step on a replay batch; returns scalar metrics."""
        lr_factor = self._schedule_learning_rates()
        value_loss, info = self.loss.value_loss(batch)
        self._step(self.critic_optimizer, value_loss)
        self.num_updates += 1
        pred = info["pred_value"]
        metrics = {
            "loss_critic": value_loss.item(),
            "q_mean": pred.mean().item(),
            "q_min": pred.min().item(),
            "q_max": pred.max().item(),
            "target_mean": info["target_value"].mean().item(),
        }
        if self.lr_decay != "constant":
            metrics["lr_factor"] = lr_factor
        if self.num_updates % self.policy_delay == 0:
            if self.num_updates > self.critic_warmup_updates:
                metrics["loss_actor"] = self.update_actors(batch)
                if self.alpha_optimizer is not None:
                    alpha_loss, alpha_info = self.loss.alpha_loss(batch)
                    self._step(self.alpha_optimizer, alpha_loss)
                    metrics["loss_alpha"] = alpha_loss.item()
                    metrics.update(alpha_info)
            self.target_updater.step()
        return metrics

    def unit_actor_loss(self, batch: TensorDictBase, unit: Unit,
                        live: dict[str, torch.Tensor],
                        from_buffer: dict[str, torch.Tensor] | None) -> torch.Tensor:
        """``unit``'s actor loss on ``batch`` (its ``live`` agents carrying gradient),
        regularized toward the reference's decisions when :attr:`behaviour` is set."""
        loss, info = self.loss.actor_loss(batch, live=live, from_buffer=from_buffer)
        if self.behaviour is not None:
            loss = self.behaviour(self.loss.policy, loss, info["state_action_value_actor"],
                                  unit.group)
        return loss

    @abc.abstractmethod
    def update_actors(self, batch: TensorDictBase) -> float:
        """One actor round; returns the mean actor loss over its units."""

    def state_dict(self) -> dict:
        """Optimizer states, the update counter (targets live in the loss) and, with a
        :attr:`behaviour` term, its generator's state."""
        state = {
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "actor_optimizers": {g: o.state_dict() for g, o in self.actor_optimizers.items()},
            "num_updates": self.num_updates,
        }
        if self.alpha_optimizer is not None:
            state["alpha_optimizer"] = self.alpha_optimizer.state_dict()
        if self.behaviour is not None:  # where its draws of reference frames stand
            state["behaviour_rng"] = self.behaviour.generator.get_state()
        return state

    def load_state_dict(self, state: dict) -> None:
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        for g, o in self.actor_optimizers.items():
            o.load_state_dict(state["actor_optimizers"][g])
        if self.alpha_optimizer is not None:
            self.alpha_optimizer.load_state_dict(state["alpha_optimizer"])
        if self.behaviour is not None:
            self.behaviour.generator.set_state(state["behaviour_rng"])
        self.num_updates = int(state["num_updates"])
