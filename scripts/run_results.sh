#!/usr/bin/env bash
# Every run behind docs/results.md, one function per figure, then the page itself:
#   bash scripts/run_results.sh                 # everything, in the order of the page's priorities
#   bash scripts/run_results.sh fig4a page      # the headline's runs, then the page's tables
#   AT=23fa7f8 bash scripts/run_results.sh fig4a   # with the learner of one commit (the campaign's)
# Each training run of Fig. 4a and 4b is scripts/results_runs.py at the release budget
# (800k frames, the README defaults otherwise, one core, two runs at once: JOBS); each run
# of a scale figure (4c, 6a-c) starts from Fig. 4a's policy of its algorithm and seed and
# trains WARM_FRAMES more at its grid point (SCALES_FROM=scratch: 800k from scratch
# instead), with the learner of AT_SCALES; every run is scored on the 16 seeded
# episodes; each (figure, algorithm, seed, point) writes one record under
# docs/results/<figure>/runs/ and each reference one under docs/results/<figure>/references/.
# A record that exists is skipped, so an interrupted call loses only the runs in flight and
# the next call runs what is missing. An 800k-frame run of SU-HATD3 took 55-90 minutes on
# the 2-core machine of most of the page's records and 13-15 on a faster one (two runs at
# once; the soft actor-critic pair about twice that); a 96k-frame warm start 2-8: each
# record holds its own wall clock, and the page states each figure's cost. Run from
# anywhere; the paths are the repository's.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python}
JOBS=${JOBS:-2}
SEEDS=${SEEDS:-0 1 2}                   # the seeds of every figure but the headline's 5
AT=${AT:-}                              # the learner's commit (results_runs.py --at); empty: this tree
RUNS=("$PYTHON" scripts/results_runs.py ${AT:+--at "$AT"})
# Fig. 4b's learner: the structured defaults at the commit of its records (the same networks
# and rates as 23fa7f8's, delivering the best policy on the validation episodes);
# AT_4B= : this tree.
AT_4B=${AT_4B-2666254}
RUNS_4B=("$PYTHON" scripts/results_runs.py ${AT_4B:+--at "$AT_4B"})
# The scale figures' learner (it has train.init_from) and how their runs start.
AT_SCALES=${AT_SCALES-fd006ed}         # the scale campaign's learner; AT_SCALES= : this tree
SCALES_FROM=${SCALES_FROM:-fig4a}       # fig4a: warm-started from Fig. 4a's policies; scratch
WARM_FRAMES=${WARM_FRAMES:-96000}       # frames a warm-started run trains at its point
SCALE_RUNS=("$PYTHON" scripts/results_runs.py ${AT_SCALES:+--at "$AT_SCALES"})
case $SCALES_FROM in
  fig4a)   WARM=(--warm-from fig4a --frames "$WARM_FRAMES"); WARM_PER_TASK=(--warm-tag _per_task) ;;
  scratch) WARM=(); WARM_PER_TASK=(); SCALE_RUNS=("${RUNS[@]}") ;;
  *) echo "SCALES_FROM must be fig4a or scratch, got '$SCALES_FROM'" >&2; exit 2 ;;
esac
REFS=(random greedy optimum)            # per grid point; optimum is the costly one
GRID_6A=(3 5 7 10)
GRID_6B=(20 40 60 80)
GRID_6C=(250 500 1000 2000)

# The simultaneous algorithm with the higher mean utility in Fig. 4a (MATD3 until it has run).
best_simultaneous() {
  "$PYTHON" - <<'EOF'
import json, pathlib
p = pathlib.Path("docs/results/fig4a/summary.json")
algos = json.loads(p.read_text())["algos"] if p.is_file() else {}
means = {a: algos[a]["utility"]["mean"] for a in ("matd3", "maddpg") if a in algos}
print(max(means, key=means.get) if means else "matd3")
EOF
}

