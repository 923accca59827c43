# Actor and critic networks (ModelConfig): built on the problem's structure.
sensor_actor: per_uav     # per_uav (one score head shared by the UAVs) | mlp (flat)
uav_actor: per_sensor     # per_sensor (one step head shared by the sensor slots) | mlp (flat)
critic: pooled            # pooled (sensor-UAV pairs pooled per UAV, a value per UAV) | mlp (flat)
actor_cells: [64]              # UAV actors
sensor_actor_cells: [32]        # sensor actors (R x N score rows per batch entry)
critic_cells: [64, 64]          # the critic (the pooled critic's per-UAV heads)
pair_cells: [64]                # the pooled critic's sensor-UAV pair encoder
offloading_temperature: 1.0     # softmax temperature of the pooled offloading's gradient
distance_prior: 20.0            # initial lean of the sensor scores toward the nearest UAV (learnable)
centroid_prior: 5.0             # initial lean of the UAV flight toward its sensors' centroid (learnable)
activation: relu
share_params: true        # one actor per group; false: one per agent (flat actors only)
offloading_head: gumbel   # gumbel (straight-through Gumbel-softmax: sampled while training) | tanh scores
gumbel_temperature: 1.0
