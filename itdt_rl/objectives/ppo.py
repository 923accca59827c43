"""The PPO objective of the groups, from TorchRL's :class:`~torchrl.objectives.ClipPPOLoss`
and its GAE estimator: MAPPO (one centralized value), IPPO (per-agent local values).

One ``ClipPPOLoss`` per group scores that group's clipped surrogate and entropy bonus on
its own distribution (:mod:`itdt_rl.modules.probabilistic`), with ``reduction="none"`` so
that an update unit (a group, or one agent of it) averages its own agents' terms; one
``ClipPPOLoss`` per value network holds its GAE
estimator (:class:`~torchrl.objectives.value.GAE`, or
:class:`~torchrl.objectives.value.MultiAgentGAE` for per-agent values against the shared
team reward, and for ``reward="per_uav"``: the centralized value's per-UAV heads against
each UAV's reward share, GAE per UAV) and its value loss. Truncated episodes (the
environment never terminates) bootstrap from the value of their last next state.

The sequential (HAPPO) weighting is not here: an updater passes each unit's weight, the
product of its predecessors' probability ratios, to :meth:`MultiGroupPPOLoss.actor_loss`,
which multiplies the unit's advantages by it (the weight is positive, so
``min(r w A, clip(r) w A) = w min(r A, clip(r) A)``: the clipped objective weighted by w).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import Tensor, nn
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.utils import ValueEstimators

from itdt_rl.envs import REWARD_KEYS
from itdt_rl.modules.policy import GROUPS, JointPolicy
from itdt_rl.modules.probabilistic import (
    SAMPLE_KEYS,
    ProbabilisticJointPolicy,
    make_probabilistic_policy,
)
from itdt_rl.modules.uav_parts import UAV_PARTS, uav_part_actor
from itdt_rl.modules.values import OWN_TASKS_VALUE, PER_UAV_VALUE
from itdt_rl.objectives.ppo_arguments import (
    ValueKeys,
    check_arguments,
    check_flight_coeff,
    check_slot_model,
    check_weights_credit,
)
from itdt_rl.objectives.ppo_credit import credit_from_uavs, difference_credit, standardized

#: The key of the centralized value's entries (``"state_value"`` and the like at the root).
CENTRAL = "central"
#: Where GAE reads the scaled team reward (under ``"next"``).
SCALED_REWARD = "scaled_reward"
#: Under ``uav_advantage="split"``, the advantage each part of the UAVs' action is credited
#: with (under ``"uav"``): the team's for the flight, the UAV's own for the weights.
PART_ADVANTAGES = {"flight": "team_advantage", "weights": "advantage"}
#: The key of ``value_losses`` that holds the weights' baseline under ``slot``.
OWN_TASKS = "own_tasks"


class MultiGroupPPOLoss(nn.Module):
    """The clipped PPO objective of each group, and the value loss with its GAE.

    Args:
        policy: the probabilistic joint policy, or a deterministic
            :class:`~itdt_rl.modules.policy.JointPolicy` that it is built around
            (:func:`~itdt_rl.modules.probabilistic.make_probabilistic_policy` with
            ``log_std_init`` and ``sensor_temperature``), as the assembly passes it.
        value_network: one module writing ``"state_value"`` ``[*, 1]`` from the joint state
            (MAPPO; :func:`~itdt_rl.modules.values.make_pooled_value` by default), or a
            mapping group -> module writing ``(group, "state_value")`` ``[*, n, 1]`` from
            each agent's own observation (IPPO;
            :func:`~itdt_rl.modules.values.make_local_value`).

    Keyword Args:
        gamma: the discount.
        lmbda: GAE's lambda. 0.5: the UAVs' weights (R of their 2 + R dimensions) act on
            their slot's reward alone, and a longer horizon adds the later slots' variance
            to their advantage (docs/algorithms.md, "Why the UAVs' learning hardly
            helped").
        reward_scale: the factor on the team reward that GAE sees (the values learn the
            scaled return; the off-policy critics' ``reward_scale`` likewise).
        clip_epsilon: the ratio's clip range ``[1 - eps, 1 + eps]``.
        sensor_entropy_coeff: the coefficient of the sensors' entropy bonus (their
            categorical's entropy is at most ``log N``).
        uav_entropy_coeff: the UAVs' (their Gaussian's entropy sums ``2 + R``
            dimensions, and grows without bound with the log-std: none by default).
        loss_critic_type: the value loss's distance (``"l1"``, ``"l2"``, ``"smooth_l1"``).
        clip_value: PPO's value clipping (``None``: none).
        normalize_advantage: standardize each group's advantages over the whole batch
            before any weighting (MAPPO's and HAPPO's practice).
        log_std_init: the UAVs' initial log-std, when ``policy`` is a deterministic joint
            policy (a probabilistic one keeps its own).
        sensor_temperature: the sensors' initial temperature, likewise
            (:class:`~itdt_rl.modules.probabilistic.TemperedScores`; learned).
        uav_density: what the UAVs' log-probability (their ratio) and entropy count,
            likewise: ``"acting"``, the flight and the weights of the sensors offloaded to
            the UAV, the only dimensions the environment reads
            (:class:`~itdt_rl.modules.probabilistic.ActingNormal`), or ``"all"`` ``2 + R``.
        reward: the credit (:data:`~itdt_rl.envs.REWARD_KEYS`): ``"per_uav"``, the
            centralized value's per-UAV heads (``("uav", "state_value")``) each regressed
            on its UAV's own return of reward shares (``("uav", "reward_share")``), GAE per
            UAV, and UAV n's advantage its own (docs/algorithms.md, "Per-UAV credit");
            ``"shared"``, one value of the team reward and its advantage for every agent
            (per-agent local values, IPPO's, need it).
        sensor_advantage: the sensors' credit (:mod:`~itdt_rl.objectives.ppo_credit`):
            under ``reward="per_uav"`` from the UAVs' advantages, ``"offloaded"`` (the
            UAV the sensor offloaded to), ``"team"`` (their sum) or ``"pair"`` (and the
            mode UAV's: docs/algorithms.md, "The sensors' credit from two UAVs"); under
            any ``reward``, ``"difference"``: the slot's reward as it was minus its
            expectation over the sensor's own choice, every other action held, from
            ``slot_model`` (docs/algorithms.md, "The sensors' difference credit").
        uav_advantage: the UAVs' advantage under ``reward="per_uav"``: ``"own"``, UAV
            n's own on its whole acting density, or ``"split"``: two clipped terms, the
            flight's ratio on the team's advantage (a UAV's flight moves which sensors
            offload to it, so its own share rewards taking tasks from the others) and the
            weights' ratio on its own (they act on its own tasks alone). Needs
            ``uav_density="acting"``.
        weights_advantage: under ``uav_advantage="split"``, the weights' own advantage:
            ``"gae"``, UAV n's GAE against the centralized value's head ``v_n(s)``, or
            ``"slot"``, its scaled share of the slot's reward minus ``weights_baseline``'s
            ``b_n(o_n)`` (fitted by :meth:`value_loss` on that share). The weights act on
            their slot's share alone, and given the UAV's own observation (its tasks, their
            data, its position) nothing else moves that share: no later slot's variance,
            no other agent's action, no load the sensors' sampling happened to pile.
        flight_coeff: under ``uav_advantage="split"``, the factor on the flight's clipped
            term (1: as the weights'; 0: the policy gradient leaves the flight's own
            parameters, its head, its centroid lean and its log-std, where they started:
            the centroid prior's flight, :class:`~itdt_rl.modules.set_actors.PerSensorStepActor`;
            the pooled load it reads is the weights' encoder's, which they train). Its KL
            still counts in the group's.
        weights_baseline: the module writing :data:`~itdt_rl.modules.values.OWN_TASKS_VALUE`
            from ``("uav", "observation")`` that ``"slot"`` needs
            (:func:`~itdt_rl.modules.values.make_own_tasks_value`; the assembly builds it).
        slot_model: the callable of a ``[B, T]`` batch returning its counterfactual rewards
            ``[B, T, R, N]`` that ``"difference"`` needs
            (:class:`~itdt_rl.envs.counterfactual.SlotModel`; the assembly builds it).

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules.builders import ModelConfig, build_joint_policy
        >>> from itdt_rl.modules.probabilistic import make_probabilistic_policy
        >>> from itdt_rl.modules.values import make_pooled_value
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> policy = make_probabilistic_policy(build_joint_policy(env.config, ModelConfig([8], [8])))
        >>> loss = MultiGroupPPOLoss(policy, make_pooled_value(env.config, pair_cells=[8]))
        >>> with torch.no_grad():   # collected data carry no graph
        ...     batch = loss.estimate_advantages(env.rollout(3, policy))
        >>> batch["uav", "advantage"].shape
        torch.Size([4, 3, 2, 1])
        >>> objective, info = loss.actor_loss(batch.reshape(-1), "sensor")
        >>> objective.shape, sorted(info)
        (torch.Size([]), ['clip_fraction', 'entropy', 'kl_approx'])
        >>> sorted(loss.value_loss(batch.reshape(-1))[1])
        ['explained_variance']
    """

    #: Trained on the batches its own policy collects (the trainer's on-policy path).
    on_policy = True
    #: The keys the assembly reads beside the arguments (:class:`ValueKeys`).
    assembly_keys = ValueKeys

    def __init__(
        self,
        policy: ProbabilisticJointPolicy | JointPolicy,
        value_network: TensorDictModuleBase | Mapping[str, TensorDictModuleBase],
        *,
        gamma: float = 0.99,
        lmbda: float = 0.5,
        reward_scale: float = 1e-4,
        clip_epsilon: float = 0.2,
        sensor_entropy_coeff: float = 0.01,
        uav_entropy_coeff: float = 0.0,
        loss_critic_type: str = "l2",
        clip_value: float | None = None,
        normalize_advantage: bool = True,
        log_std_init: float = -1.0,
        sensor_temperature: float = 1.0,
        uav_density: str = "acting",
        reward: str = "per_uav",
        sensor_advantage: str = "offloaded",
        uav_advantage: str = "own",
        weights_advantage: str = "gae",
        weights_baseline: TensorDictModuleBase | None = None,
        flight_coeff: float = 1.0,
        slot_model: Callable[[TensorDictBase], Tensor] | None = None,
    ) -> None:
        super().__init__()
        check_arguments(gamma=gamma, lmbda=lmbda, reward_scale=reward_scale,
                        clip_epsilon=clip_epsilon, sensor_entropy_coeff=sensor_entropy_coeff,
                        uav_entropy_coeff=uav_entropy_coeff, loss_critic_type=loss_critic_type,
                        log_std_init=log_std_init, sensor_temperature=sensor_temperature,
                        uav_density=uav_density, reward=reward,
                        sensor_advantage=sensor_advantage, uav_advantage=uav_advantage)
        check_weights_credit(weights_advantage, weights_baseline, uav_advantage)
        check_flight_coeff(flight_coeff, uav_advantage)
        check_slot_model(sensor_advantage, slot_model)
        if isinstance(policy, JointPolicy):
            policy = make_probabilistic_policy(policy, log_std_init=log_std_init,
                                               sensor_temperature=sensor_temperature,
                                               uav_density=uav_density)
        if not isinstance(policy, ProbabilisticJointPolicy):
            raise ValueError(  # noqa: TRY004 (a config error)
                f"policy must be a ProbabilisticJointPolicy or a JointPolicy, got {type(policy).__name__}")
        coeffs = {"sensor": sensor_entropy_coeff, "uav": uav_entropy_coeff}
        if isinstance(value_network, TensorDictModuleBase):
            values = {CENTRAL: value_network}
        elif isinstance(value_network, Mapping) and sorted(value_network) == sorted(GROUPS):
            values = dict(value_network)
        else:
            raise ValueError("value_network must be one module (a centralized value) or one "
                             f"per group of {list(GROUPS)}, got {value_network!r}")
        self.per_uav = reward == "per_uav"
        if self.per_uav and PER_UAV_VALUE not in getattr(values.get(CENTRAL), "out_keys", ()):
            raise ValueError(
                "reward='per_uav' needs a centralized value with one head per UAV, writing "
                f"{PER_UAV_VALUE} (algo.objective.value=pooled); use reward='shared'")
        self.sensor_advantage = sensor_advantage
        self.slot_model = slot_model
        self.policy = policy
        self.reward_scale = float(reward_scale)
        self.normalize_advantage = bool(normalize_advantage)
        self.actor_losses = nn.ModuleDict()
        for group in GROUPS:
            loss = ClipPPOLoss(policy.actor(group), None, clip_epsilon=clip_epsilon,
                               entropy_coeff=float(coeffs[group]), functional=False,
                               reduction="none")
            loss.set_keys(action=SAMPLE_KEYS[group], sample_log_prob=(group, "log_prob"),
                          advantage=(group, "advantage"))
            self.actor_losses[group] = loss
        self.split_uav = uav_advantage == "split"
        self.part_coeffs = {"flight": float(flight_coeff), "weights": 1.0}
        self.part_advantages = dict(PART_ADVANTAGES)
        if weights_advantage == "slot":
            self.part_advantages["weights"] = "slot_advantage"
        self.uav_part_losses = nn.ModuleDict()
        for part in UAV_PARTS if self.split_uav else ():
            # the parts share the UAV actor's parameters; only their densities differ
            loss = ClipPPOLoss(uav_part_actor(policy, part), None, clip_epsilon=clip_epsilon,
                               entropy_coeff=float(coeffs["uav"]), functional=False,
                               reduction="none")
            loss.set_keys(action=SAMPLE_KEYS["uav"], sample_log_prob=("uav", f"log_prob_{part}"),
                          advantage=("uav", self.part_advantages[part]))
            self.uav_part_losses[part] = loss
        self.value_losses = nn.ModuleDict()
        for name, network in values.items():
            # ClipPPOLoss needs an actor; only its value estimator and loss_critic are used
            loss = ClipPPOLoss(policy.actor("sensor"), network, entropy_bonus=False,
                               functional=False, loss_critic_type=loss_critic_type,
                               clip_value=clip_value)
            prefix = ("uav",) if self.per_uav else () if name == CENTRAL else (name,)
            loss.set_keys(value=(*prefix, "state_value"), advantage=(*prefix, "advantage"),
                          value_target=(*prefix, "value_target"),
                          reward=("uav", SCALED_REWARD) if self.per_uav else SCALED_REWARD)
            # GAE per agent (per-agent values against one team reward, or per-UAV ones
            # against each UAV's share)
            kind = ValueEstimators.MAGAE if prefix else ValueEstimators.GAE
            # no vmap over the value network: its fallback for in-place ops is slower
            loss.make_value_estimator(kind, gamma=gamma, lmbda=lmbda, deactivate_vmap=True)
            self.value_losses[name] = loss
        self._reads_uav_observation = any(
            ("uav", "observation") in n.in_keys for n in values.values())
        if weights_baseline is not None:  # fitted by value_loss, on its own target
            loss = ClipPPOLoss(policy.actor("sensor"), weights_baseline, entropy_bonus=False,
                               functional=False, loss_critic_type=loss_critic_type)
            loss.set_keys(value=OWN_TASKS_VALUE, value_target=("uav", "own_tasks_target"))
            self.value_losses[OWN_TASKS] = loss

    @property
    def central(self) -> bool:
        """Whether the value is centralized (MAPPO) rather than per agent (IPPO)."""
        return CENTRAL in self.value_losses

    @torch.no_grad()
    def estimate_advantages(self, batch: TensorDictBase) -> TensorDictBase:
        """Writes GAE's advantages and value targets into a ``[B, T]`` batch, and each
        group's ``(group, "advantage")`` ``[B, T, n, 1]`` (standardized if configured).

        A value on the UAVs' observations needs the next state's, which depends on the
        next slot's offloading: it is built from the sensors' current policy there.
        """
        if batch.ndim != 2:
            raise ValueError(f"estimate_advantages needs a [B, T] batch, got {list(batch.shape)}")
        if self._reads_uav_observation:
            nxt = batch.get("next").select(*self.policy.in_keys, strict=False).clone(False)
            self.policy.sensor_actor(nxt)
            self.policy.uav_observation(nxt)
            batch.set(("next", "uav", "observation"), nxt.get(("uav", "observation")))
        if self.per_uav:
            share = batch.get(("next", *REWARD_KEYS["per_uav"])).unsqueeze(-1)  # [B, T, N, 1]
            batch.set(("next", "uav", SCALED_REWARD), share * self.reward_scale)
        else:
            batch.set(("next", SCALED_REWARD), batch.get(("next", "reward")) * self.reward_scale)
        for name, loss in self.value_losses.items():
            if name != OWN_TASKS:
                loss.value_estimator(batch)
        per_uav = batch.get(("uav", "advantage")) if self.per_uav else None
        for group in GROUPS:
            batch.set((group, "advantage"),
                      self._normalized(self._group_advantage(batch, group, per_uav)))
        if self.split_uav:
            team = per_uav.sum(-2, keepdim=True).expand_as(per_uav)
            batch.set(("uav", self.part_advantages["flight"]), self._normalized(team))
            if OWN_TASKS in self.value_losses:
                batch.set(("uav", "slot_advantage"), self._slot_advantage(batch))
            # the collecting policy's flight part; the weights' is the rest of the stored total
            flight = self.uav_part_losses["flight"].actor_network.get_dist(
                batch.clone(False)).log_prob(batch.get(SAMPLE_KEYS["uav"]))
            batch.set(("uav", "log_prob_flight"), flight)
            batch.set(("uav", "log_prob_weights"), batch.get(("uav", "log_prob")) - flight)
        return batch

    def _normalized(self, advantage: Tensor) -> Tensor:
        """Standardized over the whole batch if configured, contiguous."""
        return (standardized(advantage) if self.normalize_advantage else advantage).contiguous()

    def _group_advantage(self, batch: TensorDictBase, group: str, per_uav: Tensor | None
                         ) -> Tensor:
        """``[B, T, n, 1]`` before normalization: the sensors' credit where it is their
        own, UAV n's own under ``reward="per_uav"``, else the centralized value's or each
        agent's local value's advantage."""
        if group == "sensor" and (self.slot_model is not None or per_uav is not None):
            return self._sensor_advantage(batch, per_uav)
        if per_uav is not None:
            return per_uav
        if self.central:
            advantage = batch.get("advantage").unsqueeze(-2)
            return advantage.expand(*batch.get(group).batch_size, 1)
        return batch.get((group, "advantage"))

    def _sensor_advantage(self, batch: TensorDictBase, per_uav: Tensor | None) -> Tensor:
        """The sensors' credit ``[B, T, R, 1]`` of ``sensor_advantage``; the collecting
        policy's distribution is the current one (the trainer estimates before any update)."""
        chosen = batch.get(SAMPLE_KEYS["sensor"]).argmax(-1, keepdim=True)
        if self.sensor_advantage in ("team", "offloaded"):
            return credit_from_uavs(per_uav, chosen, self.sensor_advantage)
        logits = self.policy.actor("sensor").get_dist(batch.clone(False)).logits
        if self.sensor_advantage == "pair":
            return credit_from_uavs(per_uav, chosen, "pair", mode=logits.argmax(-1, keepdim=True))
        rewards = self.slot_model(batch)  # [B, T, R, N]
        return difference_credit(rewards, logits.softmax(-1), chosen) * self.reward_scale

    def _slot_advantage(self, batch: TensorDictBase) -> Tensor:
        """``c share_n,t - b_n(o_n,t)`` ``[B, T, N, 1]`` (standardized if configured): the
        UAV's scaled share of the slot's reward against the baseline of its own
        observation; writes the baseline's regression target, the scaled share."""
        target = batch.get(("next", "uav", SCALED_REWARD))
        batch.set(("uav", "own_tasks_target"), target)
        baseline = self.value_losses[OWN_TASKS].critic_network(batch.clone(False))
        advantage = target - baseline.get(OWN_TASKS_VALUE)
        return self._normalized(advantage)

    def actor_loss(self, batch: TensorDictBase, group: str, agent: int | None = None,
                   weight: Tensor | None = None) -> tuple[Tensor, dict[str, float]]:
        """The clipped objective minus the entropy bonus of ``group`` (of its ``agent``
        alone if given: an update unit), averaged over its agents and the samples of a
        flat batch; the advantages times ``weight`` ``[M]`` if given (HAPPO's product of
        the predecessors' ratios). Diagnostics of the group."""
        split = group == "uav" and self.split_uav
        if weight is not None:
            batch = batch.clone(False)
            for key in self.part_advantages.values() if split else ("advantage",):
                batch.set((group, key), batch.get((group, key)) * weight.view(-1, 1, 1))
        losses = self.uav_part_losses if split else {group: self.actor_losses[group]}
        outs = [loss(batch) for loss in losses.values()]
        coeffs = [self.part_coeffs.get(name, 1.0) for name in losses]
        terms = sum(c * (o.get("loss_objective") + o.get("loss_entropy"))
                    for c, o in zip(coeffs, outs))  # [M, n]
        if agent is not None:
            terms = terms[..., agent]
        # the parts' densities are independent: their KLs and entropies add up
        info = {k: sum(float(o.get(k)) for o in outs) for k in ("entropy", "kl_approx")}
        info["clip_fraction"] = sum(float(o.get("clip_fraction")) for o in outs) / len(outs)
        return terms.mean(), info

    def log_prob(self, batch: TensorDictBase, group: str, agent: int | None = None) -> Tensor:
        """The current policy's log-probability ``[M]`` of the stored actions of
        ``group`` (or of its ``agent``), summed over its agents: a joint log-probability,
        what HAPPO's ratios compare."""
        dist = self.policy.actor(group).get_dist(batch.clone(False))
        return self._agents(dist.log_prob(batch.get(SAMPLE_KEYS[group])), agent)

    def stored_log_prob(self, batch: TensorDictBase, group: str, agent: int | None = None
                        ) -> Tensor:
        """The collecting policy's log-probability ``[M]``, as :meth:`log_prob`."""
        return self._agents(batch.get((group, "log_prob")), agent)

    @staticmethod
    def _agents(log_prob: Tensor, agent: int | None) -> Tensor:
        return log_prob[..., agent] if agent is not None else log_prob.sum(-1)

    def value_loss(self, batch: TensorDictBase) -> tuple[Tensor, dict[str, float]]:
        """The value networks' loss on a batch holding their targets (summed over the
        networks), and their explained variance (averaged over networks and agents)."""
        total, explained, info = 0.0, [], {}
        for name, loss in self.value_losses.items():
            value_loss, _, variance = loss.loss_critic(batch)
            total = total + value_loss.mean()
            if name == OWN_TASKS:
                info["explained_variance_own_tasks"] = float(variance.mean())
            else:
                explained.append(variance.mean())
        return total, {"explained_variance": float(torch.stack(explained).mean()), **info}

    def value_parameters(self) -> list[nn.Parameter]:
        """The value networks' parameters (what the critic optimizer steps)."""
        return [p for loss in self.value_losses.values() for p in loss.critic_network.parameters()]
