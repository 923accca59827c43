# MAPPO: the PPO objective over a centralized value of the joint state (the pooled
# value), every actor stepped on the same minibatches, collected by the policy itself.
defaults:
  - objective: ppo
  - updater: simultaneous_ppo
  - exploration: on_policy
  - _self_

name: mappo
# The batch sweep's steady setting (docs/algorithms.md, "The UAVs' KL stop"): the UAVs'
# rate 1e-4 (the sensors keep their own, sensor_actor_lr) and their steps stopped at an
# approximate KL of 0.02 from the collecting policy. HAPPO and IPPO inherit both.
updater:
  actor_lr: 1.0e-4
  target_kl: 0.02
