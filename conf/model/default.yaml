# Actor and critic networks (ModelConfig).
actor_cells: [256, 256]
critic_cells: [256, 256]
activation: relu
share_params: true        # one actor per group; false: one per agent
offloading_head: tanh     # tanh scores | gumbel (straight-through Gumbel-softmax)
gumbel_temperature: 1.0
