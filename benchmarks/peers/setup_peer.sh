#!/usr/bin/env bash
# Makes the virtual environment of one peer learner: .venv-<peer> at the repository root
# (git-ignored), with the CPU build of torch 2.13.0 installed FIRST (so no CUDA build is
# fetched), then this package with its pettingzoo extra and the peer's extra.
#   benchmarks/peers/setup_peer.sh rllib     # ray[rllib] 2.60.0 (pins gymnasium 1.2.2)
#   benchmarks/peers/setup_peer.sh skrl      # skrl 2.1.1
# Idempotent: a second run is quick. Each peer has its own venv: Ray pins gymnasium
# 1.2.2, and neither should change the packages of the project's .venv.
set -euo pipefail
peer=${1:?usage: setup_peer.sh rllib|skrl}
case "$peer" in rllib|skrl) ;; *) echo "unknown peer '$peer' (known: rllib, skrl)" >&2; exit 2;; esac
cd "$(dirname "$0")/../.."
PY=${PYTHON:-python3.11}
venv=".venv-$peer"
[ -x "$venv/bin/python" ] || "$PY" -m venv "$venv"
"$venv/bin/python" -m pip install -q --upgrade pip
"$venv/bin/python" -m pip install -q torch==2.13.0
"$venv/bin/python" -m pip install -q -e ".[pettingzoo,peer-$peer]"
"$venv/bin/python" -c "import torch, itdt_rl.envs.pettingzoo; print('$venv ready, torch', torch.__version__)"
