# The paper-literal networks: flat MLPs over the concatenated observations (and, for the
# critics, over the 2,825-long joint observation-action vector at N=5, R=40). What it
# changes of the defaults (model/default: ModelConfig, see docs/configuration.md).
defaults:
  - default
  - _self_

sensor_actor: mlp
uav_actor: mlp
critic: mlp
actor_cells: [256, 256]
sensor_actor_cells: [64, 64]
critic_cells: [256, 256]
pair_cells: [128]               # unused by the flat critic
offloading_temperature: 0.1     # unused by the flat critic
offloading_head: tanh
distance_prior: 0.0             # unused by the flat sensor actor
centroid_prior: 0.0             # unused by the flat UAV actor
