# MAPPO: the PPO objective over a centralized value of the joint state (the pooled
# value), every actor stepped on the same minibatches, collected by the policy itself.
defaults:
  - objective: ppo
  - updater: simultaneous_ppo
  - exploration: on_policy
  - _self_

name: mappo
