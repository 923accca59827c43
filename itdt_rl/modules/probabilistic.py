"""Probabilistic actors for the on-policy learners (PPO): distributions a loss can evaluate.

TorchRL's :class:`~torchrl.objectives.ClipPPOLoss` re-evaluates the log-probability of the
stored actions under the current parameters, so an actor must give its distribution
(``get_dist``), not only a sample. :func:`make_probabilistic_policy` builds one such actor
per group around the bodies of a deterministic
:class:`~itdt_rl.modules.policy.JointPolicy`, sharing their parameters (as
:func:`~itdt_rl.modules.stochastic.make_stochastic_policy` does for the soft actor-critic):

- ``"sensor"``: a one-hot categorical over the N UAVs whose logits are the sensor body's
  scores divided by a learned temperature (:class:`TemperedScores`); the sample
  ``("sensor", "action")`` is the 0/1 one-hot of the chosen UAV, which the environment's
  argmax reads as that UAV;
- ``"uav"``: a diagonal Gaussian over ``u``, ``("uav", "pre_tanh")``, with the UAV body's
  output as its mean (a ``bounded_output`` body's: its atanh) and a learned,
  state-independent log-std per action dimension; the environment gets ``tanh(u)`` as
  ``("uav", "action")``. Of a UAV's ``2 + R`` dimensions only the flight and the weights
  of the sensors offloaded to it act on the slot (the environment reads weight ``r`` of
  UAV ``n(r)`` alone): by default its log-probability and entropy count those
  dimensions only (:class:`ActingNormal`), the density of what the UAV did. The ratio of two tanh-Gaussian densities at ``tanh(u)`` equals
  the ratio of the Gaussian densities at ``u`` (the tanh's Jacobian cancels), so the PPO
  ratio is exact on ``u``, and the Gaussian's entropy is analytic.

The deterministic joint policy is the mode of this one (argmax of the scores, tanh of the
mean): it is what is evaluated, saved and exported, as for the other learners. Neither the
temperature nor the log-std changes the mode: they set how far the collected actions
stray from it.
"""
from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from tensordict.nn import (
    InteractionType,
    ProbabilisticTensorDictModule,
    ProbabilisticTensorDictSequential,
    TensorDictModule,
    TensorDictModuleBase,
)
from torch import Tensor, nn
from torch.distributions import Independent, Normal
from torchrl.modules.distributions import OneHotCategorical

from itdt_rl.envs.observation import STATE_KEYS
from itdt_rl.modules.policy import GROUPS, JointPolicy
from itdt_rl.modules.stochastic import BOUND_EPS, LOG_STD_MAX, LOG_STD_MIN, _body

#: What each group's distribution samples: the key a PPO loss reads as its action.
SAMPLE_KEYS = {"sensor": ("sensor", "action"), "uav": ("uav", "pre_tanh")}


#: What a UAV's log-probability counts: ``"acting"`` (the flight and its own sensors'
#: weights, :class:`ActingNormal`) or ``"all"`` (every dimension, :func:`diagonal_normal`).
UAV_DENSITIES = ("acting", "all")


def diagonal_normal(loc: Tensor, scale: Tensor) -> Independent:
    """A Gaussian with independent dimensions: its log-prob and entropy sum over the last.

    Examples:
        >>> dist = diagonal_normal(torch.zeros(2, 3), torch.ones(2, 3))
        >>> dist.log_prob(torch.zeros(2, 3)).shape, round(float(dist.entropy()[0]), 4)
        (torch.Size([2]), 4.2568)
    """
    return Independent(Normal(loc, scale), 1)


class ActingNormal(Independent):
    """A diagonal Gaussian whose log-probability and entropy sum the dimensions where
    ``acting`` is 1: the density of the action's part that acts.

    The environment reads a UAV's weight ``r`` only if sensor ``r`` offloads to it; the
    other weights are sampled but change nothing. Integrating them out leaves the
    Gaussian of the acting dimensions (independent dimensions), so the PPO ratio and the
    entropy of that marginal are those of what the UAV did, and the score of a weight
    that did not act, pure noise in the policy gradient, is not in them. Sampling, mean
    and mode are the full Gaussian's.

    Args:
        loc, scale: the Gaussian's ``[*, D]``.
        acting: ``[*, D]``, 1 on the dimensions that act, 0 elsewhere.

    Examples:
        >>> dist = ActingNormal(torch.zeros(3), torch.ones(3), torch.tensor([1.0, 0.0, 1.0]))
        >>> round(float(dist.log_prob(torch.tensor([1.0, 5.0, 0.0]))), 4)  # -1/2 - log(2 pi)
        -2.3379
        >>> round(float(dist.entropy()), 4)   # 2 x (1 + log(2 pi)) / 2
        2.8379
    """

    def __init__(self, loc: Tensor, scale: Tensor, acting: Tensor) -> None:
        super().__init__(Normal(loc, scale), 1)
        self.acting = acting.to(loc.dtype)

    def log_prob(self, value: Tensor) -> Tensor:
        return (self.base_dist.log_prob(value) * self.acting).sum(-1)

    def entropy(self) -> Tensor:
        return (self.base_dist.entropy() * self.acting).sum(-1)


