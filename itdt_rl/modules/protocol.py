"""What the collecting policy is to the trainer (:class:`Exploration`)."""
from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import torch


@runtime_checkable
class Exploration(Protocol):
    """The policy that collects: a module around the trained policy that counts the
    frames it has collected and explores by them (its ``sigma``); no update runs before
    ``warmup_frames`` (:class:`~itdt_rl.modules.ExplorationPolicy` is one).

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> from itdt_rl.modules import ExplorationPolicy, build_joint_policy
        >>> policy = build_joint_policy(ITDTConfig(num_uavs=1, num_sensors=2))
        >>> isinstance(ExplorationPolicy(policy), Exploration), isinstance(policy, Exploration)
        (True, False)
    """

    #: the policy it explores around
    policy: Any
    #: frames collected so far (a buffer: it is checkpointed)
    frames: torch.Tensor
    #: frames collected before the first update
    warmup_frames: int

    @property
    def sigma(self) -> float:
        """The current exploration scale."""

    def step(self, frames: int) -> None:
        """Counts ``frames`` more collected frames."""
