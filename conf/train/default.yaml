# The training loop (TrainConfig). One iteration = one episode in each of num_envs envs.
num_envs: 64
total_frames: 1000000
episodes_per_iteration: 1
updates_per_iteration: 64
eval_every: 10
eval_episodes: 16
eval_seed: 777             # the validation episodes (not evaluate's scoring seed 12345)
checkpoint_every: 25       # a checkpoint (networks, optimizers: MBs; the replay in its own file: up to GBs) every this many iterations
threads: 1                 # a second thread buys 1.3x (docs/learning.md): run two seeds at once instead
progress: true
max_minutes: 27           # a wall-clock budget in minutes, checkpoints included (the iteration crossing it is the last); null: none
eval_policy: target       # what a run evaluates and saves: target (the actors' Polyak average) | online
deliver: best             # the saved policy: best (highest validation return) | last
init_from: null           # a run dir / checkpoint / policy file to warm-start from (any N, R if set-based)
device: cpu               # cpu | cuda | cuda:1 ...: the networks, the replay storage and the updates
keep_replay: false        # keep the replay file when the run finishes (GBs), so that it can be resumed past its end
compile: false            # torch.compile the forwards that need no gradient (about 1.1x an update on CPU: benchmarks/update_cost.py)
clone_from: null          # fit the actors to a reference first: greedy | optimum (beyond the paper; off)
clone_frames: 16000       # the reference frames of that fit (also put in the replay)
clone_steps: 1000         # its Adam steps (batches of replay.batch_size slots)
