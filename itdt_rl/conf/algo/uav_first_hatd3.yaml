# A new algorithm from existing parts, by config alone: SU-HATD3 with the UAV actors
# updated first and the sensor actors trained against the freshly updated UAV policy.
defaults:
  - su_hatd3
  - _self_

name: uav_first_hatd3
updater:
  order: [uav, sensor]
