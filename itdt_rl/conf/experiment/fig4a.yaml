# @package _global_
# Fig. 4a: convergence (eval return vs frames) of the four algorithms at N=5, R=40.
#   python -m itdt_rl.train -m +experiment=fig4a [train.total_frames=1000000] [seed=0,1,2,3,4]
#   python -m itdt_rl.plot multirun/fig4a/<date>/<time>
# Fig. 5 (mean fidelity and delay per algorithm) is drawn from these same runs.
env:
  num_uavs: 5
  num_sensors: 40
algo:
  exploration:
    annealing_frames: ${train.total_frames}   # the noise decays over the whole budget
train:
  max_minutes: null        # the budget is total_frames, not the default wall-clock budget
  total_frames: 100000     # the budget per run (small default): scale with train.total_frames=...
  eval_every: 2            # iterations (one iteration = num_envs x episode_length frames)
  threads: 1               # one core per job: run n_jobs = cores jobs in parallel
  progress: false
hydra:
  sweep:
    dir: multirun/fig4a/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweeper:
    params:
      algo: su_hatd3,haddpg,matd3,maddpg
      seed: 0,1,2
