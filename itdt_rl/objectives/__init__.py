"""Losses: multi-group TD3 and DDPG over a joint policy and centralized critics."""
from itdt_rl.objectives.actor_critic import (
    LOSSES,
    MultiGroupActorCriticLoss,
    MultiGroupDDPGLoss,
    MultiGroupTD3Loss,
)

__all__ = ["LOSSES", "MultiGroupActorCriticLoss", "MultiGroupDDPGLoss", "MultiGroupTD3Loss"]
