# @package _global_
# The fast learner (beyond the paper; off by default): the actors are first fitted to the
# exact per-slot optimum's decisions on one training episode in 16 environments (800
# frames, about 3 minutes of solver and fit on one core at N=5, R=40), the first 1,000
# updates train the critics alone, and every later actor loss carries TD3+BC's term
# (alpha 2.5) on the optimum's frames. At N=5, R=40 it delivers the release level in half
# its time (docs/learning.md, "Shorter budgets"):
#   python -m itdt_rl.train +preset=clone_optimum_bc train.max_minutes=13.5
# It composes with any algorithm (algo=matd3 ...); the paper's four stay as the paper has them
# without it.
train:
  clone_from: optimum
  clone_frames: 800
  clone_envs: 16
  clone_regularization: 2.5
algo:
  updater:
    critic_warmup_updates: 1000