class ActingDimensions(nn.Module):
    """Which of each UAV's ``2 + R`` action dimensions act, from the sensors' one-hot
    offloading ``[*, R, N]``: ``[*, N, 2 + R]``, 1 on the flight (the first two) and on
    weight ``r`` of the UAV sensor ``r`` offloads to.

    Examples:
        >>> ActingDimensions()(torch.tensor([[0.0, 1.0], [1.0, 0.0], [0.0, 1.0]])).tolist()
        [[1.0, 1.0, 0.0, 1.0, 0.0], [1.0, 1.0, 1.0, 0.0, 1.0]]
    """

    def forward(self, sensor_action: Tensor) -> Tensor:
        own = sensor_action.transpose(-1, -2).float()
        return torch.cat((torch.ones_like(own[..., :2]), own), dim=-1)


class GaussianParameters(nn.Module):
    """A UAV body's output as ``(loc, scale)`` of :func:`diagonal_normal`.

    Args:
        body: the UAV actor's body, ``[*, N, obs] -> [*, N, D]``.
        action_dim: D.
        n_agents: one log-std row per agent (a body with one network per agent), or
            ``None``: one row the group shares.
        log_std_init: the initial log-std (clamped to ``[LOG_STD_MIN, LOG_STD_MAX]``).
        bounded_input: the body outputs actions in [-1, 1] already (``bounded_output``):
            ``loc = atanh(clamp(x, -1 + BOUND_EPS, 1 - BOUND_EPS))``.

    Examples:
        >>> params = GaussianParameters(nn.Linear(4, 3), 3, log_std_init=-1.0)
        >>> loc, scale = params(torch.zeros(2, 5, 4))
        >>> loc.shape, round(float(scale[0, 0, 0]), 4)   # exp(-1)
        (torch.Size([2, 5, 3]), 0.3679)
    """

    def __init__(self, body: nn.Module, action_dim: int, n_agents: int | None = None,
                 log_std_init: float = 0.0, bounded_input: bool = False) -> None:
        super().__init__()
        self.body = body
        shape = (action_dim,) if n_agents is None else (n_agents, action_dim)
        self.log_std = nn.Parameter(torch.full(shape, float(log_std_init)))
        self.bounded_input = bool(bounded_input)

    def forward(self, observation: Tensor) -> tuple[Tensor, Tensor]:
        loc = self.body(observation)
        if self.bounded_input:
            loc = loc.clamp(-1.0 + BOUND_EPS, 1.0 - BOUND_EPS).atanh()
        scale = self.log_std.clamp(LOG_STD_MIN, LOG_STD_MAX).exp().expand_as(loc)
        return loc, scale


class TemperedScores(nn.Module):
    """A sensor body's scores divided by a learned temperature: the categorical's logits.

    The default sensor body adds a distance prior ``-beta d_n,r`` (``beta = 20``) to its
    scores, so that a new policy offloads to the nearest UAV; as logits, those scores make
    a categorical that picks the nearest UAV with probability above 0.99 for many sensors
    (71% at N=2, R=4, 13% at N=5, R=40), where its log-probability's gradient,
    ``onehot(a) - pi``, vanishes and the collected actions hardly ever try another UAV.
    Dividing by a temperature keeps the argmax (the mode) and, above 1, flattens the
    distribution; ``log T`` is a parameter learned with the sensors' actor, as the UAVs'
    log-std is theirs: the group's exploration as a whole, which the single prior weight
    moves only slowly.

    Args:
        body: the sensor actor's body, ``[*, R, obs] -> [*, R, N]`` scores.
        temperature: the initial temperature (positive).
        n_agents: one temperature per agent (a body with one network per agent), or
            ``None``: one the group shares.

    Examples:
        >>> tempered = TemperedScores(nn.Identity(), temperature=4.0)
        >>> tempered(torch.tensor([8.0, 0.0])).tolist()   # [8, 0] / 4
        [2.0, 0.0]
        >>> TemperedScores(nn.Identity(), n_agents=3).log_temperature.shape
        torch.Size([3, 1])
    """

    def __init__(self, body: nn.Module, temperature: float = 1.0,
                 n_agents: int | None = None) -> None:
        super().__init__()
        if isinstance(temperature, bool) or not isinstance(temperature, (int, float)) \
                or not temperature > 0:
            raise ValueError(f"temperature must be a positive number, got {temperature!r}")
        self.body = body
        shape = () if n_agents is None else (n_agents, 1)
        self.log_temperature = nn.Parameter(torch.full(shape, math.log(temperature)))

    def forward(self, observation: Tensor) -> Tensor:
        return self.body(observation) / self.log_temperature.exp()


