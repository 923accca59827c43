#!/usr/bin/env bash
# Create .venv with torch 2.13.0 (installed first, so that the torch range in
# pyproject.toml is already satisfied), then the package with its dev and pettingzoo extras (the tests check the PettingZoo env).
# Idempotent: a second run is quick.
#
# TORCH picks the build: "cpu" (the default: a CPU wheel found by pip's own configuration,
# such as a local wheel folder, else the one on PyTorch's CPU index), "cuda" (PyPI's
# default build, which bundles CUDA: several GB), or "keep" (use the torch already in .venv).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3.11}
TORCH=${TORCH:-cpu}
command -v "$PY" >/dev/null 2>&1 || PY=python3
[ -x .venv/bin/python ] || "$PY" -m venv .venv
PIP=(.venv/bin/python -m pip install -q)
"${PIP[@]}" --upgrade pip
case "$TORCH" in
  cpu)
    "${PIP[@]}" "torch==2.13.0+cpu" 2>/dev/null \
      || "${PIP[@]}" "torch==2.13.0" --index-url https://download.pytorch.org/whl/cpu ;;
  cuda) "${PIP[@]}" "torch==2.13.0" ;;
  keep) ;;
  *) echo "TORCH must be cpu, cuda or keep, got '$TORCH'" >&2; exit 2 ;;
esac
"${PIP[@]}" -e ".[dev,pettingzoo]"
