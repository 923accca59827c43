# MAPPO: the PPO objective over a centralized value of the joint state (the pooled
# value), every actor stepped on the same minibatches, collected by the policy itself.
defaults:
  - objective: ppo
  - updater: simultaneous_ppo
  - exploration: on_policy
  - _self_

name: mappo
# docs/algorithms.md, "The UAVs' weights on their slot's share", "The flight held": the
# UAVs' step weights on their slot's share against a baseline of their own observation,
# their flight held at the centroid prior's (no policy gradient on its own parameters);
# the rates adapted to a KL of 0.01 from the collecting policy (the UAVs' from 5e-4, the
# sensors' from 2e-3, a tenth of their default: "The sensors' drift and their rate").
# The sensors credited with the slot's difference reward: the slot's reward as it was
# minus its expectation over the sensor's own choice, every other action held, from the
# environment's slot model ("The sensors' difference credit"). HAPPO inherits all of it.
objective:
  sensor_advantage: difference
  uav_advantage: split
  weights_advantage: slot
  flight_coeff: 0.0
updater:
  actor_lr: 5.0e-4
  sensor_actor_lr: 2.0e-3
  adaptive_kl: 0.01
