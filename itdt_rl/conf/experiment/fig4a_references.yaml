# @package _global_
# The reference policies of Fig. 4a and Fig. 5 (N=5, R=40), for the evaluate app:
#   python -m itdt_rl.evaluate -m +experiment=fig4a_references
# episodes and seed are the training runs' train.eval_episodes and train.eval_seed, so the
# references score the same episodes as the trained policies' evaluations.
env:
  num_uavs: 5
  num_sensors: 40
episodes: 16
seed: 12345
hydra:
  sweep:
    dir: multirun/fig4a_references/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweeper:
    params:
      policy: random,greedy,optimum,upper_bound
