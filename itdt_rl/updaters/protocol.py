"""What an update schedule is to the trainer (:class:`Updater`)."""
from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from tensordict import TensorDictBase

from itdt_rl.objectives.behaviour import BehaviourRegularizer


@runtime_checkable
class Updater(Protocol):
    """Steps an objective's optimizers on replay batches, and checkpoints its state
    (:class:`~itdt_rl.updaters.SequentialUpdater` is one).

    Its :attr:`behaviour` term is not checkpointed: a resumed run loads the reference's
    frames into it again (the trainer rolls them out with the same seeds).

    Examples:
        >>> from itdt_rl.updaters import SequentialUpdater
        >>> isinstance(SequentialUpdater.__new__(SequentialUpdater), Updater)
        False
        >>> all(callable(getattr(SequentialUpdater, m)) for m in ("update", "state_dict"))
        True
    """

    #: gradient updates made so far
    num_updates: int
    #: TD3+BC's term on a reference's frames (``train.clone_regularization``), or None
    #: (always None for an on-policy updater)
    behaviour: BehaviourRegularizer | None

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """One update on ``batch``; the numbers it logs."""

    def state_dict(self) -> dict[str, Any]:
        """Everything a resumed run needs (optimizers, counters)."""

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restores :meth:`state_dict`."""
