"""The upper bound on every policy's reward: each slot's program at the best possible
rates, with HiGHS's proven dual bound (docs/references.md)."""
from __future__ import annotations

import logging
import math

import numpy as np
import torch
from tensordict import TensorDictBase
from torch import Tensor

from itdt_rl.baselines.heuristics import GreedyPolicy
from itdt_rl.baselines.optimum import sensor_rate, slot_instances
from itdt_rl.baselines.slot_solver import solve_slot
from itdt_rl.envs.config import ITDTConfig

logger = logging.getLogger(__name__)

#: Where :class:`UpperBoundPolicy` writes the per-slot bound, ``[B, 1]``.
UPPER_BOUND_KEY = "upper_bound"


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
    best_rate = float(sensor_rate(config.altitude, config))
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
    It takes :class:`SlotOptimumPolicy`'s arguments (the config; the solver's ``time_limit``
    per slot) and, like it, collects every solve in ``solve_times`` and ``statuses``.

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

