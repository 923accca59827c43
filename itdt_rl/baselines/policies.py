"""Non-learned reference controllers of the ITDT environment, as TensorDict policies.

Each reads the state keys of a batch of B environments and writes ``("sensor",
"action")``, ``("uav", "observation")`` (with the environment's own builder) and
``("uav", "action")``, so it runs wherever a learned joint policy runs: random, greedy,
the exact per-slot optimum (:func:`solve_slot`) and the upper bound (docs/references.md).
"""
from __future__ import annotations

import logging
import math

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import Tensor

from itdt_rl.baselines.slot_program import SlotInstance, rate_at_distance
from itdt_rl.baselines.slot_solver import solve_slot
from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.observation import STATE_KEYS, UAVObservation
from itdt_rl.envs.physics import assignment_matrix, distances, per_uav_sum

logger = logging.getLogger(__name__)

#: Where :class:`UpperBoundPolicy` writes the per-slot bound, ``[B, 1]``.
UPPER_BOUND_KEY = "upper_bound"
_OUT_KEYS = [("sensor", "action"), ("uav", "observation"), ("uav", "action")]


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


class _Reference(TensorDictModuleBase):
    """Shared plumbing: a decision (n(r), w_r) -> the env's actions and UAV observation."""

    def __init__(self, config: ITDTConfig) -> None:
        super().__init__()
        self.config = config
        self.uav_observation = UAVObservation(config)
        self.in_keys = [*STATE_KEYS.values(), "slot"]
        self.out_keys = list(_OUT_KEYS)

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
        self.out_keys = list(_OUT_KEYS)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        cfg, like, (b,) = self.config, td.get(("sensor", "s_max")), td.batch_size
        for key, shape in ((("sensor", "action"), (b, cfg.num_sensors, cfg.num_uavs)),
                           (("uav", "action"), (b, cfg.num_uavs, cfg.uav_action_dim))):
            u = torch.rand(*shape, generator=self.generator, dtype=like.dtype)
            td.set(key, u.mul_(2.0).sub_(1.0).to(like.device))
            if key[0] == "sensor":
                self.uav_observation(td)  # built from the sensors' actions
        return td


class GreedyPolicy(_Reference):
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


# ----------------------------------------------------------------------------- the program
def slot_instances(td: TensorDictBase, config: ITDTConfig) -> list[SlotInstance]:
    """The per-slot programs of the B environments of ``td``, in float64 (SI units).

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3)
        >>> [inst.rate.shape for inst in slot_instances(ITDTEnv(cfg, batch_size=[2]).reset(), cfg)]
        [(2, 3), (2, 3)]
    """
    state = {name: td.get(key).detach().double().cpu().numpy() for name, key in STATE_KEYS.items()}
    dist = distances(torch.from_numpy(state["uav_position"]),
                     torch.from_numpy(state["sensor_position"]), config.altitude).numpy()
    rate = _rate(dist, config)
    constants = {"s_min": config.sensor_min_steps, "f_min": config.sensor_min_fidelity,
                 "step_budget": config.uav_step_budget, "phi_fidelity": config.phi_fidelity,
                 "phi_delay": config.phi_delay, "deadline": config.deadline,
                 "allocation": config.allocation, "delay": config.delay}
    return [SlotInstance(rate=rate[b], data_bits=state["data_size"][b], s_max=state["s_max"][b],
                         frequency=state["frequency"][b], f_max=state["f_max"][b], **constants)
            for b in range(rate.shape[0])]


def _rate(distance, cfg: ITDTConfig) -> np.ndarray:
    return rate_at_distance(distance, bandwidth=cfg.bandwidth, transmit_power=cfg.transmit_power,
                            channel_gain_db=cfg.channel_gain_db, noise_power_dbm=cfg.noise_power_dbm)


