"""The exact per-slot optimum as a policy: each slot's program (:func:`slot_instances`)
solved by :func:`~itdt_rl.baselines.slot_solver.solve_slot`, its solution written as
actions the environment maps back exactly (:func:`steps_to_weights`)."""
from __future__ import annotations

import logging

import numpy as np
import torch
from tensordict import TensorDictBase
from torch import Tensor

from itdt_rl.baselines.heuristics import (
    DecisionPolicy,
    greedy_weights,
    nearest_uav,
)
from itdt_rl.baselines.slot_program import SlotInstance, rate_at_distance
from itdt_rl.baselines.slot_solver import solve_slot
from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.observation import STATE_KEYS
from itdt_rl.envs.physics import distances

logger = logging.getLogger(__name__)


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
    rate = sensor_rate(dist, config)
    constants = {"s_min": config.sensor_min_steps, "f_min": config.sensor_min_fidelity,
                 "step_budget": config.uav_step_budget, "phi_fidelity": config.phi_fidelity,
                 "phi_delay": config.phi_delay, "deadline": config.deadline,
                 "allocation": config.allocation, "delay": config.delay}
    return [SlotInstance(rate=rate[b], data_bits=state["data_size"][b], s_max=state["s_max"][b],
                         frequency=state["frequency"][b], f_max=state["f_max"][b], **constants)
            for b in range(rate.shape[0])]


def sensor_rate(distance, cfg: ITDTConfig) -> np.ndarray:
    """The uplink rate (bit/s) at ``distance`` (m) under ``cfg``'s channel (eq. 3).

    Examples:
        >>> bool(sensor_rate(50.0, ITDTConfig()) > sensor_rate(100.0, ITDTConfig()))
        True
    """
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


class SlotOptimumPolicy(DecisionPolicy):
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
