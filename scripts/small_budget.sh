# The reduced-budget sweep helpers shared by run_results_small.sh and
# run_per_task_scales.sh. Source it after setting ROOT (where the sweeps go) and,
# optionally, EXTRA=(overrides for every training run and reference) and PRESET (a
# +preset= of every training run: paper_literal for the archive's flat learner).
PYTHON=${PYTHON:-python}
LAUNCH=(hydra/launcher=joblib hydra.launcher.n_jobs=${JOBS:-2})
# 32 envs x 50 slots = 1,600 frames and 16 updates of batch 256 per iteration.
COMMON=(train.num_envs=32 train.updates_per_iteration=16 train.eval_every=3
        train.eval_episodes=8 train.threads=1 algo.exploration.warmup_frames=3200
        replay.capacity=200000 ${PRESET:++preset=$PRESET} ${EXTRA[@]+"${EXTRA[@]}"})
REFS=(episodes=8 ${EXTRA[@]+"${EXTRA[@]}"})  # exact: every slot's optimum and bound solved to optimality

train() {  # train NAME FRAMES [overrides...]
  local name=$1 frames=$2; shift 2
  "$PYTHON" -m itdt_rl.train -m "+experiment=$name" "${LAUNCH[@]}" "${COMMON[@]}" \
    "hydra.sweep.dir=$ROOT/$name" "train.total_frames=$frames" "$@"
}
refs() {  # refs NAME [overrides...]
  local name=$1; shift
  "$PYTHON" -m itdt_rl.evaluate -m "+experiment=${name}_references" "${LAUNCH[@]}" \
    "${REFS[@]}" "hydra.sweep.dir=$ROOT/${name}_references" "$@"
}