def steps_to_weights(steps: Tensor, uav_index: Tensor, s_max: Tensor, config: ITDTConfig) -> Tensor:
    """The weights w_r that the environment maps back to exactly the steps S_r, ``[B, R]``.

    ``clipped``: w = (S - S^min) / (S^max - S^min) (the program's steps satisfy C3, so the
    environment does not rescale them). ``normalized``: w proportional to S within each
    UAV (the largest is 1); the program spends exactly S_n, which the environment shares out.

    Examples:
        >>> cfg = ITDTConfig(num_uavs=1, num_sensors=2)
        >>> steps_to_weights(torch.tensor([250.0, 500.0]), torch.tensor([0, 0]),
        ...                  torch.tensor([500.0, 500.0]), cfg)
        tensor([0.5000, 1.0000])
    """
    if config.allocation == "clipped":
        s_min = config.sensor_min_steps
        return ((steps - s_min) / (s_max - s_min)).clamp(0.0, 1.0)
    top = steps.new_zeros(*steps.shape[:-1], config.num_uavs)
    top = top.scatter_reduce(-1, uav_index, steps, reduce="amax").gather(-1, uav_index)
    return torch.where(top > 0, steps / top.clamp_min(1e-30), torch.ones_like(steps))


class SlotOptimumPolicy(_Reference):
    """The exact per-slot optimum: :func:`solve_slot` per environment, greedy flight.

    For the current UAV positions, each environment's slot is solved exactly (a HiGHS
    MILP: the loop over the B environments is a solver call each, outside the env step).
    The solution becomes actions that the environment maps back exactly: one-hot sensor
    scores and the weights of :func:`steps_to_weights`; the UAVs fly toward the centroid
    of the optimum's assignment (:func:`centroid_motion`). An environment whose program
    returns no solution (e.g. a time limit before any incumbent) falls back to greedy.
    ``solutions`` holds the last slot's solutions; ``solve_times`` and ``statuses``
    collect every solve, for reporting.

    Args:
        config: the environment config.
        time_limit: (keyword) the solver's limit per slot (s); None: none (exact).

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3, episode_length=2),
        ...               batch_size=[2], seed=0)
        >>> policy = SlotOptimumPolicy(env.config)
        >>> _ = env.rollout(2, policy)
        >>> policy.statuses
        ['optimal', 'optimal', 'optimal', 'optimal']
    """

    def __init__(self, config: ITDTConfig, *, time_limit: float | None = None) -> None:
        super().__init__(config)
        self.time_limit = time_limit
        self.solutions: list = []  # the last slot's
        self.solve_times: list[float] = []
        self.statuses: list[str] = []

    def solve(self, td: TensorDictBase):
        """The :class:`~itdt_rl.baselines.slot_program.SlotSolution` of each environment."""
        self.solutions = [solve_slot(inst, time_limit=self.time_limit)
                          for inst in slot_instances(td, self.config)]
        self.solve_times += [sol.solve_time for sol in self.solutions]
        self.statuses += [sol.status for sol in self.solutions]
        return self.solutions

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        cfg, solutions, s_max = self.config, self.solve(td), td.get(("sensor", "s_max"))
        found = torch.tensor([bool((sol.uav_index >= 0).all()) for sol in solutions])
        if not bool(found.all()):
            logger.warning("no solution in %d of %d slots (%s): greedy there",
                           int((~found).sum()), found.numel(), [s.status for s in solutions])
        greedy, found = nearest_uav(td, cfg), found.unsqueeze(-1)
        idx = torch.as_tensor(np.stack([sol.uav_index for sol in solutions])).to(greedy)
        uav_index = torch.where(found, idx, greedy)
        steps = torch.as_tensor(np.stack([np.nan_to_num(sol.steps) for sol in solutions]))
        weight = torch.where(found, steps_to_weights(steps.to(s_max), uav_index, s_max, cfg),
                             greedy_weights(td, uav_index, cfg))
        return self.write(td, uav_index, weight)


def upper_bound(td: TensorDictBase, config: ITDTConfig, *, time_limit: float | None = None,
                solutions: list | None = None) -> Tensor:
    """Per-slot upper bounds ``[B]`` (float64) on the reward of every policy.

    The slot's program with every sensor-UAV rate set to the rate at distance H, the
    largest possible (d >= H): transmission delays only shrink, so its optimum bounds the
    reward of any decision at any UAV positions. It does not depend on the UAV positions.
    HiGHS's proven dual bound is used, so a time limit loosens the bound but keeps it valid.
    Each solver result is appended to ``solutions`` if one is given.

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3)
        >>> upper_bound(ITDTEnv(cfg, batch_size=[2], seed=0).reset(), cfg).shape
        torch.Size([2])
    """
    best_rate = float(_rate(config.altitude, config))
    values = []
    for inst in slot_instances(td, config):
        sol = solve_slot(inst.with_rate(best_rate), time_limit=time_limit)
        if solutions is not None:
            solutions.append(sol)
        exact = sol.objective if sol.status == "optimal" else -math.inf
        value = float(np.fmax(sol.bound, exact))  # the proven bound (NaN-safe)
        if not math.isfinite(value):
            logger.warning("upper bound: no proven bound (%s); using +inf", sol.status)
            value = math.inf
        values.append(value)
    return torch.tensor(values, dtype=torch.float64)


