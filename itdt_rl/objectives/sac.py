"""The multi-group soft actor-critic loss of HASAC and MASAC.

Like :class:`~itdt_rl.objectives.actor_critic.MultiGroupActorCriticLoss` its critic and
actor terms are separate, with the same ``value_loss(batch)`` and
``actor_loss(batch, live=, from_buffer=)`` interface, so the updaters of
:mod:`itdt_rl.updaters` schedule it unchanged (sequential: HASAC, simultaneous: MASAC). A
third term, :meth:`MultiGroupSACLoss.alpha_loss`, tunes one entropy temperature per group;
the updaters step it after each actor round.

References:
    Haarnoja et al., "Soft Actor-Critic Algorithms and Applications", 2018. Zhong et al.,
    "Heterogeneous-Agent Reinforcement Learning" (HASAC), JMLR 2024. Jang et al.,
    "Categorical Reparameterization with Gumbel-Softmax", ICLR 2017.
"""
from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.envs.utils import ExplorationType, set_exploration_type

from itdt_rl.modules.actors import GUMBEL_TEMPERATURE
from itdt_rl.modules.policy import GROUPS, JointPolicy
from itdt_rl.modules.stochastic import StochasticJointPolicy, make_stochastic_policy
from itdt_rl.objectives.actor_critic import MultiGroupActorCriticLoss
from itdt_rl.objectives.central import CentralCriticsLoss


