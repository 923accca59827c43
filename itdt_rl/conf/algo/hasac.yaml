# HASAC: soft actor-critic with the sequential (heterogeneous-agent) update: the sensor
# policy first, then the UAV policy against the sensors' freshly updated samples.
defaults:
  - objective: sac
  - updater: sequential
  - exploration: sample
  - _self_

name: hasac
updater:
  policy_delay: 1
