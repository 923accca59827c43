# Multi-group TD3: twin critics, target policy smoothing on every group's action.
kind: td3
num_critics: 2
policy_noise: 0.2
noise_clip: 0.5
gamma: 0.99
reward_scale: 0.01
reward: per_uav           # per_uav (a value head per UAV on its reward share) | shared
