"""Stochastic actors for the soft actor-critic: a categorical offloading choice per sensor,
a tanh-squashed Gaussian over each UAV's heading, speed and step weights.

The stochastic policy is built around a deterministic :class:`~itdt_rl.modules.policy.JointPolicy`
and shares its parameters: the sensors' categorical takes the sensor actor's scores (before
its head) as logits, the UAVs' Gaussian takes the UAV actor's output before its tanh as
its mean (for a body whose outputs are bounded actions already, ``bounded_output``, their
atanh), with a learned log-std per action dimension (state-independent). So the
deterministic joint policy *is* the stochastic policy's mode (argmax choice, tanh of the
mean): it is what is evaluated, saved and exported, and it loads from a model config alone.

Both heads sample unless the exploration type is deterministic (``evaluate_policy`` sets
:class:`~torchrl.envs.utils.ExplorationType` ``DETERMINISTIC``), where they return the mode.
"""
from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictModuleBase
from torch import Tensor, nn
from torchrl.envs.utils import ExplorationType, exploration_type

from itdt_rl.modules.actors import GUMBEL_TEMPERATURE, BodyAndHead, actor_network
from itdt_rl.modules.entities import one_hot_choice, softmax_over_choices
from itdt_rl.modules.policy import JointPolicy

#: The range the UAVs' log-std is clamped to.
LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0
#: A bounded body's actions are clamped to +-(1 - BOUND_EPS) before their atanh.
BOUND_EPS = 1e-4
_MODES = (ExplorationType.DETERMINISTIC, ExplorationType.MODE, ExplorationType.MEAN,
          ExplorationType.MEDIAN)


def sampling() -> bool:
    """Whether stochastic heads sample (the default, and ``RANDOM``) or take the mode.

    Examples:
        >>> from torchrl.envs.utils import set_exploration_type
        >>> with set_exploration_type(ExplorationType.DETERMINISTIC):
        ...     sampling()
        False
        >>> sampling()
        True
    """
    return exploration_type() not in _MODES


class CategoricalOffloading(nn.Module):
    """A sensor's choice of UAV from its logits: ``(action [*, N], log_prob [*])``.

    Sampling uses the Gumbel-max trick with a straight-through Gumbel-softmax: the choice
    k is the argmax of ``logits + g`` (g Gumbel noise: a sample of the categorical
    ``softmax(logits)``); the action is ``2 * onehot(k) - 1`` forward (+1 at the chosen
    UAV, -1 elsewhere, so the environment's argmax takes k) with the gradient of
    ``2 * softmax((logits + g) / temperature) - 1``; ``log_prob = sum_j c_j log p_j`` with
    the same straight-through one-hot c: forward ``log p_k``, with a gradient through the
    softmax too. The mode is the argmax of the logits.

    Args:
        temperature: the softmax temperature of the gradient.

    Examples:
        >>> head = CategoricalOffloading()
        >>> action, log_prob = head(torch.tensor([[0.0, math.log(3.0)]]))
        >>> action.tolist() in ([[1.0, -1.0]], [[-1.0, 1.0]])
        True
        >>> round(float(log_prob.exp()), 4) in (0.25, 0.75)
        True
    """

    def __init__(self, temperature: float = GUMBEL_TEMPERATURE) -> None:
        super().__init__()
        if not temperature > 0:
            raise ValueError(f"temperature must be positive, got {temperature!r}")
        self.temperature = float(temperature)

    def forward(self, logits: Tensor) -> tuple[Tensor, Tensor]:
        log_p = torch.log_softmax(logits, -1)
        if sampling():
            uniform = torch.rand_like(logits).clamp_(1e-10, 1.0 - 1e-10)
            logits = logits - torch.log(-torch.log(uniform))
        soft = softmax_over_choices(logits / self.temperature)
        choice = one_hot_choice(logits) - soft.detach() + soft
        return 2.0 * choice - 1.0, (choice * log_p).sum(-1)


