"""Losses: multi-group TD3, DDPG and soft actor-critic over a joint policy and centralized
critics, the on-policy PPO objective over its probabilistic form and a value, and the
behaviour terms toward a reference's decisions."""
from itdt_rl.objectives.actor_critic import (
    LOSSES,
    MultiGroupActorCriticLoss,
    MultiGroupDDPGLoss,
    MultiGroupTD3Loss,
)
from itdt_rl.objectives.behaviour import BehaviourRegularizer, behaviour_losses
from itdt_rl.objectives.ppo import MultiGroupPPOLoss
from itdt_rl.objectives.protocol import Objective
from itdt_rl.objectives.sac import MultiGroupSACLoss

#: The library's objectives by short name: the options of the config group ``algo/objective``.
OBJECTIVES = {"td3": MultiGroupTD3Loss, "ddpg": MultiGroupDDPGLoss, "sac": MultiGroupSACLoss,
              "ppo": MultiGroupPPOLoss}

__all__ = [
    "LOSSES",
    "OBJECTIVES",
    "BehaviourRegularizer",
    "MultiGroupActorCriticLoss",
    "MultiGroupDDPGLoss",
    "MultiGroupPPOLoss",
    "MultiGroupSACLoss",
    "MultiGroupTD3Loss",
    "Objective",
    "behaviour_losses",
]
