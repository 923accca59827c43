#!/usr/bin/env bash
# The reduced-budget sweeps of the archive, docs/results_paper_literal.md: every figure of
# the paper with its grids at 16k-48k frames per run, 1-3 seeds, the references on 8
# episodes (about 65 minutes with both cores), drawn into docs/results/archive/. The
# archived files came from two learners: Fig. 4b, 4c, 6a-c and 10 from the paper-literal
# flat learner (commit 5b93849), which PRESET=paper_literal trains again; Fig. 4a and 5
# from the structured defaults of commit bbe5d4f (no PRESET). At a later commit either
# call trains that commit's learner, so the numbers can differ from the archive's.
# The current results (docs/results.md) are scripts/run_results.sh's.
#   PRESET=paper_literal bash scripts/run_results_small.sh
set -euo pipefail

ROOT=${ROOT:-multirun/results_small}
RESULTS=${RESULTS:-docs/results/archive}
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
