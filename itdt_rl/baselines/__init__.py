"""Non-learned references: random and greedy (:mod:`~itdt_rl.baselines.heuristics`), the
exact per-slot optimum (:mod:`~itdt_rl.baselines.optimum`, on the program of
:mod:`~itdt_rl.baselines.slot_program` and its solvers) and an upper bound
(:mod:`~itdt_rl.baselines.bound`).

See ``docs/references.md``; :func:`make_baseline` builds one by name.
"""
from itdt_rl.baselines.bound import (
    UPPER_BOUND_KEY,
    UpperBoundPolicy,
    episode_upper_bound,
    upper_bound,
)
from itdt_rl.baselines.heuristics import (
    GreedyPolicy,
    RandomPolicy,
    centroid_motion,
    greedy_weights,
    nearest_uav,
)
from itdt_rl.baselines.optimum import SlotOptimumPolicy, slot_instances, steps_to_weights
from itdt_rl.baselines.policies import BASELINES, make_baseline

__all__ = [
    "BASELINES",
    "UPPER_BOUND_KEY",
    "GreedyPolicy",
    "RandomPolicy",
    "SlotOptimumPolicy",
    "UpperBoundPolicy",
    "centroid_motion",
    "episode_upper_bound",
    "greedy_weights",
    "make_baseline",
    "nearest_uav",
    "slot_instances",
    "steps_to_weights",
    "upper_bound",
]
