"""Actors, critics and the joint policy pipeline of the ITDT groups."""
from itdt_rl.modules.actors import StraightThroughGumbelHead, make_group_actor
from itdt_rl.modules.builders import ModelConfig, build_critics, build_joint_policy
from itdt_rl.modules.critics import CentralCritic, make_central_critic, make_twin_critics
from itdt_rl.modules.policy import ExplorationPolicy, JointPolicy

__all__ = [
    "CentralCritic",
    "ExplorationPolicy",
    "JointPolicy",
    "ModelConfig",
    "StraightThroughGumbelHead",
    "build_critics",
    "build_joint_policy",
    "make_central_critic",
    "make_group_actor",
    "make_twin_critics",
]
