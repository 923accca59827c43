# @package _global_
# Fig. 4b: SU-HATD3's convergence under the learning rates 0.05, 0.005 and 0.0005.
# The paper does not say which learning rate it swept: here the actor and the critic share
# the swept value (critic_lr and the sensors' sensor_actor_lr follow actor_lr). To sweep the actor's alone, keep the
# critic at its default with the override algo.updater.critic_lr=0.001.
#   python -m itdt_rl.train -m +experiment=fig4b
#   python -m itdt_rl.plot multirun/fig4b/<date>/<time>
defaults:
  - override /algo: su_hatd3
  - _self_

env:
  num_uavs: 5
  num_sensors: 40
algo:
  updater:
    critic_lr: ${algo.updater.actor_lr}
    sensor_actor_lr: ${algo.updater.actor_lr}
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
    dir: multirun/fig4b/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweeper:
    params:
      algo.updater.actor_lr: 0.05,0.005,0.0005
      seed: 0,1,2
