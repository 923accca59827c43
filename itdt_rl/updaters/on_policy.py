"""On-policy updaters: epochs x minibatches of the PPO objective over one collected batch.

What differs between MAPPO/IPPO and HAPPO is the actor round alone, and it is composed
from the off-policy updaters' parts (:mod:`itdt_rl.updaters.units`,
:mod:`itdt_rl.updaters.steps`):

- :class:`SimultaneousPPOUpdater` (MAPPO, IPPO): every minibatch, the units' clipped
  objectives are summed and every actor's optimizer steps once;
- :class:`SequentialPPOUpdater` (HAPPO, Kuba et al., ICLR 2022): the units in a fixed or
  shuffled order, each trained for all its epochs x minibatches with its advantages
  weighted by ``M = prod_{j before it} pi_j^new(a_j | o_j) / pi_j^old(a_j | o_j)`` over
  the units already updated in this round, computed per sample after each update.

The value networks are then fitted for epochs x minibatches of their own (the same for
both).
"""
from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Literal

import torch
from tensordict import TensorDictBase

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.modules.actors import actor_network
from itdt_rl.modules.policy import GROUPS
from itdt_rl.objectives.behaviour import BehaviourRegularizer
from itdt_rl.objectives.ppo import MultiGroupPPOLoss
from itdt_rl.updaters.steps import (
    adam,
    adapt_rate,
    check_round_options,
    clipped_step,
    group_learning_rates,
    has_per_agent_parameters,
    step_one_agent,
)
from itdt_rl.updaters.units import Unit, make_units, round_order


