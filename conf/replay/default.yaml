# TorchRL replay buffer (ReplayConfig): the paper's capacity and batch size.
capacity: 1000000
batch_size: 256
