"""Losses: multi-group TD3, DDPG and soft actor-critic over a joint policy and centralized
critics, and the behaviour terms toward a reference's decisions."""
from itdt_rl.objectives.actor_critic import (
    LOSSES,
    MultiGroupActorCriticLoss,
    MultiGroupDDPGLoss,
    MultiGroupTD3Loss,
)
from itdt_rl.objectives.behaviour import BehaviourRegularizer, behaviour_losses
from itdt_rl.objectives.sac import MultiGroupSACLoss

__all__ = [
    "LOSSES",
    "BehaviourRegularizer",
    "MultiGroupActorCriticLoss",
    "MultiGroupDDPGLoss",
    "MultiGroupSACLoss",
    "MultiGroupTD3Loss",
    "behaviour_losses",
]