def tanh_normal_log_prob(u: Tensor, loc: Tensor, log_std: Tensor) -> Tensor:
    """``log pi(tanh(u))`` of a tanh-squashed ``N(loc, exp(log_std))``, summed over the last
    dimension: ``log N(u) - log(1 - tanh(u)^2)``, the latter written stably as
    ``2 (log 2 - u - softplus(-2 u))``.

    Examples:
        >>> zero = torch.zeros(1, 1)
        >>> round(float(tanh_normal_log_prob(zero, zero, zero)), 4)   # -log(2 pi) / 2
        -0.9189
    """
    gaussian = -0.5 * ((u - loc) / log_std.exp()).square() - log_std - 0.5 * math.log(2 * math.pi)
    log_det = 2.0 * (math.log(2.0) - u - nn.functional.softplus(-2.0 * u))
    return (gaussian - log_det).sum(-1)


class TanhGaussian(nn.Module):
    """A UAV's action from its mean (before the tanh): ``(tanh(u) [*, D], log_prob [*])``
    with ``u = loc + exp(log_std) * eps`` (reparameterized); the mode is ``tanh(loc)``.

    Args:
        action_dim: D.
        n_agents: one log-std row per agent (for one network per agent), or ``None``:
            one row that the group shares.
        log_std_init: the initial log-std.
        bounded_input: the input is an action in [-1, 1] (a ``bounded_output`` body):
            ``loc = atanh(clamp(x, -1 + BOUND_EPS, 1 - BOUND_EPS))``, so the mode is the
            body's action.

    Examples:
        >>> head = TanhGaussian(3, log_std_init=-20.0)   # clamped to LOG_STD_MIN
        >>> action, log_prob = head(torch.zeros(2, 3))
        >>> action.abs().max() < 0.05, log_prob.shape
        (tensor(True), torch.Size([2]))
    """

    def __init__(self, action_dim: int, n_agents: int | None = None,
                 log_std_init: float = 0.0, bounded_input: bool = False) -> None:
        super().__init__()
        shape = (action_dim,) if n_agents is None else (n_agents, action_dim)
        self.log_std = nn.Parameter(torch.full(shape, float(log_std_init)))
        self.bounded_input = bool(bounded_input)

    def forward(self, loc: Tensor) -> tuple[Tensor, Tensor]:
        if self.bounded_input:
            loc = loc.clamp(-1.0 + BOUND_EPS, 1.0 - BOUND_EPS).atanh()
        log_std = self.log_std.clamp(LOG_STD_MIN, LOG_STD_MAX).expand_as(loc)
        u = loc + log_std.exp() * torch.randn_like(loc) if sampling() else loc
        return torch.tanh(u), tanh_normal_log_prob(u, loc, log_std)


class StochasticJointPolicy(JointPolicy):
    """A :class:`~itdt_rl.modules.policy.JointPolicy` whose actors also write each agent's
    ``(group, "log_prob")`` ``[*B, n_agents]`` (summed over a UAV's action dimensions).

    Built by :func:`make_stochastic_policy`; the joint action is composed exactly as for
    the deterministic policy (``live``, ``from_buffer``, the UAV observation rebuilt from
    the sampled offloading).

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules.builders import ModelConfig, build_joint_policy
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> policy = make_stochastic_policy(build_joint_policy(env.config, ModelConfig([8], [8])))
        >>> td = policy(env.reset())
        >>> td["sensor", "log_prob"].shape, td["uav", "log_prob"].shape
        (torch.Size([4, 3]), torch.Size([4, 2]))
    """

    def __init__(self, sensor_actor, uav_actor, uav_observation) -> None:
        super().__init__(sensor_actor, uav_actor, uav_observation)
        self.out_keys = [*self.out_keys, ("sensor", "log_prob"), ("uav", "log_prob")]


def _body(policy: JointPolicy, group: str) -> tuple[nn.Module, bool]:
    """A group actor's body, and whether its outputs are bounded actions (no tanh head)."""
    network = actor_network(policy.actor(group), group)
    return network.body, isinstance(network.head, nn.Identity)


