# @package _global_
# Fig. 6c: final system utility (eval utility) of the four algorithms vs
# a fixed UAV compute frequency f in {250, 500, 1000, 2000} steps/s (N=5, R=40).
#   python -m itdt_rl.train -m +experiment=fig6c
#   python -m itdt_rl.evaluate -m +experiment=fig6c_references
#   python -m itdt_rl.plot multirun/fig6c/<date>/<time> multirun/fig6c_references/<date>/<time>
env:
  num_uavs: 5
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
    dir: multirun/fig6c/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweeper:
    params:
      algo: su_hatd3,haddpg,matd3,maddpg
      env.uav_frequency: '[250,250],[500,500],[1000,1000],[2000,2000]'
      seed: 0,1,2
