# Uniform random warm-up, then Gaussian noise whose std decays linearly (ExplorationConfig).
sigma_init: 0.3
sigma_end: 0.05
annealing_frames: 500000
warmup_frames: 20000
