# @package _global_
# Fig. 4c: SU-HATD3's convergence at the scales N in {5, 10} UAVs x R in {20, 50} sensors.
#   python -m itdt_rl.train -m +experiment=fig4c
#   python -m itdt_rl.plot multirun/fig4c/<date>/<time>
defaults:
  - override /algo: su_hatd3
  - _self_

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
    dir: multirun/fig4c/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweeper:
    params:
      env.num_uavs: 5,10
      env.num_sensors: 20,50
      seed: 0,1,2
