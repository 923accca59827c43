# Simultaneous actor update: every unit against the same joint action.
kind: simultaneous
unit: group
order: [sensor, uav]
shuffle: false
teammates: buffer         # buffer (MADDPG) | policy
policy_delay: 2
tau: 0.005
actor_lr: 1.0e-4
critic_lr: 1.0e-3
max_grad_norm: null
sensor_actor_lr: 3.0e-4    # the sensor actors' own rate (null: actor_lr); 3x: see docs/learning.md
