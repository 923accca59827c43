# @package _global_
# Fig. 4a's comparison extended by the soft actor-critic pair built from the same parts:
# HASAC (sequential) and MASAC (simultaneous), at fig4a's budget and seeds. Plot both
# sweeps together:
#   python -m itdt_rl.train -m +experiment=fig4a_sac [train.total_frames=...] [seed=...]
#   python -m itdt_rl.plot multirun/fig4a/<date>/<time> multirun/fig4a_sac/<date>/<time> --figure fig4a
env:
  num_uavs: 5
  num_sensors: 40
train:
  max_minutes: null        # the budget is total_frames, not the default wall-clock budget
  total_frames: 100000     # fig4a's budget per run
  eval_every: 2
  threads: 1
  progress: false
hydra:
  sweep:
    dir: multirun/fig4a_sac/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweeper:
    params:
      algo: hasac,masac
      seed: 0,1,2
