"""The heuristic references of the ITDT environment, as TensorDict policies: random and
greedy (nearest-UAV offloading, balanced steps, flight toward the assigned sensors).

Each reads the state keys of a batch of B environments and writes ``("sensor",
"action")``, ``("uav", "observation")`` (with the environment's own builder) and
``("uav", "action")``, so it runs wherever a learned joint policy runs
(docs/references.md).
"""
from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import Tensor

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.observation import STATE_KEYS, UAVObservation
from itdt_rl.envs.physics import assignment_matrix, distances, per_uav_sum

#: The keys every reference writes.
OUT_KEYS = [("sensor", "action"), ("uav", "observation"), ("uav", "action")]


def nearest_uav(td: TensorDictBase, config: ITDTConfig) -> Tensor:
    """n(r): the UAV nearest to each sensor by 3-D distance (ties: lowest index), ``[B, R]``.

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3)
        >>> nearest_uav(ITDTEnv(cfg, batch_size=[4], seed=0).reset(), cfg).shape
        torch.Size([4, 3])
    """
    dist = distances(td.get(("uav", "position")), td.get(("sensor", "position")), config.altitude)
    return dist.min(dim=-2).indices  # the first minimal index, like argmin


def greedy_weights(td: TensorDictBase, uav_index: Tensor, config: ITDTConfig) -> Tensor:
    """The greedy step weights w_r in [0, 1] of each sensor's task, ``[B, R]``.

    ``clipped``: a task's fidelity and its UAV's makespan are both linear in its steps, so
    the steps that maximize its UAV's utility are all-or-nothing: w_r = 1 (S^max) if the
    marginal fidelity phi1 F^max_r / (S^max_r - S^min) exceeds the marginal delay cost
    phi2 k_n / f_n of one more step (charged to the k_n tasks sharing the makespan; 1 with
    ``delay: per_task``), else 0 (S^min). The deadline and the budget are ignored (the
    environment projects onto C3). ``normalized``: every UAV spends S_n anyway, so the
    weights are proportional to S^max_r - S^min (each task gets the same share of its range).

    Examples:
        >>> from tensordict import TensorDict
        >>> cfg = ITDTConfig(num_uavs=1, num_sensors=2)
        >>> td = TensorDict({("sensor", "s_max"): torch.tensor([[500.0, 500.0]]),
        ...                  ("sensor", "f_max"): torch.tensor([[100.0, 20.0]]),
        ...                  ("uav", "frequency"): torch.tensor([[100.0]])}, batch_size=[1])
        >>> greedy_weights(td, torch.tensor([[0, 0]]), cfg)  # 0.2, 0.04 vs 5 * 2 / 100
        tensor([[1., 0.]])
    """
    s_max, s_min = td.get(("sensor", "s_max")), config.sensor_min_steps
    if config.allocation == "normalized":
        return ((s_max - s_min) / (config.sensor_max_steps[1] - s_min)).clamp(0.0, 1.0)
    load = per_uav_sum(torch.ones_like(s_max), uav_index, config.num_uavs)
    if config.delay == "per_task":
        load = torch.ones_like(load)
    cost = config.phi_delay * load / td.get(("uav", "frequency"))
    gain = config.phi_fidelity * td.get(("sensor", "f_max")) / (s_max - s_min)
    return (gain > cost.gather(-1, uav_index)).to(s_max.dtype)


def centroid_motion(td: TensorDictBase, uav_index: Tensor, config: ITDTConfig) -> Tensor:
    """The heading and speed actions ``[B, N, 2]`` toward each UAV's sensors' centroid.

    Heading theta = atan2(dy, dx); speed v = clip(dist / tau, v_min, v_max), so a UAV
    does not overshoot unless v_min forces it to. A UAV with no sensor flies at v_min
    east on even slots and west on odd ones: it stays as close to its position as it can.

    Examples:
        >>> from tensordict import TensorDict
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=1)
        >>> td = TensorDict({("sensor", "position"): torch.tensor([[[30.0, 40.0]]]),
        ...                  ("uav", "position"): torch.zeros(1, 2, 2),
        ...                  "slot": torch.tensor([[1]])}, batch_size=[1])
        >>> centroid_motion(td, torch.tensor([[0]]), cfg)  # 50 m away: v = v_min = 70
        tensor([[[ 0.2952, -1.0000],
                 [ 1.0000, -1.0000]]])
    """
    alpha = assignment_matrix(uav_index, config.num_uavs)  # [B, N, R]
    count = alpha.sum(-1)
    centroid = alpha @ td.get(("sensor", "position")) / count.clamp_min(1.0).unsqueeze(-1)
    delta = centroid - td.get(("uav", "position"))
    (v_min, v_max), has_task = config.uav_speed, count > 0
    heading = torch.atan2(delta[..., 1], delta[..., 0])
    odd = (td.get("slot").to(heading.dtype) % 2).expand_as(heading)
    heading = torch.where(has_task, heading, math.pi * odd)
    speed = (delta.norm(dim=-1) / config.slot_length).clamp(v_min, v_max)
    speed = torch.where(has_task, speed, torch.full_like(speed, v_min))
    code = 2.0 * (speed - v_min) / (v_max - v_min) - 1.0 if v_max > v_min else speed * 0 - 1.0
    return torch.stack((heading / math.pi, code.clamp(-1.0, 1.0)), dim=-1)