def _positive_int(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return value


def _positive_or_none(name: str, value) -> float | None:
    if value is not None and (isinstance(value, bool) or not value > 0):
        raise ValueError(f"{name} must be positive or None, got {value!r}")
    return value


class OnPolicyUpdater(abc.ABC):
    """One on-policy update of a collected batch: an actor round (the subclass's), then
    the value networks' epochs x minibatches. Minibatches are drawn with torch's RNG.

    Args:
        loss: the multi-group PPO objective.
        env_config: the environment's config (``None``: that of the loss's policy).

    Keyword Args:
        steps: T, the slots each of the B environments collects per iteration: the batch
            of one update is B x T (what :class:`~itdt_rl.training.on_policy.OnPolicyIteration`
            collects; B is ``train.num_envs``).
        epochs: passes over the batch per update (per unit, for the sequential round).
        minibatches: minibatches per pass (the batch's B x T samples split evenly).
        actor_lr: each actor's Adam rate.
        critic_lr: the value networks' Adam rate.
        sensor_actor_lr: the sensors' own rate (``None``: ``actor_lr``). 40x the actors'
            by default: Adam moves each weight by about its rate, and at 5e-4 the 10
            steps of an iteration moved the differences of a sensor's scores across the
            UAVs so little that the sensors' KL stayed near 1e-6 an iteration
            (docs/algorithms.md, "Why the sensors hardly learned").
        max_grad_norm: clip each optimizer's gradient norm (``None``: no clipping).
        unit: ``"group"`` or ``"agent"``: what one actor update covers.
        order: the order of the groups in a round.
        shuffle: shuffle the units at every round instead of ``order``.
        target_kl: stop a group's actor steps for the rest of this update once its
            approximate KL from the collecting policy (TorchRL's ``kl_approx``, the mean of
            ``log pi_old - log pi_new`` over the minibatch and the group's agents, measured
            before each step) exceeds it; ``None``: every epoch and minibatch steps.
            The clipped objective bounds each sample's ratio but not how far many steps
            carry the whole policy: without it the UAVs' KL reached 0.6-1.7 an iteration,
            and the validation utility fell by 300-600 (docs/algorithms.md, "The UAVs'
            KL stop").
        adaptive_kl: the KL from the collecting policy that the rates aim at: before
            each of a group's steps, its rate is divided by 1.5 when the KL measured on
            that minibatch (as for ``target_kl``) exceeds twice this and multiplied by 1.5
            when it is under half, within 1/100 of the configured rate and the configured
            rate (:func:`~itdt_rl.updaters.steps.adapt_rate`); ``None``: constant rates.
            With ``target_kl`` too, the measurement that stops a group's steps also
            lowers its rate, so its next update starts slower (without that, a stop at
            twice the desired KL would keep the rate from ever falling).
            The KL stop cannot bound one step: late in the 27-minute runs a single sensor
            step moved their policy by about 0.08-0.26 as the learned temperature sharpened the
            categorical
            (docs/algorithms.md, "Why the 27-minute runs fall"). Each group's rate is
            logged as ``actor_lr_<group>``.

    Examples:
        >>> sorted(OnPolicyUpdater.__abstractmethods__)
        ['update_actors']
    """

    #: Updates on the batch its policy has just collected (the trainer's on-policy path).
    on_policy = True
    #: No behaviour term on-policy (:attr:`~itdt_rl.updaters.protocol.Updater.behaviour`).
    behaviour: BehaviourRegularizer | None = None

    def __init__(
        self,
        loss: MultiGroupPPOLoss,
        env_config: ITDTConfig | None = None,
        *,
        steps: int = 50,
        epochs: int = 5,
        minibatches: int = 2,
        actor_lr: float = 5e-4,
        critic_lr: float = 5e-4,
        sensor_actor_lr: float | None = 2e-2,
        max_grad_norm: float | None = 10.0,
        unit: Literal["group", "agent"] = "group",
        order: Sequence[str] = ("sensor", "uav"),
        shuffle: bool = False,
        target_kl: float | None = None,
        adaptive_kl: float | None = None,
    ) -> None:
        lrs = group_learning_rates(actor_lr, sensor_actor_lr, critic_lr, GROUPS)
        check_round_options(shuffle, max_grad_norm)
        self.target_kl = _positive_or_none("target_kl", target_kl)
        self.adaptive_kl = _positive_or_none("adaptive_kl", adaptive_kl)
        self.base_rates = dict(lrs)
        self.steps = _positive_int("steps", steps)
        self.epochs = _positive_int("epochs", epochs)
        self.minibatches = _positive_int("minibatches", minibatches)
        self.loss = loss
        config = env_config if env_config is not None else loss.policy.uav_observation.config
        self.n_agents = {"sensor": config.num_sensors, "uav": config.num_uavs}
        self.units: list[Unit] = make_units(self.n_agents, kind=unit, order=order)
        self.shuffle = shuffle
        self.max_grad_norm = max_grad_norm
        self.actor_optimizers = {g: adam(loss.policy.actor(g).parameters(), lrs[g]) for g in GROUPS}
        self.critic_optimizer = adam(loss.value_parameters(), critic_lr)
        self.num_updates = 0

    def minibatch_indices(self, size: int) -> list[torch.Tensor]:
        """A shuffled split of ``range(size)`` into :attr:`minibatches` parts."""
        if size < self.minibatches:
            raise ValueError(f"a batch of {size} samples cannot make {self.minibatches} "
                             "minibatches")
        return list(torch.randperm(size).chunk(self.minibatches))

    def passes(self, size: int):
        """The minibatches' indices of :attr:`epochs` passes over ``range(size)``."""
        for _ in range(self.epochs):
            yield from self.minibatch_indices(size)

    def kl_exceeded(self, info: dict[str, float]) -> bool:
        """Whether a group's diagnostics (:meth:`~itdt_rl.objectives.ppo.MultiGroupPPOLoss.actor_loss`'s)
        show its KL past :attr:`target_kl`: its steps stop for this update.

        Examples:
            >>> from types import SimpleNamespace
            >>> updater = SimpleNamespace(target_kl=0.02)
            >>> OnPolicyUpdater.kl_exceeded(updater, {"kl_approx": 0.05})
            True
            >>> OnPolicyUpdater.kl_exceeded(SimpleNamespace(target_kl=None), {"kl_approx": 9.0})
            False
        """
        return self.target_kl is not None and info["kl_approx"] > self.target_kl

    def adapt(self, group: str, infos: Sequence[dict[str, float]]) -> None:
        """With :attr:`adaptive_kl`, ``group``'s rate for its next step from the mean KL
        of its diagnostics on this minibatch (:func:`~itdt_rl.updaters.steps.adapt_rate`)."""
        if self.adaptive_kl is not None:
            kl = sum(i["kl_approx"] for i in infos) / len(infos)
            adapt_rate(self.actor_optimizers[group], kl, self.adaptive_kl, self.base_rates[group])

    def step_unit(self, unit: Unit, loss: torch.Tensor) -> None:
        """A backward and a step of ``unit``'s optimizer: only ``unit.agent``'s slice of a
        body with one network per agent."""
        optimizer = self.actor_optimizers[unit.group]

        def step() -> None:
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            clipped_step(optimizer, self.max_grad_norm)

        body = actor_network(self.loss.policy.mode.actor(unit.group), unit.group).body
        if unit.agent is not None and has_per_agent_parameters(body):
            step_one_agent(optimizer, step, unit.agent, self.n_agents[unit.group])
        else:
            step()

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """One update on a collected ``[B, T]`` batch whose advantages the loss estimated
        (:meth:`~itdt_rl.objectives.ppo.MultiGroupPPOLoss.estimate_advantages`);
        returns the diagnostics averaged over the minibatches."""
        flat = batch.reshape(-1)
        metrics = self.update_actors(flat)
        values, infos = [], []
        for index in self.passes(flat.shape[0]):
            value_loss, info = self.loss.value_loss(flat[index])
            self.critic_optimizer.zero_grad(set_to_none=True)
            value_loss.backward()
            clipped_step(self.critic_optimizer, self.max_grad_norm)
            values.append(value_loss.item())
            infos.append(info)
        metrics["loss_critic"] = sum(values) / len(values)
        for key in infos[0]:  # the explained variance of each fit the loss reports
            metrics[key] = sum(info[key] for info in infos) / len(infos)
        self.num_updates += 1
        return metrics

    @staticmethod
    def _average(records: list[tuple[str, float, dict[str, float]]],
                 steps: dict[str, int]) -> dict[str, float]:
        """``loss_actor``, each group's ``loss_actor_<group>`` and diagnostics, averaged
        over the records ``(group, loss, info)``, and each group's ``actor_steps_<group>``:
        the optimizer steps it took (fewer than epochs x minibatches per unit after a KL
        stop)."""
        out: dict[str, list[float]] = {"loss_actor": []}
        for group, loss, info in records:
            out["loss_actor"].append(loss)
            out.setdefault(f"loss_actor_{group}", []).append(loss)
            for key, value in info.items():
                out.setdefault(f"{key}_{group}", []).append(value)
        averaged = {k: sum(v) / len(v) for k, v in out.items()}
        return {**averaged, **{f"actor_steps_{g}": float(n) for g, n in steps.items()}}

    def rates(self) -> dict[str, float]:
        """Each group's current actor rate, ``actor_lr_<group>``."""
        return {f"actor_lr_{g}": float(o.param_groups[0]["lr"])
                for g, o in self.actor_optimizers.items()}

    @abc.abstractmethod
    def update_actors(self, flat: TensorDictBase) -> dict[str, float]:
        """The actor round on a flat batch; returns its diagnostics."""

    def state_dict(self) -> dict:
        """The optimizers' states and the update counter."""
        return {
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "actor_optimizers": {g: o.state_dict() for g, o in self.actor_optimizers.items()},
            "num_updates": self.num_updates,
        }

    def load_state_dict(self, state: dict) -> None:
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        for g, o in self.actor_optimizers.items():
            o.load_state_dict(state["actor_optimizers"][g])
        self.num_updates = int(state["num_updates"])


class SimultaneousPPOUpdater(OnPolicyUpdater):
    """MAPPO's and IPPO's actor round: each minibatch, every unit's clipped objective
    on the same data, summed; every actor's optimizer steps once.

    See :class:`OnPolicyUpdater` for the arguments.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> from itdt_rl.modules.builders import build_joint_policy
        >>> from itdt_rl.modules.probabilistic import make_probabilistic_policy
        >>> from itdt_rl.modules.values import make_pooled_value
        >>> config = ITDTConfig(num_uavs=2, num_sensors=3)
        >>> loss = MultiGroupPPOLoss(make_probabilistic_policy(build_joint_policy(config)),
        ...                          make_pooled_value(config))
        >>> updater = SimultaneousPPOUpdater(loss, sensor_actor_lr=1e-3)
        >>> [group["lr"] for group in updater.actor_optimizers["sensor"].param_groups]
        [0.001]
    """

    def update_actors(self, flat: TensorDictBase) -> dict[str, float]:
        records, steps = [], dict.fromkeys(GROUPS, 0)
        active = set(GROUPS)  # the groups whose KL is still within target_kl
        for index in self.passes(flat.shape[0]):
            minibatch, terms = flat[index], {}
            for unit in round_order(self.units, self.shuffle):
                if unit.group not in active:
                    continue
                loss, info = self.loss.actor_loss(minibatch, unit.group, unit.agent)
                terms.setdefault(unit.group, []).append((loss, info))
                records.append((unit.group, loss.item(), info))
            for group, ts in terms.items():  # a stopping KL lowers the rate too
                self.adapt(group, [info for _, info in ts])
            active -= {g for g, ts in terms.items() if any(self.kl_exceeded(i) for _, i in ts)}
            if not active:
                break
            for optimizer in self.actor_optimizers.values():
                optimizer.zero_grad(set_to_none=True)
            sum(loss for g in active for loss, _ in terms[g]).backward()
            for group in active:
                clipped_step(self.actor_optimizers[group], self.max_grad_norm)
                steps[group] += 1
        return {**self._average(records, steps), **self.rates()}


class SequentialPPOUpdater(OnPolicyUpdater):
    """HAPPO's actor round: one unit after another, each for all its epochs x
    minibatches, its advantages weighted per sample by the product of the probability
    ratios (new over collecting policy) of the units updated before it in this round.

    The first unit's weight is 1; after a unit's update the weight is multiplied by
    ``exp(log pi_new - log pi_old)`` of that unit's actions on the whole batch (no
    gradient). ``shuffle=True`` draws the order at every round (HAPPO's random order).

    See :class:`OnPolicyUpdater` for the arguments.

    Examples:
        HAPPO with IPPO's local values, one agent at a time in a random order:

        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules import build_joint_policy
        >>> from itdt_rl.modules.probabilistic import make_probabilistic_policy
        >>> from itdt_rl.modules.values import make_local_value
        >>> config = ITDTConfig(num_uavs=2, num_sensors=3)
        >>> policy = make_probabilistic_policy(build_joint_policy(config))
        >>> values = {"sensor": make_local_value(config, "sensor"),
        ...           "uav": make_local_value(config, "uav")}
        >>> loss = MultiGroupPPOLoss(policy, values, reward="shared")  # IPPO's: local values
        >>> with torch.no_grad():
        ...     rollout = ITDTEnv(config, batch_size=[4], seed=0).rollout(3, policy)
        >>> updater = SequentialPPOUpdater(loss, unit="agent", shuffle=True)
        >>> metrics = updater.update(loss.estimate_advantages(rollout))
        >>> metrics["happo_weight_mean"] > 0
        True
    """

    def update_actors(self, flat: TensorDictBase) -> dict[str, float]:
        weight = torch.ones(flat.shape[0])
        records, weights, steps = [], [], dict.fromkeys(GROUPS, 0)
        for unit in round_order(self.units, self.shuffle):
            for index in self.passes(flat.shape[0]):
                loss, info = self.loss.actor_loss(flat[index], unit.group, unit.agent,
                                                  weight=weight[index])
                records.append((unit.group, loss.item(), info))
                self.adapt(unit.group, [info])  # a stopping KL lowers the rate too
                if self.kl_exceeded(info):  # this unit's steps end; the next unit's begin
                    break
                self.step_unit(unit, loss)
                steps[unit.group] += 1
            with torch.no_grad():
                log_ratio = (self.loss.log_prob(flat, unit.group, unit.agent)
                             - self.loss.stored_log_prob(flat, unit.group, unit.agent))
                weight = weight * log_ratio.exp()
            weights.append(weight)
        metrics = {**self._average(records, steps), **self.rates()}
        last = weights[-2] if len(weights) > 1 else weights[-1]  # the last unit's weight
        metrics["happo_weight_mean"] = float(last.mean())
        metrics["happo_weight_max"] = float(last.max())
        return metrics
