# @package _global_
# The reference policies of Fig. 6c (N=5, R=40, f in {250, 500, 1000, 2000} steps/s),
# for the evaluate app:
#   python -m itdt_rl.evaluate -m +experiment=fig6c_references
# episodes and seed are the training runs' train.eval_episodes and train.eval_seed, so the
# references score the same episodes as the trained policies' evaluations.
env:
  num_uavs: 5
  num_sensors: 40
episodes: 16
seed: 12345
hydra:
  sweep:
    dir: multirun/fig6c_references/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweeper:
    params:
      policy: random,greedy,optimum,upper_bound
      env.uav_frequency: '[250,250],[500,500],[1000,1000],[2000,2000]'
