# @package _global_
# Fig. 6a: final system utility (eval utility) of the four algorithms vs
# the number of UAVs N in {3, 5, 7, 10} (R=40).
#   python -m itdt_rl.train -m +experiment=fig6a
#   python -m itdt_rl.evaluate -m +experiment=fig6a_references
#   python -m itdt_rl.plot multirun/fig6a/<date>/<time> multirun/fig6a_references/<date>/<time>
env:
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
    dir: multirun/fig6a/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweeper:
    params:
      algo: su_hatd3,haddpg,matd3,maddpg
      env.num_uavs: 3,5,7,10
      seed: 0,1,2
