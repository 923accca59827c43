"""A run's progress, as the trainer counts it and a checkpoint saves it."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass
class RunState:
    """A run's progress: what the trainer counts and a checkpoint saves and restores
    (beside the networks', optimizers', replay's and RNGs' states).

    Args:
        iteration: iterations done.
        frames: frames collected.
        elapsed: seconds of the training loop so far, summed over resumes.
        best_eval: the best validation return so far (``train.deliver=best``).
        best_iteration: the iteration it was reached at (0: the started policy).
        warm_start: the tensors ``train.init_from`` loaded, by part.
        clone: ``train.clone_from``'s fit: its frames, seconds and final losses.
        last_eval: the last evaluation's metrics.

    Examples:
        >>> state = RunState(iteration=3, frames=30, best_eval=1.5, best_iteration=2)
        >>> RunState.from_checkpoint(state.to_checkpoint()) == state
        True
    """

    iteration: int = 0
    frames: int = 0
    elapsed: float = 0.0
    best_eval: float | None = None
    best_iteration: int | None = None
    warm_start: dict[str, int] | None = None
    clone: dict[str, float] | None = None
    last_eval: dict[str, float] = field(default_factory=dict)

    def to_checkpoint(self) -> dict[str, Any]:
        """The entries of a checkpoint that hold it (plain data)."""
        return asdict(self)

    @classmethod
    def from_checkpoint(cls, state: Mapping[str, Any]) -> RunState:
        """Reads it back from a checkpoint's entries (``best_iteration``, ``warm_start``
        and ``clone`` may be absent)."""
        best, best_iteration = state["best_eval"], state.get("best_iteration")
        return cls(
            iteration=int(state["iteration"]), frames=int(state["frames"]),
            elapsed=float(state["elapsed"]), best_eval=None if best is None else float(best),
            best_iteration=None if best_iteration is None else int(best_iteration),
            warm_start=state.get("warm_start"), clone=state.get("clone"),
            last_eval={str(k): float(v) for k, v in dict(state["last_eval"]).items()})