# zero_shot FIGURE "TAG OVERRIDE..." ...: Fig. 4a's SU-HATD3 and best-simultaneous policies
# (the seeds whose policy files exist) scored without training at each grid point given (a
# tag and its overrides, one word each), with this tree's evaluate: seconds per policy, one
# process per algorithm and figure, as starting one costs more.
zero_shot() {
  local figure=$1; shift
  local algo s seeds point words points=()
  for point in "$@"; do
    read -ra words <<< "$point"  # split into words, no globbing of [250,250]
    points+=(--point "${words[@]}")
  done
  for algo in su_hatd3 "$(best_simultaneous)"; do
    seeds=()
    for s in 0 1 2 3 4; do
      [ -f "docs/results/fig4a/runs/${algo}_seed$s.policy.pt" ] && seeds+=("$s")
    done
    [ ${#seeds[@]} -gt 0 ] || continue
    "$PYTHON" scripts/results_runs.py "$figure" --zero-shot --algos "$algo" --seeds "${seeds[@]}" \
      "${points[@]}"
  done
}
# zero_shots: zero_shot at every grid point of the scale figures (no training).
zero_shots() {
  local n r f points
  points=(); for n in "${GRID_6A[@]}"; do [ "$n" = 5 ] || points+=("_N$n env.num_uavs=$n"); done
  zero_shot fig6a "${points[@]}"
  points=(); for r in "${GRID_6B[@]}"; do [ "$r" = 40 ] || points+=("_R$r env.num_sensors=$r"); done
  zero_shot fig6b "${points[@]}"
  points=(); for f in "${GRID_6C[@]}"; do points+=("_f$f env.uav_frequency=[$f,$f]"); done
  zero_shot fig6c "${points[@]}"
  points=(); for n in 5 10; do for r in 20 50; do
    points+=("_N${n}_R${r} env.num_uavs=$n env.num_sensors=$r")
  done; done
  zero_shot fig4c "${points[@]}"
}

# point FIGURE TAG OVERRIDES...: SU-HATD3 and the best simultaneous algorithm at one grid
# point under the default makespan; SU-HATD3 and the references under both readings of eq. 12
# (a per_task run starts from Fig. 4a's per_task policy: fig4a_per_task first);
# Fig. 4a's policies zero-shot beside them.
point() {
  local figure=$1 tag=$2; shift 2
  "${RUNS[@]}" "$figure" --references "${REFS[@]}" --tag "$tag" -- "$@"
  "${RUNS[@]}" "$figure" --references "${REFS[@]}" --tag "${tag}_per_task" -- "$@" env.delay=per_task
  zero_shot "$figure" "$tag $*"
  "${SCALE_RUNS[@]}" "$figure" "${WARM[@]}" --algos su_hatd3 "$(best_simultaneous)" \
    --seeds $SEEDS --jobs "$JOBS" --tag "$tag" -- "$@"
  "${SCALE_RUNS[@]}" "$figure" "${WARM[@]}" "${WARM_PER_TASK[@]}" --algos su_hatd3 \
    --seeds $SEEDS --jobs "$JOBS" --tag "${tag}_per_task" -- "$@" env.delay=per_task
}

fig4a() {      # Fig. 4a and 5: the four algorithms, 5 seeds each (20 runs of 800k)
  "${RUNS[@]}" fig4a --references "${REFS[@]}"
  "${RUNS[@]}" fig4a --algos su_hatd3 haddpg matd3 maddpg --seeds 0 1 2 3 4 --jobs "$JOBS"
}
fig4a_sac() {  # Fig. 4a's soft actor-critic pair, 3 seeds each (6 runs of 800k)
  "${RUNS[@]}" fig4a --algos hasac masac --seeds $SEEDS --jobs "$JOBS"
}
fig5() { :; }  # Fig. 5 is drawn from Fig. 4a's records
fig4b() {      # Fig. 4b: the paper's one learning rate for every network (9 runs of 800k)
  for lr in 0.05 0.005 0.0005; do
    "${RUNS_4B[@]}" fig4b --algos su_hatd3 --seeds $SEEDS --jobs "$JOBS" --tag "_lr$lr" -- \
      "algo.updater.actor_lr=$lr" "algo.updater.sensor_actor_lr=$lr" "algo.updater.critic_lr=$lr"
  done
}
fig4c() {      # Fig. 4c: N in {5, 10} x R in {20, 50} (4 points x 9 warm starts)
  for n in 5 10; do for r in 20 50; do
    point fig4c "_N${n}_R${r}" "env.num_uavs=$n" "env.num_sensors=$r"
  done; done
}
fig6a() {      # Fig. 6a: N at R=40; N=5 is Fig. 4a's point (3 points x 9 warm starts)
  for n in "${GRID_6A[@]}"; do [ "$n" = 5 ] || point fig6a "_N$n" "env.num_uavs=$n"; done
}
fig6b() {      # Fig. 6b: R at N=5; R=40 is Fig. 4a's point (3 points x 9 warm starts)
  for r in "${GRID_6B[@]}"; do [ "$r" = 40 ] || point fig6b "_R$r" "env.num_sensors=$r"; done
}
fig6c() {      # Fig. 6c: every UAV at one frequency f (4 points x 9 warm starts)
  for f in "${GRID_6C[@]}"; do point fig6c "_f$f" "env.uav_frequency=[$f,$f]"; done
}
scale_baselines() {  # the paper's other baselines (HADDPG, MADDPG) warm-started under the makespan
  # at Fig. 6a's and 6b's points and Fig. 6c's f=2000, where the paper ranks all four
  # (7 points x 2 algorithms x 3 seeds = 42 warm starts; the references come with fig6a-c)
  local n r
  for n in "${GRID_6A[@]}"; do [ "$n" = 5 ] || "${SCALE_RUNS[@]}" fig6a "${WARM[@]}" \
    --algos haddpg maddpg --seeds $SEEDS --jobs "$JOBS" --tag "_N$n" -- "env.num_uavs=$n"; done
  for r in "${GRID_6B[@]}"; do [ "$r" = 40 ] || "${SCALE_RUNS[@]}" fig6b "${WARM[@]}" \
    --algos haddpg maddpg --seeds $SEEDS --jobs "$JOBS" --tag "_R$r" -- "env.num_sensors=$r"; done
  "${SCALE_RUNS[@]}" fig6c "${WARM[@]}" --algos haddpg maddpg --seeds $SEEDS --jobs "$JOBS" \
    --tag _f2000 -- "env.uav_frequency=[2000,2000]"
}
fig4a_per_task() {  # N=5, R=40 under per_task: Fig. 6a/6b's point, the per_task warm starts' source (3 runs of 800k)
  "${RUNS[@]}" fig4a --references "${REFS[@]}" --tag _per_task -- env.delay=per_task
  "${RUNS[@]}" fig4a --algos su_hatd3 --seeds $SEEDS --jobs "$JOBS" --tag _per_task -- \
    env.delay=per_task
}
fig10() {      # Fig. 10: the trained default policy beside greedy and the optimum (~5 core-minutes)
  "$PYTHON" scripts/fig10_trajectories.py docs/results/fig4a/runs/su_hatd3_seed0.policy.pt
}
page() {       # the figures, the page's tables and the per-figure summaries, from the records
  "$PYTHON" scripts/results_figures.py
  "$PYTHON" scripts/results_page.py
}

# the issue's order: the headline (with its soft actor-critic pair), the scale figures (whose
# runs start from the headline's policies, makespan and per_task), Fig. 4b, Fig. 10
ALL=(fig4a fig4a_sac zero_shots fig4a_per_task fig6a fig6b fig6c fig4c scale_baselines fig4b
     fig10 page)
names=("$@")
[ ${#names[@]} -gt 0 ] || names=("${ALL[@]}")
for name in "${names[@]}"; do
  declare -F "$name" >/dev/null || { echo "unknown figure '$name' (known: ${ALL[*]})" >&2; exit 2; }
done
for name in "${names[@]}"; do
  echo "== $name" >&2
  "$name"
done
