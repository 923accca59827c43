#!/usr/bin/env bash
# Create .venv with the CPU build of torch (installed first, so that the torch range
# in pyproject.toml is already satisfied and no CUDA build is fetched),
# then the package with its dev and pettingzoo extras (the tests check the PettingZoo env). Idempotent: a second run is quick.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null 2>&1 || PY=python3
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q torch==2.13.0
.venv/bin/python -m pip install -q -e ".[dev,pettingzoo]"
