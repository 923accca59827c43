#!/usr/bin/env bash
# The reduced-budget version of scripts/run_experiments.sh that produced docs/results/
# on the 2-core development machine (about 65 minutes with both cores). Every figure of
# the paper with the paper's grids, 1-3 seeds, and budgets of 16k-48k frames per run instead
# of the paper's ~1e6; docs/results.md says what that means for each claim.
#   bash scripts/run_results_small.sh
set -euo pipefail

ROOT=${ROOT:-multirun/results_small}
RESULTS=${RESULTS:-docs/results}
source "$(dirname "$0")/small_budget.sh"  # PYTHON, train and refs

train fig4a 48000 seed=0,1,2
train fig4a_sac 48000 seed=0,1,2
refs fig4a
train fig4b 48000 seed=0
train fig4c 32000 seed=0
train fig6a 16000 seed=0 env.num_uavs=3,5,7,10
refs fig6a env.num_uavs=3,5,7,10
train fig6b 16000 seed=0 env.num_sensors=20,40,60,80
refs fig6b env.num_sensors=20,40,60,80
train fig6c 16000 seed=0 "env.uav_frequency=[250,250],[500,500],[1000,1000],[2000,2000]"
refs fig6c "env.uav_frequency=[250,250],[500,500],[1000,1000],[2000,2000]"
train fig10 16000 seed=0

mkdir -p "$RESULTS"
"$PYTHON" -m itdt_rl.plot "$ROOT/fig4a" "$ROOT/fig4a_sac" "$ROOT/fig4a_references" \
  --out "$RESULTS" --figure fig4a --figure fig5
"$PYTHON" -m itdt_rl.plot "$ROOT/fig4b" --out "$RESULTS" --figure fig4b
"$PYTHON" -m itdt_rl.plot "$ROOT/fig4c" --out "$RESULTS" --figure fig4c
for name in fig6a fig6b fig6c; do
  "$PYTHON" -m itdt_rl.plot "$ROOT/$name" "$ROOT/${name}_references" --out "$RESULTS" \
    --figure "$name"
done
"$PYTHON" -m itdt_rl.plot "$ROOT/fig10" --out "$RESULTS" --figure fig10
echo "sweeps in $ROOT, figures in $RESULTS"
