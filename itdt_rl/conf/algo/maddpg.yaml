# MADDPG: one critic, simultaneous update, teammates from the buffer.
defaults:
  - objective: ddpg
  - updater: simultaneous
  - exploration: gaussian
  - _self_

name: maddpg
updater:
  policy_delay: 1