class MultiGroupSACLoss(CentralCriticsLoss):
    """Soft actor-critic over the joint policy: stochastic actors, twin critics, one
    entropy temperature ``alpha_g = exp(log_alpha_g)`` per group.

    The policy is :func:`~itdt_rl.modules.stochastic.make_stochastic_policy` around the
    given deterministic one (a categorical offloading choice per sensor, a tanh-Gaussian
    per UAV); ``log pi_g`` of a group is the sum over its agents (and action dims).

    Critic term (:meth:`value_loss`): ``a'`` is sampled from the *current* policies (no
    target actors) on the next state, the UAV observation rebuilt from the sampled
    offloading, and ``y = reward_scale * r + gamma * (1 - terminated) * (min_i Q'_i(o', a')
    - sum_g alpha_g log pi_g(a'_g | o'_g))``. With per-UAV value heads (the pooled critic
    on the per-UAV reward shares) the entropy term is split across the heads: head n gets
    UAV n's own ``alpha_uav log pi_uav,n`` plus an even 1/N share of the sensors'
    ``alpha_sensor sum_r log pi_sensor,r``, so the heads' sum carries the whole term. The
    critic with the lowest total is the minimum (per head for the one shared reward), and
    the regression (with a critic's reward split) is that of the TD3 loss.

    Actor term (:meth:`actor_loss`): ``mean(sum_g alpha_g log pi_g(live agents) -
    min_i Q_i(o, a))`` with only the ``live`` agents' samples carrying gradient, the other
    agents sampled fresh or taken from the replay batch (``from_buffer``), as in the TD3
    loss; the temperatures and critics are detached.

    Temperature term (:meth:`alpha_loss`): ``-sum_g log_alpha_g * mean(log pi_g +
    H_g)`` on fresh samples, with target entropies ``H_sensor = sensor_entropy_fraction *
    R log N`` and ``H_uav = uav_entropy_per_dim * N * (2 + R)``.

    Args:
        actor_network: the deterministic joint policy (the stochastic policy's mode), or
            a :class:`~itdt_rl.modules.stochastic.StochasticJointPolicy`.
        qvalue_network: a list of independently initialized critics (or one, expanded).

    Keyword Args:
        num_critics: critics (twin by default).
        gamma, reward_scale: see :class:`~itdt_rl.objectives.central.CentralCriticsLoss`.
        alpha_init: every group's initial temperature.
        alpha_lr: the learning rate the updaters give the temperatures' optimizer.
        sensor_entropy_fraction: the sensors' target entropy per sensor, in units of log N.
        uav_entropy_per_dim: the UAVs' target entropy per action dimension.
        gumbel_temperature: see :class:`~itdt_rl.modules.stochastic.CategoricalOffloading`.
        log_std_init: see :class:`~itdt_rl.modules.stochastic.TanhGaussian`.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules.builders import ModelConfig, build_critics, build_joint_policy
        >>> cfg, model = ITDTConfig(num_uavs=2, num_sensors=3), ModelConfig([16], [16])
        >>> loss = MultiGroupSACLoss(build_joint_policy(cfg, model), build_critics(cfg, model, 2))
        >>> batch = ITDTEnv(cfg, batch_size=[8], seed=0).rollout(3).reshape(-1)
        >>> value, info = loss.value_loss(batch)
        >>> value.shape, info["pred_value"].shape
        (torch.Size([]), torch.Size([2, 24]))
        >>> actor, _ = loss.actor_loss(batch)
        >>> alpha, alpha_info = loss.alpha_loss(batch)
        >>> actor.requires_grad, sorted(alpha_info)
        (True, ['alpha_sensor', 'alpha_uav', 'entropy_sensor', 'entropy_uav'])
    """

    @dataclass
    class _AcceptedKeys(MultiGroupActorCriticLoss._AcceptedKeys):
        """Keys the loss reads and writes, changed through :meth:`set_keys`.

        Attributes:
            reward: the reward, read under ``"next"`` (or its per-UAV shares).
            done: the done flag, read under ``"next"``.
            terminated: the termination flag, read under ``"next"``.
            state_action_value: where the critics write Q(o, a).
            reward_prediction: where a critic that splits Q writes the reward part.
            log_prob: the per-agent log-probabilities under each group.
        """

        log_prob: str = "log_prob"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    out_keys = ["loss_actor", "loss_qvalue", "loss_alpha", "pred_value", "target_value"]  # noqa: RUF012

    actor_network: StochasticJointPolicy
    qvalue_network: TensorDictModule
    actor_network_params: TensorDictParams
    qvalue_network_params: TensorDictParams
    target_actor_network_params: TensorDictParams
    target_qvalue_network_params: TensorDictParams

    def __init__(
        self,
        actor_network: JointPolicy,
        qvalue_network: TensorDictModule | list[TensorDictModule],
        *,
        num_critics: int = 2,
        alpha_init: float = 0.02,
        alpha_lr: float = 3e-4,
        sensor_entropy_fraction: float = 0.5,
        uav_entropy_per_dim: float = -1.0,
        gumbel_temperature: float = GUMBEL_TEMPERATURE,
        log_std_init: float = -0.5,
        **kwargs,
    ) -> None:
        super().__init__(**kwargs)
        for name, value in (("alpha_init", alpha_init), ("alpha_lr", alpha_lr)):
            if not value > 0:
                raise ValueError(f"{name} must be positive, got {value!r}")
        if not isinstance(actor_network, StochasticJointPolicy):
            actor_network = make_stochastic_policy(
                actor_network, gumbel_temperature=gumbel_temperature, log_std_init=log_std_init
            )
        self.convert_to_functional(actor_network, "actor_network")
        self._functional_critics(qvalue_network, num_critics)
        self.alpha_lr = alpha_lr
        self.log_alpha = nn.ParameterDict(
            {g: nn.Parameter(torch.tensor(math.log(alpha_init))) for g in GROUPS}
        )
        config = actor_network.uav_observation.config
        n_uavs, n_sensors = config.num_uavs, config.num_sensors
        self.target_entropy = {
            "sensor": float(sensor_entropy_fraction) * n_sensors * math.log(n_uavs),
            "uav": float(uav_entropy_per_dim) * n_uavs * config.uav_action_dim,
        }
        self.num_uavs = n_uavs

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass  # the soft TD(0) target is computed in value_loss

    @property
    def policy(self) -> StochasticJointPolicy:
        """The stochastic joint policy whose parameters this loss trains."""
        return self.actor_network

    def alpha(self, group: str) -> torch.Tensor:
        """The temperature of ``group`` (detached)."""
        return self.log_alpha[group].detach().exp()

    def alpha_parameters(self) -> Iterator[nn.Parameter]:
        """The temperatures' parameters (for the updater's alpha optimizer)."""
        return iter(self.log_alpha.values())

    def _sample(self, td: TensorDictBase, **kwargs) -> TensorDictBase:
        with set_exploration_type(ExplorationType.RANDOM), \
                self.actor_network_params.to_module(self.actor_network):
            return self.actor_network(td, **kwargs)

    def _log_prob(self, td: TensorDictBase, group: str) -> torch.Tensor:
        return td.get((group, self.tensor_keys.log_prob))

    def _entropy_term(self, td: TensorDictBase, heads: int) -> torch.Tensor:
        """``sum_g alpha_g log pi_g`` as ``heads`` values ``[*B, heads]`` (module docstring)."""
        sensor = self.alpha("sensor") * self._log_prob(td, "sensor").sum(-1, keepdim=True)
        uav = self.alpha("uav") * self._log_prob(td, "uav")  # [*B, N]
        if heads == 1:
            return sensor + uav.sum(-1, keepdim=True)
        if heads == self.num_uavs:
            return uav + sensor / self.num_uavs
        raise ValueError(f"a reward of {heads} terms has no entropy split (1 or N={self.num_uavs})")

    def _detached_critics(self, td: TensorDictBase) -> torch.Tensor:
        """Every critic's Q (the sum of its heads) ``[num_qvalue_nets, *B]``, with its
        parameters detached: one functional call per critic, not ``vmap``, since under
        ``vmap`` a critic cannot see that its inputs carry gradient (the pooled critic
        then takes its gradient-free path)."""
        inputs = td.select(*self.qvalue_network.in_keys)
        values = []
        for i in range(self.num_qvalue_nets):
            params = self.qvalue_network_params[i].detach().flatten_keys(".")
            out = torch.func.functional_call(self.qvalue_network, dict(params.items()), (inputs,))
            values.append(out.get(self.tensor_keys.state_action_value).sum(-1))
        return torch.stack(values)

    # ------------------------------------------------------------------ terms
    def value_loss(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict]:
        """The critics' soft TD loss on a replay batch (see the class docstring)."""
        with torch.no_grad():
            next_td = tensordict.get("next").select(*self.actor_network.in_keys).clone(False)
            self._sample(next_td)
            reward = tensordict.get(("next", self.tensor_keys.reward))
            heads = reward.shape[-1]
            soft_value = self._lowest_target_value(next_td, heads) - self._entropy_term(next_td, heads)
            scaled, target = self._td_target(tensordict, reward, soft_value)
        return self._regression(tensordict, scaled, target)

    def actor_loss(
        self,
        tensordict: TensorDictBase,
        *,
        live: Mapping[str, torch.Tensor] | None = None,
        from_buffer: Mapping[str, torch.Tensor] | None = None,
    ) -> tuple[torch.Tensor, dict]:
        """``mean(sum_g alpha_g log pi_g(live) - min_i Q_i)`` (see the class docstring).

        Keyword Args:
            live: per group, a bool mask over its agents; ``None``: every agent.
            from_buffer: per group, a bool mask of the non-live agents whose actions are
                taken from ``tensordict`` (the replay batch) instead of a fresh sample.
        """
        actor_td = tensordict.select(*self.actor_network.in_keys).clone(False)
        self._sample(actor_td, live=live, from_buffer=from_buffer, buffer=tensordict)
        q = self._detached_critics(actor_td).min(0).values  # [*B]
        entropy = torch.zeros_like(q)
        for group in GROUPS:
            mask = None if live is None else live[group]
            if mask is not None and not bool(mask.any()):
                continue
            log_prob = self._log_prob(actor_td, group)
            if mask is not None:
                log_prob = log_prob * mask.to(log_prob)  # its dtype and device
            entropy = entropy + self.alpha(group) * log_prob.sum(-1)
        return (entropy - q).mean(), {"state_action_value_actor": q.detach()}

    def alpha_loss(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict]:
        """The temperatures' loss on fresh samples (see the class docstring); the info
        holds each group's temperature and entropy estimate ``-mean log pi_g``."""
        with torch.no_grad():
            td = self._sample(tensordict.select(*self.actor_network.in_keys).clone(False))
        loss, info = 0.0, {}
        for group in GROUPS:
            log_prob = self._log_prob(td, group).sum(-1)
            loss = loss - self.log_alpha[group] * (log_prob + self.target_entropy[group]).mean()
            info[f"alpha_{group}"] = float(self.alpha(group))
            info[f"entropy_{group}"] = float(-log_prob.mean())
        return loss, info

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """The three terms with every agent live (a simultaneous update)."""
        loss_qvalue, value_info = self.value_loss(tensordict)
        loss_actor, _ = self.actor_loss(tensordict)
        loss_alpha, _ = self.alpha_loss(tensordict)
        return TensorDict(
            {
                "loss_actor": loss_actor,
                "loss_qvalue": loss_qvalue,
                "loss_alpha": loss_alpha,
                "pred_value": value_info["pred_value"].mean(),
                "target_value": value_info["target_value"].mean(),
            },
            batch_size=[],
        )
