# SU-HATD3 (the paper): twin critics, sequential update (sensors, then UAVs).
defaults:
  - objective: td3
  - updater: sequential
  - exploration: gaussian
  - _self_

name: su_hatd3
