# Actor and critic networks (ModelConfig).
actor_cells: [256, 256]         # UAV actors
sensor_actor_cells: [64, 64]    # sensor actors: R x batch rows, so kept small
critic_cells: [256, 256]
activation: relu
share_params: true        # one actor per group; false: one per agent
offloading_head: tanh     # tanh scores | gumbel (straight-through Gumbel-softmax)
gumbel_temperature: 1.0
