# Multi-group soft actor-critic (SACObjectiveConfig): stochastic actors (a categorical
# offloading choice per sensor, a tanh-Gaussian per UAV), twin critics, one entropy
# temperature per group tuned toward a target entropy.
kind: sac
num_critics: 2
gamma: 0.99
reward_scale: 0.01
reward: per_uav                # per_uav (the entropy term split across the UAV heads) | shared
alpha_init: 0.02               # every group's initial temperature
alpha_lr: 3.0e-4               # the temperatures' Adam learning rate
sensor_entropy_fraction: 0.5   # sensors' target entropy: this fraction of log N per sensor
uav_entropy_per_dim: -1.0      # UAVs' target entropy per action dimension (SAC's -dim A)
gumbel_temperature: 1.0        # softmax temperature of the straight-through offloading gradient
log_std_init: -0.5             # the UAV Gaussian's initial log-std (before the tanh)
