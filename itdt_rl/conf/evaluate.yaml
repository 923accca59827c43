# The config of `python -m itdt_rl.evaluate`: score one policy on seeded episodes.
defaults:
  - env: itdt            # itdt_rl/envs (ITDTConfig); a checkpoint brings its own env config
  - evaluate_defaults    # episodes, seed, plot_trajectories, time_limit (metrics.ScoringConfig)
  - override hydra/help: itdt_evaluate  # --help: conf/hydra/help/itdt_evaluate.yaml
  - _self_

# A reference (random | greedy | optimum | upper_bound) or a training checkpoint:
# .../checkpoints/last.pt, its run directory or a policy file. env.* overrides given with a
# checkpoint score a set-based policy zero-shot in that environment (another N, R, ...); a
# flat policy is refused.
policy: greedy

hydra:
  run:
    dir: outputs/evaluate/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/evaluate/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
