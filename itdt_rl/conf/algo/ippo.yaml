# IPPO: MAPPO with per-agent values on each agent's own observation.
defaults:
  - mappo
  - _self_

name: ippo
objective:
  value: local
