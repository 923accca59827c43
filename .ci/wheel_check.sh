#!/usr/bin/env bash
# The install outside the checkout: build a wheel, install it into a fresh venv in a
# temporary directory, and train and evaluate a tiny run from there (no repository files
# on the path: the configs must come from the wheel).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null 2>&1 || PY=python3
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
"$PY" -m pip wheel -q --no-deps -w "$WORK/dist" .
"$PY" -m venv "$WORK/venv"
PIP=("$WORK/venv/bin/python" -m pip install -q)
"${PIP[@]}" "torch==2.13.0+cpu" 2>/dev/null \
  || "${PIP[@]}" "torch==2.13.0" --index-url https://download.pytorch.org/whl/cpu
"${PIP[@]}" "$WORK"/dist/itdt_rl-*.whl
mkdir "$WORK/elsewhere"
cd "$WORK/elsewhere"
unset PYTHONPATH
"$WORK/venv/bin/itdt-train" algo=matd3 env.num_uavs=2 env.num_sensors=3 env.episode_length=5 \
  model.actor_cells=[8] model.sensor_actor_cells=[8] model.critic_cells=[8] \
  replay.capacity=100 replay.batch_size=4 train.num_envs=2 train.total_frames=20 \
  train.updates_per_iteration=1 train.eval_episodes=1 train.progress=false \
  algo.exploration.warmup_frames=10 hydra.run.dir=run
test -s run/checkpoints/last.pt
"$WORK/venv/bin/itdt-evaluate" policy=run env.num_uavs=2 env.num_sensors=3 \
  env.episode_length=5 episodes=1 plot_trajectories=false hydra.run.dir=evaluation
test -s evaluation/summary.json
echo "wheel check: trained and evaluated from $(pwd) with $(ls "$WORK"/dist)"
