"""The references by name: :data:`BASELINES` and :func:`make_baseline`."""
from __future__ import annotations

from tensordict.nn import TensorDictModuleBase

from itdt_rl.baselines.bound import UpperBoundPolicy
from itdt_rl.baselines.heuristics import GreedyPolicy, RandomPolicy
from itdt_rl.baselines.optimum import SlotOptimumPolicy
from itdt_rl.envs.config import ITDTConfig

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
