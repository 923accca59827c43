#!/usr/bin/env bash
# Runs every sweep of the paper's Section VI (docs/experiments.md) with Hydra's joblib
# launcher, then draws the figures into docs/results/. Hours to days at the paper's
# budget: not run by the tests. Run from the repository root:
#   bash scripts/run_experiments.sh
#   FRAMES=1000000 SEEDS=0,1,2,3,4 JOBS=8 bash scripts/run_experiments.sh
set -euo pipefail

FRAMES=${FRAMES:-100000}   # train.total_frames of every training run (the paper: ~1e6)
SEEDS=${SEEDS:-0,1,2}      # the training seeds of every sweep
JOBS=${JOBS:-2}            # runs in parallel (one core each: train.threads=1)
ROOT=${ROOT:-multirun/paper/$(date +%Y-%m-%d_%H-%M-%S)}   # where the sweeps go
RESULTS=${RESULTS:-docs/results}                          # where the figures go
PYTHON=${PYTHON:-python}

LAUNCH=(hydra/launcher=joblib "hydra.launcher.n_jobs=$JOBS")

train_sweep() {  # train_sweep NAME: the training sweep of +experiment=NAME
  "$PYTHON" -m itdt_rl.train -m "+experiment=$1" "${LAUNCH[@]}" "hydra.sweep.dir=$ROOT/$1" \
    "train.total_frames=$FRAMES" "seed=$SEEDS" train.threads=1
}

references() {  # references NAME: the reference policies of +experiment=NAME_references
  "$PYTHON" -m itdt_rl.evaluate -m "+experiment=$1_references" "${LAUNCH[@]}" \
    "hydra.sweep.dir=$ROOT/$1_references"
}

# Fig. 4a-c (4a with HASAC/MASAC), Fig. 6a-c and Fig. 10 train; Fig. 5 reuses the runs of Fig. 4a.
for name in fig4a fig4a_sac fig4b fig4c fig6a fig6b fig6c fig10; do
  train_sweep "$name"
done
for name in fig4a fig6a fig6b fig6c; do
  references "$name"
done

mkdir -p "$RESULTS"
"$PYTHON" -m itdt_rl.plot "$ROOT/fig4a" "$ROOT/fig4a_sac" "$ROOT/fig4a_references" \
  --out "$RESULTS" --figure fig4a --figure fig5
"$PYTHON" -m itdt_rl.plot "$ROOT/fig4b" --out "$RESULTS" --figure fig4b
"$PYTHON" -m itdt_rl.plot "$ROOT/fig4c" --out "$RESULTS" --figure fig4c
for name in fig6a fig6b fig6c; do
  "$PYTHON" -m itdt_rl.plot "$ROOT/$name" "$ROOT/${name}_references" --out "$RESULTS" \
    --figure "$name"
done
# Fig. 10: one evaluation episode of the lowest-seed run, from its checkpoint.
"$PYTHON" -m itdt_rl.plot "$ROOT/fig10" --out "$RESULTS" --figure fig10
echo "sweeps in $ROOT, figures in $RESULTS"
