# @package _global_
# The paper-literal learner (Li et al., Section V): flat MLP actors over the concatenated
# observations, flat centralized critics over the joint observation-action vector (2,825
# long at N=5, R=40), one shared reward, one actor learning rate (the paper's gamma 0.99
# and learning rates 1e-4 / 1e-3 are the defaults already). Combine with any algorithm:
#   python -m itdt_rl.train +preset=paper_literal algo=matd3
# docs/learning.md compares it with the structured defaults.
defaults:
  - override /model: paper
algo:
  objective:
    reward: shared
  updater:
    sensor_actor_lr: null   # one actor rate for every group
train:
  eval_policy: online       # the actors' last iterate, as the paper evaluates
