#!/usr/bin/env bash
# The benchmark run whose models are committed under baselines/trained/ (see baselines/trained/RESULTS.md):
# plain PPO, SAC and TD3 x 3 seeds (the TrackingTraining set-up of configs/{ppo,sac,td3}.yaml); residual SAC and PPO
# x 3 seeds on the published VUFSW (folders <algo>-residual-s<seed>) and on VUFSW-fit (<algo>-residual-fit-s<seed>),
# the robust residual PPO on VUFSW-fit, and residual TD3 x 3 seeds on both bases. The off-policy residuals on
# VUFSW-fit and the TD3 ones on VUFSW use 20-step returns and an action penalty (configs/sac_residual_fit_n20.yaml,
# configs/td3_residual_fit_n20.yaml; configs/td3_residual_n20.yaml, a smaller and more strongly penalised residual,
# on the published VUFSW). Two trainings at a time (2 CPU cores; torch uses one thread per training),
# in the order of baselines/benchmark_jobs.txt (the most informative first), each training's log in <out>/logs/.
# Usage: bash baselines/run_benchmark.sh [out_dir]      (default runs/benchmark)
#        JOBS=2 PY=.venv/bin/python ONLY="ppo-s1 sac-s0" bash baselines/run_benchmark.sh runs/benchmark
# Then: python -m baselines.report --collect runs/benchmark   (copies the small files to baselines/trained/)
set -euo pipefail
OUT=${1:-runs/benchmark}
PY=${PY:-.venv/bin/python}
JOBS=${JOBS:-2}
mkdir -p "$OUT/logs"
JOBLIST=$(grep -v -e '^#' -e '^[[:space:]]*$' "$(dirname "$0")/benchmark_jobs.txt")
run_one() {  # run_one <name> <args...>
  local name=$1; shift
  if [ -f "$OUT/$name/final_model.zip" ]; then echo "[$(date +%T)] skip (done): $name" >>"$OUT/logs/queue.log"; return 0; fi
  rm -rf "${OUT:?}/$name"
  echo "[$(date +%T)] start: $name: $PY -m baselines.train $* --name $name --out $OUT --no-progress" >>"$OUT/logs/queue.log"
  if /usr/bin/time -f "wall %e s" "$PY" -m baselines.train "$@" --name "$name" --out "$OUT" --no-progress \
      >"$OUT/logs/$name.log" 2>&1; then
    echo "[$(date +%T)] done:  $name ($(tail -1 "$OUT/logs/$name.log"))" >>"$OUT/logs/queue.log"
  else
    echo "[$(date +%T)] FAILED: $name (see $OUT/logs/$name.log)" >>"$OUT/logs/queue.log"
  fi
}
export -f run_one
export OUT PY
T0=$(date +%s)
if [ -n "${ONLY:-}" ]; then  # ONLY="ppo-s1 sac-s0": run just these (e.g. to redo some), in the list's order
  JOBLIST=$(echo "$JOBLIST" | awk -v only=" $ONLY " 'index(only, " " $1 " ")')
fi
echo "$JOBLIST" | xargs -P "$JOBS" -L 1 bash -c 'run_one "$@"' _
echo "[$(date +%T)] all done in $(( $(date +%s) - T0 )) s" | tee -a "$OUT/logs/queue.log"
