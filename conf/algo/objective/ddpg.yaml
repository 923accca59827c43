# Multi-group DDPG: one critic, no target smoothing.
kind: ddpg
num_critics: 1
policy_noise: 0.0
noise_clip: 0.0
gamma: 0.99
reward_scale: 0.01
reward: per_uav           # per_uav (a value head per UAV on its reward share) | shared
