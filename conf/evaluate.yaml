# The config of `python -m itdt_rl.evaluate`: score one policy on seeded episodes.
defaults:
  - env: itdt            # itdt_rl/envs (ITDTConfig); a checkpoint brings its own env config
  - _self_

# A reference (random | greedy | optimum | upper_bound) or a training checkpoint:
# .../checkpoints/last.pt, its run directory or a policy file. env.* overrides given with a
# checkpoint score a set-based policy zero-shot in that environment (another N, R, ...); a
# flat policy is refused.
policy: greedy
episodes: 16             # parallel episodes, the same for every policy given the seed
seed: 12345              # the scoring episodes' seed (metrics.SCORING_SEED; not train.eval_seed, 777)
plot_trajectories: true  # trajectories.png: the UAV paths of episode 0 (Fig. 10)
time_limit: null         # per-slot solver limit (s) of optimum / upper_bound; null: exact

hydra:
  run:
    dir: outputs/evaluate/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/evaluate/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
