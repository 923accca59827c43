"""Multi-group deterministic actor-critic losses: TD3 (twin critics) and DDPG (one critic).

Neither TorchRL nor BenchMARL has a loss whose joint action runs through a pipeline of
groups (here: sensor actors -> UAV observation -> UAV actors) and whose actor term can be
asked for one unit (a group, or one agent) at a time. :class:`MultiGroupActorCriticLoss`
does both; the updaters in :mod:`itdt_rl.updaters` schedule its two terms.

References:
    Fujimoto et al., "Addressing Function Approximation Error in Actor-Critic Methods"
    (TD3), ICML 2018. Lillicrap et al., "Continuous control with deep reinforcement
    learning" (DDPG), ICLR 2016. Lowe et al., "Multi-Agent Actor-Critic for Mixed
    Cooperative-Competitive Environments" (MADDPG), NeurIPS 2017.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey

from itdt_rl.modules.policy import JointPolicy
from itdt_rl.objectives.central import CentralCriticsLoss


class MultiGroupActorCriticLoss(CentralCriticsLoss):
    """Centralized critics and a joint policy of several groups (TD3 or DDPG style).

    Critic term (:meth:`value_loss`): the next joint action comes from the target actors
    through the joint pipeline, each group's target action smoothed with
    ``clip(N(0, policy_noise), -noise_clip, noise_clip)`` then clipped to [-1, 1] (no
    smoothing when ``policy_noise == 0``);
    ``y = reward_scale * r + gamma * (1 - terminated) * min_i Q'_i(o', a')``, so a
    time-limit truncation bootstraps; the loss is the sum over critics of the mean
    squared error against ``y``.

    Value heads: a critic may write K values ``[*, K]`` (e.g. one per UAV, see
    :class:`~itdt_rl.modules.pooled_critic.PooledCritic`) whose sum is Q. With a reward
    key of K terms (``reward_key=("uav", "reward_share")``, the per-UAV shares of
    the reward) each head is regressed on its own term, ``y_k = reward_scale * r_k +
    gamma * (1 - terminated) * Q'_{i*,k}`` with ``i*`` the critic whose total is lowest
    (the hybrid reward architecture of van Seijen et al., 2017); with the one shared
    reward the heads' sum is regressed on it. The actor term maximizes the sum.

    Reward split: a critic that also writes ``"reward_prediction"`` (``r^``, its
    estimate of this slot's scaled reward, with ``Q = r^ + c``) has ``r^`` regressed on
    ``reward_scale * r`` and ``c = Q - r^`` on ``gamma * (1 - terminated) * Q'``: the
    same fixed point as the plain TD loss, with the slot's reward learned by regression.

    Actor term (:meth:`actor_loss`): ``-mean Q_1(o, a)`` with a joint action in which
    only the ``live`` agents carry gradient; the others come from the current policy or,
    where ``from_buffer`` says so, from the replay batch. The UAV observation is always
    rebuilt from the sensor actions of the joint action. The critics' parameters are
    detached here, so the actor term never moves a critic.

    Args:
        actor_network: the joint policy.
        qvalue_network: one critic, or a list of ``num_critics`` independently
            initialized critics (their parameters are stacked and run with ``vmap``).

    Keyword Args:
        num_critics: 2 for TD3's twin critics, 1 for DDPG.
        policy_noise: std of the target policy smoothing noise (0 disables it).
        noise_clip: the smoothing noise is clipped to +-noise_clip.
        gamma, reward_scale, reward_key: see
            :class:`~itdt_rl.objectives.central.CentralCriticsLoss`.

    Its defaults are TD3's (:class:`MultiGroupTD3Loss` is this loss by its name).

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules.builders import ModelConfig, build_critics, build_joint_policy
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3)
        >>> env = ITDTEnv(cfg, batch_size=[8], seed=0)
        >>> model = ModelConfig(actor_cells=[16], critic_cells=[16])
        >>> loss = MultiGroupTD3Loss(build_joint_policy(cfg, model), build_critics(cfg, model, 2))
        >>> batch = env.rollout(3).reshape(-1)
        >>> value, info = loss.value_loss(batch)
        >>> value.shape, info["pred_value"].shape
        (torch.Size([]), torch.Size([2, 24]))
        >>> actor, _ = loss.actor_loss(batch, live={"sensor": torch.ones(3, dtype=torch.bool),
        ...                                         "uav": torch.zeros(2, dtype=torch.bool)})
        >>> actor.requires_grad
        True
    """

    @dataclass
    class _AcceptedKeys:
        """Keys the loss reads and writes, changed through :meth:`set_keys`.

        Attributes:
            reward: the shared reward, read under ``"next"``.
            done: the done flag, read under ``"next"``.
            terminated: the termination flag, read under ``"next"`` (truncation is not
                termination: the target bootstraps through it).
            state_action_value: where the critics write Q(o, a).
            reward_prediction: where a critic that splits Q into this slot's reward and
                the continuation writes the reward part (absent: no split).
        """

        reward: NestedKey = "reward"
        done: NestedKey = "done"
        terminated: NestedKey = "terminated"
        state_action_value: NestedKey = "state_action_value"
        reward_prediction: NestedKey = "reward_prediction"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    out_keys = ["loss_actor", "loss_qvalue", "pred_value", "target_value"]

    actor_network: JointPolicy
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
        policy_noise: float = 0.2,
        noise_clip: float = 0.5,
        **kwargs,
    ) -> None:
        super().__init__(**kwargs)
        if policy_noise < 0 or noise_clip < 0:
            raise ValueError(
                f"policy_noise and noise_clip must be non-negative, got {policy_noise!r}, "
                f"{noise_clip!r}"
            )
        self.convert_to_functional(actor_network, "actor_network", create_target_params=True)
        self._functional_critics(qvalue_network, num_critics)
        self.policy_noise = float(policy_noise)
        self.noise_clip = float(noise_clip)

    # ------------------------------------------------------------------ helpers
    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass  # the TD(0) target is computed in value_loss

    @property
    def policy(self) -> JointPolicy:
        """The joint policy whose parameters this loss trains."""
        return self.actor_network

    def _smooth(self, group: str, action: torch.Tensor) -> torch.Tensor:
        noise = (torch.randn_like(action) * self.policy_noise).clamp(
            -self.noise_clip, self.noise_clip
        )
        return (action + noise).clamp(-1.0, 1.0)

    # ------------------------------------------------------------------ terms
    def value_loss(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict]:
        """The critics' TD loss on a replay batch (see the class docstring)."""
        with torch.no_grad():
            next_td = tensordict.get("next").select(*self.actor_network.in_keys).clone(False)
            smooth = self._smooth if self.policy_noise > 0 else None
            with self.target_actor_network_params.to_module(self.actor_network):
                self.actor_network(next_td, perturb=smooth)
            reward = tensordict.get(("next", self.tensor_keys.reward))
            next_value = self._lowest_target_value(next_td, reward.shape[-1])
            scaled, target = self._td_target(tensordict, reward, next_value)
        return self._regression(tensordict, scaled, target)

    def actor_loss(
        self,
        tensordict: TensorDictBase,
        *,
        live: Mapping[str, torch.Tensor] | None = None,
        from_buffer: Mapping[str, torch.Tensor] | None = None,
    ) -> tuple[torch.Tensor, dict]:
        """``-mean Q_1`` with only the ``live`` agents' actions carrying gradient.

        Args:
            tensordict: a replay batch.

        Keyword Args:
            live: per group, a bool mask over its agents; ``None``: every agent.
            from_buffer: per group, a bool mask of the non-live agents whose actions are
                taken from ``tensordict`` (the replay batch) instead of the current policy.
        """
        actor_td = tensordict.select(*self.actor_network.in_keys).clone(False)
        with self.actor_network_params.to_module(self.actor_network):
            self.actor_network(actor_td, live=live, from_buffer=from_buffer, buffer=tensordict)
        # Only Q_1 enters the actor term: run the first critic alone, with its parameters
        # detached so that this term never moves a critic (a functional call: swapping
        # them in with ``to_module`` would make them parameters again, and the backward
        # pass would compute the critic's parameter gradients for nothing).
        params = self.qvalue_network_params[0].detach().flatten_keys(".")
        value = torch.func.functional_call(
            self.qvalue_network, dict(params.items()),
            (actor_td.select(*self.qvalue_network.in_keys),),
        )
        value = value.get(self.tensor_keys.state_action_value).sum(-1)  # the sum of the heads
        return -value.mean(), {"state_action_value_actor": value.detach()}

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Both terms with every agent live (a simultaneous update against the policy)."""
        loss_qvalue, value_info = self.value_loss(tensordict)
        loss_actor, _ = self.actor_loss(tensordict)
        return TensorDict(
            {
                "loss_actor": loss_actor,
                "loss_qvalue": loss_qvalue,
                "pred_value": value_info["pred_value"].mean(),
                "target_value": value_info["target_value"].mean(),
            },
            batch_size=[],
        )


class MultiGroupTD3Loss(MultiGroupActorCriticLoss):
    """TD3 over the joint policy: twin critics, target policy smoothing (0.2, clip 0.5):
    :class:`MultiGroupActorCriticLoss` at its defaults, which are TD3's.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> from itdt_rl.modules import ModelConfig, build_critics, build_joint_policy
        >>> cfg, model = ITDTConfig(num_uavs=1, num_sensors=2), ModelConfig([8], [8])
        >>> loss = MultiGroupTD3Loss(build_joint_policy(cfg, model), build_critics(cfg, model, 2))
        >>> loss.num_qvalue_nets, loss.policy_noise, loss.noise_clip
        (2, 0.2, 0.5)
    """



class MultiGroupDDPGLoss(MultiGroupActorCriticLoss):
    """DDPG over the joint policy: one critic, no target policy smoothing.

    See :class:`MultiGroupActorCriticLoss` for the arguments.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> from itdt_rl.modules import ModelConfig, build_critics, build_joint_policy
        >>> cfg, model = ITDTConfig(num_uavs=1, num_sensors=2), ModelConfig([8], [8])
        >>> loss = MultiGroupDDPGLoss(build_joint_policy(cfg, model), build_critics(cfg, model, 1))
        >>> loss.num_qvalue_nets, loss.policy_noise
        (1, 0.0)
    """

    def __init__(self, actor_network, qvalue_network, *, num_critics: int = 1,
                 policy_noise: float = 0.0, noise_clip: float = 0.0, **kwargs) -> None:
        super().__init__(actor_network, qvalue_network, num_critics=num_critics,
                         policy_noise=policy_noise, noise_clip=noise_clip, **kwargs)


LOSSES: dict[str, type[MultiGroupActorCriticLoss]] = {
    "td3": MultiGroupTD3Loss,
    "ddpg": MultiGroupDDPGLoss,
}
