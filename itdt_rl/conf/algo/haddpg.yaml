# HADDPG: one critic, sequential update.
defaults:
  - objective: ddpg
  - updater: sequential
  - exploration: gaussian
  - _self_

name: haddpg
updater:
  policy_delay: 1