class UpperBoundPolicy(GreedyPolicy):
    """Acts like :class:`GreedyPolicy` and writes :func:`upper_bound` at ``"upper_bound"``.

    The bound is a value, not a feasible policy: the actions only drive the environment
    through its seeded episodes (whose data do not depend on the actions), and the sum of
    ``"upper_bound"`` over an episode bounds every policy's return on that episode.
    ``solve_times`` and ``statuses`` collect every solve, like :class:`SlotOptimumPolicy`.

    Args:
        config: the environment config.
        time_limit: (keyword) the solver's limit per slot (s); None: none (exact).

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3, episode_length=2),
        ...               batch_size=[2], seed=0)
        >>> td = env.rollout(2, UpperBoundPolicy(env.config))
        >>> bool((td["upper_bound"] >= td["next", "reward"]).all())
        True
    """

    def __init__(self, config: ITDTConfig, *, time_limit: float | None = None) -> None:
        super().__init__(config)
        self.time_limit, self.solve_times, self.statuses = time_limit, [], []
        self.out_keys = [*self.out_keys, UPPER_BOUND_KEY]

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        super().forward(td)
        sols: list = []
        bound = upper_bound(td, self.config, time_limit=self.time_limit, solutions=sols)
        self.solve_times += [sol.solve_time for sol in sols]
        self.statuses += [sol.status for sol in sols]
        td.set(UPPER_BOUND_KEY, bound.to(td.get(("sensor", "s_max")).dtype).unsqueeze(-1))
        return td


def episode_upper_bound(rollout: TensorDictBase, config: ITDTConfig, **kwargs) -> Tensor:
    """The bound on every policy's return of each episode of a rollout ``[B, T]``: ``[B]``.

    Any policy's rollout of the same seeded episodes gives the same bound (the data do not
    depend on the actions); ``rollout["upper_bound"]`` is used where present.

    >>> from itdt_rl.envs import ITDTEnv
    >>> cfg = ITDTConfig(num_uavs=1, num_sensors=2, episode_length=2)
    >>> episode_upper_bound(ITDTEnv(cfg, batch_size=[3], seed=0).rollout(2), cfg).shape
    torch.Size([3])
    """
    if UPPER_BOUND_KEY in rollout:
        return rollout.get(UPPER_BOUND_KEY).squeeze(-1).double().sum(-1)
    slots = range(rollout.batch_size[-1])
    return torch.stack([upper_bound(rollout[:, t], config, **kwargs) for t in slots], -1).sum(-1)


#: The references by name (``make_baseline``, ``python -m itdt_rl.evaluate policy=...``).
BASELINES = {"random": RandomPolicy, "greedy": GreedyPolicy, "optimum": SlotOptimumPolicy,
             "upper_bound": UpperBoundPolicy}


def make_baseline(name: str, config: ITDTConfig, seed: int = 0, *,
                  time_limit: float | None = None) -> TensorDictModuleBase:
    """The reference ``name`` of :data:`BASELINES` for ``config``.

    ``seed`` seeds the random policy (the others are deterministic); ``time_limit`` is
    the per-slot solver limit (s) of ``"optimum"`` and ``"upper_bound"``.

    Examples:
        >>> type(make_baseline("greedy", ITDTConfig())).__name__
        'GreedyPolicy'
        >>> make_baseline("smart", ITDTConfig())
        Traceback (most recent call last):
        ...
        ValueError: unknown baseline 'smart'; known: ['random', 'greedy', 'optimum', 'upper_bound']
    """
    if name not in BASELINES:
        raise ValueError(f"unknown baseline {name!r}; known: {list(BASELINES)}")
    kwargs = {"seed": seed} if name == "random" else {}
    if name in ("optimum", "upper_bound"):
        kwargs["time_limit"] = time_limit
    return BASELINES[name](config, **kwargs)
