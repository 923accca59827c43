# MASAC: soft actor-critic with the simultaneous update, teammates from the replay buffer.
defaults:
  - objective: sac
  - updater: simultaneous
  - exploration: sample
  - _self_

name: masac
updater:
  policy_delay: 1
