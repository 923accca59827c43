# @package _global_
# Fig. 6b: final system utility (eval utility) of the four algorithms vs
# the number of roadside sensors R in {20, 40, 60, 80} (N=5).
#   python -m itdt_rl.train -m +experiment=fig6b
#   python -m itdt_rl.evaluate -m +experiment=fig6b_references
#   python -m itdt_rl.plot multirun/fig6b/<date>/<time> multirun/fig6b_references/<date>/<time>
env:
  num_uavs: 5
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
    dir: multirun/fig6b/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweeper:
    params:
      algo: su_hatd3,haddpg,matd3,maddpg
      env.num_sensors: 20,40,60,80
      seed: 0,1,2