def _probabilistic(network: nn.Module, group: str, params: list, distribution_class,
                   *extra: TensorDictModule, log_prob_key: tuple[str, str] | None = None,
                   ) -> ProbabilisticTensorDictSequential:
    """``network`` on ``(group, "observation")`` writing ``params``, then the ``extra``
    modules (each writing one more of ``params``, ``(group, param)``; a ``(name, leaf)``
    pair reads the distribution's argument ``name`` from ``(group, leaf)``), then the distribution
    sampling :data:`SAMPLE_KEYS` ``[group]`` with its log-prob (``log_prob_key``, by
    default ``(group, "log_prob")``)."""
    names = [p if isinstance(p, str) else p[0] for p in params]
    keys = [(group, p if isinstance(p, str) else p[1]) for p in params]
    outputs = keys[:len(keys) - len(extra)]
    return ProbabilisticTensorDictSequential(
        TensorDictModule(network, in_keys=[(group, "observation")], out_keys=outputs),
        *extra,
        ProbabilisticTensorDictModule(
            in_keys=dict(zip(names, keys)), out_keys=[SAMPLE_KEYS[group]],
            distribution_class=distribution_class, return_log_prob=True,
            log_prob_key=log_prob_key or (group, "log_prob"),
            default_interaction_type=InteractionType.RANDOM,
        ),
    )


class ProbabilisticJointPolicy(TensorDictModuleBase):
    """The joint policy of both groups with each group's distribution: sensors sample,
    the UAV observation is built from their choices, UAVs sample.

    Writes ``("sensor", "action")`` (0/1 one-hot), ``("uav", "observation")``,
    ``("uav", "pre_tanh")``, ``("uav", "action") = tanh(pre_tanh)`` and each group's
    ``(group, "log_prob")`` ``[*B, n_agents]``. Under a deterministic exploration type
    both distributions give their mode. Built by :func:`make_probabilistic_policy`.

    Args:
        sensor_actor, uav_actor: the groups' probabilistic actors (``get_dist``).
        uav_observation: the environment's UAV observation builder.
        mode: the deterministic joint policy whose bodies the actors share.

    Examples:
        The mode is the deterministic joint policy (a ``bounded_output`` UAV body's
        actions come back through the atanh and the tanh, up to rounding):

        >>> from torchrl.envs.utils import ExplorationType, set_exploration_type
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules.builders import build_joint_policy
        >>> mode = build_joint_policy(ITDTConfig(num_uavs=2, num_sensors=3))
        >>> state = ITDTEnv(mode.uav_observation.config, batch_size=[4], seed=0).reset()
        >>> with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        ...     taken = make_probabilistic_policy(mode)(state.clone())["uav", "action"]
        ...     torch.allclose(taken, mode(state.clone())["uav", "action"], atol=1e-4)
        True
    """

    def __init__(self, sensor_actor: ProbabilisticTensorDictSequential,
                 uav_actor: ProbabilisticTensorDictSequential, uav_observation,
                 mode: JointPolicy) -> None:
        super().__init__()
        self.sensor_actor, self.uav_actor = sensor_actor, uav_actor
        self.uav_observation = uav_observation
        self.mode = mode
        self.in_keys = [("sensor", "observation"), *STATE_KEYS.values()]
        self.out_keys = [("sensor", "action"), ("sensor", "log_prob"), ("uav", "observation"),
                         ("uav", "pre_tanh"), ("uav", "log_prob"), ("uav", "action")]

    def actor(self, group: str) -> ProbabilisticTensorDictSequential:
        """The probabilistic actor of ``group``."""
        if group not in GROUPS:
            raise ValueError(f"group must be one of {GROUPS}, got {group!r}")
        return self.sensor_actor if group == "sensor" else self.uav_actor

    @property
    def log_std(self) -> Tensor:
        """The UAVs' log-std parameter (before its clamp)."""
        return self.uav_actor.module[0].module.log_std

    @property
    def temperature(self) -> float:
        """The sensors' current temperature (:class:`TemperedScores`; their mean, one per
        agent)."""
        return float(self.sensor_actor.module[0].module.log_temperature.detach().exp().mean())

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        self.sensor_actor(tensordict)
        choice = tensordict.get(("sensor", "action"))  # the categorical samples integers
        tensordict.set(("sensor", "action"), choice.to(tensordict.get(("sensor", "log_prob")).dtype))
        self.uav_observation(tensordict)
        self.uav_actor(tensordict)
        tensordict.set(("uav", "action"), torch.tanh(tensordict.get(("uav", "pre_tanh"))))
        return tensordict


