"""Actors, critics and the joint policy pipeline of the ITDT groups."""
from itdt_rl.modules.actors import (
    BodyAndHead,
    StraightThroughGumbelHead,
    actor_network,
    make_group_actor,
    mlp_actor,
)
from itdt_rl.modules.builders import ModelConfig, build_critics, build_joint_policy
from itdt_rl.modules.critics import CentralCritic, make_central_critic
from itdt_rl.modules.policy import ExplorationPolicy, JointPolicy
from itdt_rl.modules.probabilistic import OwnSamples, ProbabilisticJointPolicy
from itdt_rl.modules.protocol import Exploration
from itdt_rl.modules.stochastic import (
    CategoricalOffloading,
    SamplingPolicy,
    StochasticJointPolicy,
    TanhGaussian,
    make_stochastic_policy,
)

#: The library's collecting policies by short name: the options of ``algo/exploration``.
EXPLORATIONS = {"gaussian": ExplorationPolicy, "sample": SamplingPolicy, "on_policy": OwnSamples}

__all__ = [
    "EXPLORATIONS",
    "BodyAndHead",
    "CategoricalOffloading",
    "CentralCritic",
    "Exploration",
    "ExplorationPolicy",
    "JointPolicy",
    "ModelConfig",
    "OwnSamples",
    "ProbabilisticJointPolicy",
    "SamplingPolicy",
    "StochasticJointPolicy",
    "StraightThroughGumbelHead",
    "TanhGaussian",
    "actor_network",
    "build_critics",
    "build_joint_policy",
    "make_central_critic",
    "make_group_actor",
    "make_stochastic_policy",
    "mlp_actor",
]
