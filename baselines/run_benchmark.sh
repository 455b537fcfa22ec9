#!/usr/bin/env bash
# The benchmark run whose models are committed under baselines/trained/ (see baselines/trained/RESULTS.md).
# Two queues run side by side (2 CPU cores; torch uses one thread per training), each training in sequence.
# Usage: bash baselines/run_benchmark.sh [out_dir]   (default runs/benchmark; logs in <out_dir>/logs/)
set -euo pipefail
OUT=${1:-runs/benchmark}
PY=${PY:-.venv/bin/python}
STEPS=${STEPS:-25000}
mkdir -p "$OUT/logs"
train() {  # train <log name> <args...>
  local log="$OUT/logs/$1.log"; shift
  echo "[$(date +%T)] start: $PY -m baselines.train $* --out $OUT --no-progress" | tee -a "$OUT/logs/queue.log"
  /usr/bin/time -f "wall %e s" "$PY" -m baselines.train "$@" --out "$OUT" --no-progress >"$log" 2>&1
  echo "[$(date +%T)] done:  $* ($(tail -1 "$log"))" | tee -a "$OUT/logs/queue.log"
}
(
  for s in 0 1 2; do train "sac-residual-s$s" --algo sac --residual vufsw --timesteps "$STEPS" --seed "$s"; done
  train ppo-s0 --algo ppo --timesteps 200000 --seed 0
) &
(
  for s in 0 1 2; do train "td3-residual-s$s" --algo td3 --residual vufsw --timesteps "$STEPS" --seed "$s"; done
  train sac-s0 --algo sac --timesteps "$STEPS" --seed 0
  train td3-s0 --algo td3 --timesteps "$STEPS" --seed 0
) &
wait
echo "[$(date +%T)] all done" | tee -a "$OUT/logs/queue.log"
