# Heterogeneous-agent sequential actor update: one unit at a time, fresh teammates.
kind: sequential
unit: group               # group | agent
order: [sensor, uav]      # the paper: sensors first, then UAVs
shuffle: false            # true: HARL's per-update shuffled order
teammates: policy         # policy (fresh) | buffer (not-yet-updated units from replay)
policy_delay: 2
tau: 0.005
actor_lr: 1.0e-4
critic_lr: 1.0e-3
max_grad_norm: null
sensor_actor_lr: 3.0e-4    # the sensor actors' own rate (null: actor_lr); 3x: see docs/learning.md
