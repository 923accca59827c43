"""The UAVs' action in parts that a PPO objective can credit apart (the split credit,
``algo.objective.uav_advantage=split``): which dimensions each part holds, and the
probabilistic actor of one part over the UAV actor's own Gaussian.
"""
from __future__ import annotations

import torch
from tensordict.nn import ProbabilisticTensorDictSequential, TensorDictModule
from torch import Tensor

from itdt_rl.modules.probabilistic import (
    ActingDimensions,
    ActingNormal,
    ProbabilisticJointPolicy,
    _probabilistic,
)

__all__ = ["UAV_PARTS", "PartDimensions", "uav_part_actor"]

#: The parts of a UAV's action whose terms the PPO objective can credit apart: its flight
#: (the first two dimensions) and its sensors' step weights (the rest).
UAV_PARTS = ("flight", "weights")


class PartDimensions(ActingDimensions):
    """:class:`ActingDimensions` restricted to one of :data:`UAV_PARTS`: 1 on the flight
    alone, or on the acting weights alone.

    Examples:
        >>> offloading = torch.tensor([[0.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
        >>> PartDimensions("flight")(offloading).tolist()
        [[1.0, 1.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0, 0.0]]
        >>> PartDimensions("weights")(offloading).tolist()
        [[0.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 1.0, 0.0, 1.0]]
    """

    def __init__(self, part: str) -> None:
        super().__init__()
        if part not in UAV_PARTS:
            raise ValueError(f"part must be one of {list(UAV_PARTS)}, got {part!r}")
        self.part = part

    def forward(self, sensor_action: Tensor) -> Tensor:
        acting = super().forward(sensor_action)
        flight = torch.zeros_like(acting)
        flight[..., :2] = 1.0
        return acting * flight if self.part == "flight" else acting * (1.0 - flight)



def uav_part_actor(policy: ProbabilisticJointPolicy, part: str) -> ProbabilisticTensorDictSequential:
    """The UAVs' probabilistic actor over one part of their action (:data:`UAV_PARTS`):
    the same Gaussian module (its parameters are the UAV actor's), its density the
    part's acting dimensions (:class:`PartDimensions`), its log-probability written to
    ``("uav", "log_prob_<part>")``. The two parts' log-probabilities sum to the acting
    density's.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules.builders import build_joint_policy
        >>> from itdt_rl.modules.probabilistic import make_probabilistic_policy
        >>> config = ITDTConfig(num_uavs=2, num_sensors=3)
        >>> ppo = make_probabilistic_policy(build_joint_policy(config))
        >>> td = ppo(ITDTEnv(config, batch_size=[4], seed=0).reset())
        >>> parts = sum(uav_part_actor(ppo, p).get_dist(td).log_prob(td["uav", "pre_tanh"])
        ...             for p in UAV_PARTS)
        >>> torch.allclose(parts, td["uav", "log_prob"])
        True
    """
    gaussian = policy.uav_actor.module[0].module
    return _probabilistic(gaussian, "uav", ["loc", "scale", ("acting", f"acting_{part}")],
                          ActingNormal,
                          TensorDictModule(PartDimensions(part), in_keys=[("sensor", "action")],
                                           out_keys=[("uav", f"acting_{part}")]),
                          log_prob_key=("uav", f"log_prob_{part}"))
