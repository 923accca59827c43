"""What an algorithm's objective is to the rest of the library (:class:`Objective`)."""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import torch
from tensordict import TensorDictBase


@runtime_checkable
class Objective(Protocol):
    """A loss with a critic term and an actor term that an updater can schedule apart
    (a TorchRL ``LossModule``; :class:`~itdt_rl.objectives.MultiGroupTD3Loss` is one).

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> from itdt_rl.modules import ModelConfig, build_critics, build_joint_policy
        >>> from itdt_rl.objectives import MultiGroupDDPGLoss
        >>> cfg, model = ITDTConfig(num_uavs=1, num_sensors=2), ModelConfig([8], [8])
        >>> loss = MultiGroupDDPGLoss(build_joint_policy(cfg, model), build_critics(cfg, model, 1))
        >>> isinstance(loss, Objective), isinstance(model, Objective)
        (True, False)
    """

    #: the policy whose parameters the actor term trains
    policy: Any

    def value_loss(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict]:
        """The critics' loss on a replay batch, and what it logs."""

    def actor_loss(self, tensordict: TensorDictBase, *,
                   live: Mapping[str, torch.Tensor] | None = None,
                   from_buffer: Mapping[str, torch.Tensor] | None = None) -> tuple[torch.Tensor, dict]:
        """The actors' loss with only the ``live`` agents carrying gradient."""
