# MAPPO: the PPO objective over a centralized value of the joint state (the pooled
# value), every actor stepped on the same minibatches, collected by the policy itself.
defaults:
  - objective: ppo
  - updater: simultaneous_ppo
  - exploration: on_policy
  - _self_

name: mappo
# The fifth on-policy campaign's setting (docs/algorithms.md, "The UAVs' weights on their
# slot's share", "The sensors' credit from two UAVs"): the UAVs' flight on the team's
# advantage and their step weights on their slot's share against a baseline of their own
# observation; each sensor on its offloaded UAV's advantage plus its mode UAV's; the rates
# adapted to a KL of 0.01 from the collecting policy (the UAVs' from 5e-4, the sensors'
# from 2e-3, a tenth of their default: "The sensors' drift and their rate"). HAPPO
# inherits all of it.
objective:
  uav_advantage: split
  weights_advantage: slot
  sensor_advantage: pair
updater:
  actor_lr: 5.0e-4
  sensor_actor_lr: 2.0e-3
  adaptive_kl: 0.01
