#!/usr/bin/env bash
# The scale figures (Fig. 4c, 6a, 6b, 6c) under the other reading of eq. 12,
# env.delay=per_task (each task is charged only its own delay, not its UAV's makespan):
# the references and SU-HATD3 (the structured defaults of commit f6cf71f for the
# archived numbers), at the budgets of scripts/run_results_small.sh (about 10 minutes
# with both cores), drawn into docs/results/archive/per_task/ for the archive page,
# docs/results_paper_literal.md. The current results are scripts/run_results.sh's.
#   bash scripts/run_per_task_scales.sh
set -euo pipefail

ROOT=${ROOT:-multirun/results_small/per_task}
RESULTS=${RESULTS:-docs/results/archive/per_task}
EXTRA=(env.delay=per_task)
source "$(dirname "$0")/small_budget.sh"  # PYTHON, train and refs

refs fig6a env.num_uavs=3,5,7,10
refs fig6b env.num_sensors=20,40,60,80
refs fig6c "env.uav_frequency=[250,250],[500,500],[1000,1000],[2000,2000]"
train fig4c 32000 seed=0
train fig6a 16000 seed=0 algo=su_hatd3 env.num_uavs=3,5,7,10
train fig6b 16000 seed=0 algo=su_hatd3 env.num_sensors=20,40,60,80
train fig6c 16000 seed=0 algo=su_hatd3 "env.uav_frequency=[250,250],[500,500],[1000,1000],[2000,2000]"

mkdir -p "$RESULTS"
"$PYTHON" -m itdt_rl.plot "$ROOT/fig4c" --out "$RESULTS" --figure fig4c
for name in fig6a fig6b fig6c; do
  "$PYTHON" -m itdt_rl.plot "$ROOT/$name" "$ROOT/${name}_references" --out "$RESULTS" \
    --figure "$name"
done
echo "sweeps in $ROOT, figures in $RESULTS"
