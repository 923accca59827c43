"""Losses: multi-group TD3, DDPG and soft actor-critic over a joint policy and centralized
critics."""
from itdt_rl.objectives.actor_critic import (
    LOSSES,
    MultiGroupActorCriticLoss,
    MultiGroupDDPGLoss,
    MultiGroupTD3Loss,
)
from itdt_rl.objectives.sac import MultiGroupSACLoss

__all__ = [
    "LOSSES",
    "MultiGroupActorCriticLoss",
    "MultiGroupDDPGLoss",
    "MultiGroupSACLoss",
    "MultiGroupTD3Loss",
]
