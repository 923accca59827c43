# IPPO: MAPPO with per-agent values on each agent's own observation, on the one team
# reward (per-UAV credit, and with it the split of the UAVs' credit, needs the centralized
# value's per-UAV heads), each agent credited with its own value's GAE of that reward (no
# slot model: the sensors' difference credit is MAPPO's).
defaults:
  - mappo
  - _self_

name: ippo
objective:
  value: local
  reward: shared
  sensor_advantage: offloaded
  uav_advantage: own
  weights_advantage: gae
  flight_coeff: 1.0