def make_stochastic_policy(
    policy: JointPolicy, *, gumbel_temperature: float = GUMBEL_TEMPERATURE, log_std_init: float = 0.0
) -> StochasticJointPolicy:
    """The stochastic policy around ``policy``, sharing its actors' bodies (parameters).

    Args:
        policy: a deterministic joint policy whose actors are ``Sequential(body, head)``.

    Keyword Args:
        gumbel_temperature: see :class:`CategoricalOffloading`.
        log_std_init: see :class:`TanhGaussian`.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> from itdt_rl.modules.builders import build_joint_policy
        >>> mode = build_joint_policy(ITDTConfig(num_uavs=2, num_sensors=3))
        >>> stochastic = make_stochastic_policy(mode)
        >>> stochastic.actor("uav").module.body is mode.actor("uav").module.body
        True
    """
    config = policy.uav_observation.config
    (sensor_body, _), (uav_body, bounded) = _body(policy, "sensor"), _body(policy, "uav")
    per_agent = None if getattr(uav_body, "share_params", True) else config.num_uavs
    heads = {
        "sensor": (sensor_body, CategoricalOffloading(gumbel_temperature)),
        "uav": (uav_body, TanhGaussian(config.uav_action_dim, per_agent, log_std_init, bounded)),
    }
    actors = {
        g: TensorDictModule(BodyAndHead(body, head), in_keys=[(g, "observation")],
                            out_keys=[(g, "action"), (g, "log_prob")])
        for g, (body, head) in heads.items()
    }
    return StochasticJointPolicy(actors["sensor"], actors["uav"], policy.uav_observation)


class SamplingPolicy(TensorDictModuleBase):
    """Collects with a stochastic policy's samples: the soft actor-critic's exploration.

    Before ``warmup_frames`` frames, uniform random actions: a uniformly chosen UAV per
    sensor (as a +-1 one-hot, the form of the policy's own choices) and uniform UAV
    actions in [-1, 1]; after that, the policy's samples (no added noise). ``sigma`` (what
    the trainer logs) is the UAVs' mean standard deviation before the tanh.

    Args:
        policy: a :class:`StochasticJointPolicy`.

    Keyword Args:
        warmup_frames: frames of uniform random actions first.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules.builders import build_joint_policy
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> explore = SamplingPolicy(make_stochastic_policy(build_joint_policy(env.config)),
        ...                          warmup_frames=8)
        >>> explore(env.reset())["sensor", "action"].sum(-1).unique().tolist()  # one-hots
        [0.0]
        >>> explore.step(8); explore.warming_up
        False
    """

    def __init__(self, policy: StochasticJointPolicy, *, warmup_frames: int = 20_000) -> None:
        super().__init__()
        if not isinstance(policy, StochasticJointPolicy):
            raise ValueError(  # noqa: TRY004 (a config error: ValueError, like every config error)
                f"SamplingPolicy needs a stochastic policy (the sac objective's), got "
                f"{type(policy).__name__}; a deterministic policy needs exploration noise"
            )
        if isinstance(warmup_frames, bool) or not isinstance(warmup_frames, int) or warmup_frames < 0:
            raise ValueError(f"warmup_frames must be a non-negative integer, got {warmup_frames!r}")
        self.policy = policy
        self.warmup_frames = warmup_frames
        self.register_buffer("frames", torch.zeros((), dtype=torch.int64))
        self.in_keys = policy.in_keys
        self.out_keys = [k for k in policy.out_keys if k[-1] != "log_prob"]

    @property
    def warming_up(self) -> bool:
        """Whether actions are still uniform random."""
        return int(self.frames) < self.warmup_frames

    @property
    def sigma(self) -> float:
        """The UAVs' mean standard deviation (before the tanh)."""
        log_std = self.policy.uav_actor.module.head.log_std
        return float(log_std.detach().clamp(LOG_STD_MIN, LOG_STD_MAX).exp().mean())

    def step(self, frames: int) -> None:
        """Advances the warm-up by ``frames`` collected frames."""
        self.frames += int(frames)

    @staticmethod
    def _uniform(group: str, action: Tensor) -> Tensor:
        if group == "sensor":
            choice = torch.randint(action.shape[-1], action.shape[:-1], device=action.device)
            return 2.0 * nn.functional.one_hot(choice, action.shape[-1]).to(action.dtype) - 1.0
        return torch.rand_like(action) * 2.0 - 1.0

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        with torch.no_grad():
            self.policy(tensordict, perturb=self._uniform if self.warming_up else None)
        return tensordict.exclude(("sensor", "log_prob"), ("uav", "log_prob"), inplace=True)
