# IPPO: MAPPO with per-agent values on each agent's own observation, on the one team
# reward (per-UAV credit, and with it the split of the UAVs' credit, needs the centralized
# value's per-UAV heads).
defaults:
  - mappo
  - _self_

name: ippo
objective:
  value: local
  reward: shared
  uav_advantage: own
  weights_advantage: gae
  flight_coeff: 1.0
