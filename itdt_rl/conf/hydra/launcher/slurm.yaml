# @package hydra.launcher
# A Slurm cluster through the submitit launcher (pip install -e '.[slurm]'): one job per
# sweep point, as a Slurm job array. Use with
#   python -m itdt_rl.train -m +experiment=fig6a hydra/launcher=slurm \
#       hydra.launcher.partition=<partition> train.threads=2
# Sized for one run at the paper's budget (train.total_frames=1000000): about 2 h on one
# core at N=5, R=40 (longer at N=10 or R=80). Memory is mostly the replay buffer once full:
# 1e6 transitions take about 3.4 GB at N=5, R=40 and 10 GB at N=10, R=80. Override any
# field on the command line (hydra.launcher.timeout_min=..., hydra.launcher.mem_gb=...).
defaults:
  - submitit_slurm

timeout_min: 720          # 12 h per run
cpus_per_task: 2          # match train.threads
mem_gb: 16
tasks_per_node: 1
nodes: 1
partition: null           # your cluster's partition
array_parallelism: 64     # at most this many runs at once
# checkpoints let a preempted run continue: resume=<run dir> (see itdt_rl/train.py)
max_num_timeout: 0
