# `python -m itdt_rl.evaluate --help` (Hydra's help template).
app_name: itdt-evaluate
header: |
  ${hydra.help.app_name} (python -m itdt_rl.evaluate): scores a policy (a reference or a
  trained run) on seeded episodes and prints its utility per slot with a 95% interval,
  fidelity, delay and, where the references of that scale are known, its score;
  summary.json, episodes.csv and trajectories.png go to hydra.run.dir.
footer: |
  Every key: docs/references.md and docs/configuration.md; --cfg job for the resolved
  config. Hydra's own flags (sweeps with -m): --hydra-help.
template: |
  ${hydra.help.header}
  == Config group ==

  env: itdt (the environment; a trained policy brings its own, env.* overrides it)

  == The keys most often changed ==

    policy=greedy              random, greedy, optimum, upper_bound, or a run directory,
                               checkpoint or policy file
    episodes=16                how many seeded episodes (16: the results page's)
    seed=12345                 the episodes' seed (12345: the results page's)
    env.num_sensors=80         another scale (a trained set-based policy: zero-shot)
    time_limit=60              the exact optimum's solver limit per slot (s)

  Also: plot_trajectories=false, -m policy=random,greedy,optimum (a sweep).

  ${hydra.help.footer}
