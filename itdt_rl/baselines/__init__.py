"""Non-learned references: random, greedy, the exact per-slot optimum and an upper bound.

See ``docs/references.md``; :func:`make_baseline` builds one by name.
"""
from itdt_rl.baselines.policies import (
    BASELINES,
    UPPER_BOUND_KEY,
    GreedyPolicy,
    RandomPolicy,
    SlotOptimumPolicy,
    UpperBoundPolicy,
    centroid_motion,
    episode_upper_bound,
    greedy_weights,
    make_baseline,
    nearest_uav,
    slot_instances,
    steps_to_weights,
    upper_bound,
)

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
