# @package _global_
# Fig. 10: UAV trajectories of a trained SU-HATD3 at N=2, R=40. This sweep trains the
# policies; the trajectories are drawn from a run's checkpoint (docs/experiments.md).
#   python -m itdt_rl.train -m +experiment=fig10
defaults:
  - override /algo: su_hatd3
  - _self_

env:
  num_uavs: 2
  num_sensors: 40
algo:
  exploration:
    annealing_frames: ${train.total_frames}
train:
  max_minutes: null        # the budget is total_frames, not the default wall-clock budget
  total_frames: 100000
  eval_every: 2
  threads: 1
  progress: false
hydra:
  sweep:
    dir: multirun/fig10/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweeper:
    params:
      seed: 0,1,2
