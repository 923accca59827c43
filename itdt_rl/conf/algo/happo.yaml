# HAPPO: the PPO objective with the sequential round: one group after the other, each
# weighted by its predecessors' probability ratios, in a random order every iteration.
defaults:
  - mappo
  - override updater: sequential_ppo
  - _self_

name: happo
updater:
  shuffle: true