def make_probabilistic_policy(policy: JointPolicy, *, log_std_init: float = 0.0,
                              sensor_temperature: float = 1.0,
                              uav_density: str = "acting") -> ProbabilisticJointPolicy:
    """The probabilistic policy around ``policy``, sharing its actors' bodies.

    Args:
        policy: a deterministic joint policy whose actors are ``Sequential(body, head)``.

    Keyword Args:
        log_std_init: the UAVs' initial log-std (see :class:`GaussianParameters`).
        sensor_temperature: the sensors' initial temperature (see :class:`TemperedScores`).
        uav_density: what the UAVs' log-probability and entropy count, one of
            :data:`UAV_DENSITIES`: ``"acting"`` (:class:`ActingNormal`) or ``"all"``.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> from itdt_rl.modules.builders import build_joint_policy
        >>> mode = build_joint_policy(ITDTConfig(num_uavs=2, num_sensors=3))
        >>> ppo = make_probabilistic_policy(mode)
        >>> ppo.sensor_actor.module[0].module.body is mode.actor("sensor").module.body
        True
    """
    if uav_density not in UAV_DENSITIES:
        raise ValueError(f"uav_density must be one of {list(UAV_DENSITIES)}, got {uav_density!r}")
    config = policy.uav_observation.config
    (sensor_body, _), (uav_body, bounded) = _body(policy, "sensor"), _body(policy, "uav")
    per_agent = None if getattr(uav_body, "share_params", True) else config.num_uavs
    per_sensor = None if getattr(sensor_body, "share_params", True) else config.num_sensors
    gaussian = GaussianParameters(uav_body, config.uav_action_dim, per_agent, log_std_init,
                                  bounded)
    return ProbabilisticJointPolicy(
        _probabilistic(TemperedScores(sensor_body, sensor_temperature, per_sensor), "sensor",
                       ["logits"], OneHotCategorical),
        _probabilistic(gaussian, "uav", ["loc", "scale"], diagonal_normal)
        if uav_density == "all" else
        _probabilistic(gaussian, "uav", ["loc", "scale", "acting"], ActingNormal,
                       TensorDictModule(ActingDimensions(), in_keys=[("sensor", "action")],
                                        out_keys=[("uav", "acting")])),
        policy.uav_observation, policy,
    )


class OwnSamples(TensorDictModuleBase):
    """Collects with the trained probabilistic policy's own samples: the on-policy
    learners' exploration (``algo.exploration.kind=on_policy``). No added noise and no
    warm-up: the PPO ratio compares the policy to the one that collected, so the
    collecting policy is the policy itself. ``sigma`` (what the trainer logs) is the UAVs'
    mean standard deviation.

    Args:
        policy: a :class:`ProbabilisticJointPolicy` (the ppo objective's).

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules.builders import build_joint_policy
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> explore = OwnSamples(make_probabilistic_policy(build_joint_policy(env.config),
        ...                                                log_std_init=-1.0))
        >>> round(explore.sigma, 4), explore.warmup_frames   # exp(-1)
        (0.3679, 0)
        >>> explore(env.reset())["sensor", "action"].sum(-1).unique().tolist()  # one-hots
        [1.0]
    """

    #: No update waits for frames: the first batch is the first update's.
    warmup_frames = 0
    #: The collecting policy of the on-policy learners (the trainer's on-policy path).
    on_policy = True

    def __init__(self, policy: ProbabilisticJointPolicy) -> None:
        super().__init__()
        if not isinstance(policy, ProbabilisticJointPolicy):
            raise ValueError(  # noqa: TRY004 (a config error: ValueError, like every config error)
                "OwnSamples needs a probabilistic policy (the ppo objective's), got "
                f"{type(policy).__name__}")
        self.policy = policy
        self.register_buffer("frames", torch.zeros((), dtype=torch.int64))
        self.in_keys, self.out_keys = policy.in_keys, policy.out_keys

    @property
    def sigma(self) -> float:
        """The UAVs' mean standard deviation."""
        return float(self.policy.log_std.detach().clamp(LOG_STD_MIN, LOG_STD_MAX).exp().mean())

    def step(self, frames: int) -> None:
        """Counts ``frames`` more collected frames."""
        self.frames += int(frames)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self.policy(tensordict)