class DecisionPolicy(TensorDictModuleBase):
    """The base of the references that decide (n(r), w_r): writes that decision as the env's
    actions and UAV observation (:meth:`write`).

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[2], seed=0)
        >>> td, cfg = env.reset(), env.config
        >>> td = DecisionPolicy(cfg).write(td, nearest_uav(td, cfg), torch.ones(2, 3))
        >>> td["uav", "action"].shape, bool((td["sensor", "action"].abs() == 1).all())
        (torch.Size([2, 2, 5]), True)
    """

    def __init__(self, config: ITDTConfig) -> None:
        super().__init__()
        self.config = config
        self.uav_observation = UAVObservation(config)
        self.in_keys = [*STATE_KEYS.values(), "slot"]
        self.out_keys = list(OUT_KEYS)

    def write(self, td: TensorDictBase, uav_index: Tensor, weight: Tensor) -> TensorDictBase:
        """Writes one-hot sensor scores, the UAV observation, and the UAV actions that the
        environment maps back to exactly n(r), w_r and the centroid flight."""
        alpha = assignment_matrix(uav_index, self.config.num_uavs).to(weight.dtype)
        td.set(("sensor", "action"), 2.0 * alpha.transpose(-1, -2) - 1.0)
        self.uav_observation(td, uav_index=uav_index)
        steps = 2.0 * alpha * weight.unsqueeze(-2) - 1.0  # -1 (w = 0) for others' sensors
        motion = centroid_motion(td, uav_index, self.config).to(weight.dtype)
        td.set(("uav", "action"), torch.cat((motion, steps), dim=-1))
        return td


class RandomPolicy(TensorDictModuleBase):
    """Uniform random actions in [-1, 1] from the policy's own seeded generator.

    Args:
        config: the environment config.
        seed: (keyword) seed of the generator (the same seed gives the same actions).

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3, episode_length=4),
        ...               batch_size=[2], seed=0)
        >>> env.rollout(4, RandomPolicy(env.config, seed=1))["uav", "action"].shape
        torch.Size([2, 4, 2, 5])
    """

    def __init__(self, config: ITDTConfig, *, seed: int = 0) -> None:
        super().__init__()
        self.config, self.seed = config, int(seed)
        self.uav_observation = UAVObservation(config)
        self.generator = torch.Generator().manual_seed(self.seed)
        self.in_keys = [*STATE_KEYS.values()]
        self.out_keys = list(OUT_KEYS)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        cfg, like, (b,) = self.config, td.get(("sensor", "s_max")), td.batch_size
        for key, shape in ((("sensor", "action"), (b, cfg.num_sensors, cfg.num_uavs)),
                           (("uav", "action"), (b, cfg.num_uavs, cfg.uav_action_dim))):
            u = torch.rand(*shape, generator=self.generator, dtype=like.dtype)
            td.set(key, u.mul_(2.0).sub_(1.0).to(like.device))
            if key[0] == "sensor":
                self.uav_observation(td)  # built from the sensors' actions
        return td


class GreedyPolicy(DecisionPolicy):
    """Nearest-UAV offloading, :func:`greedy_weights` steps, :func:`centroid_motion` flight.

    Every rule is vectorized over the B environments and the agents.

    Args:
        config: the environment config.

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3, episode_length=4),
        ...               batch_size=[2], seed=0)
        >>> td = env.rollout(4, GreedyPolicy(env.config))
        >>> bool((td["sensor", "action"].abs() == 1).all())  # one-hot scores
        True
    """

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        uav_index = nearest_uav(td, self.config)
        return self.write(td, uav_index, greedy_weights(td, uav_index, self.config))


