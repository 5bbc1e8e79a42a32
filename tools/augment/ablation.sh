#!/usr/bin/env bash
# Trains one model per augmentation recipe on a validation corpus (see
# tools/validation_split/split.py) and scores each on its validation clips, clean and under the
# standard conditions of `lipsync eval --conditions standard`. Resumable: a model or a score
# file that exists is kept. Runs niced on one thread; logs and models go to OUT.
#
#   tools/augment/ablation.sh VALIDATION_CORPUS OUT NAME=FLAGS...
#   e.g. tools/augment/ablation.sh logs/grid_val logs/runs none= all="--augment all"
set -euo pipefail
corpus=$1 out=$2
shift 2
here=$(cd "$(dirname "$0")/../.." && pwd)
# LIPSYNC_BIN: a copy of the binary, so a rebuild does not change a queue midway.
bin=${LIPSYNC_BIN:-$here/target/release/lipsync}
mkdir -p "$out"
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}
for spec in "$@"; do
  name=${spec%%=*} flags=${spec#*=}
  model=$out/$name.lsm
  # Several queues may share OUT: a recipe another queue is working on is skipped (the lock
  # dies with its holder, so a killed run is simply redone next time).
  exec {lock}> "$out/$name.lock"
  if ! flock -n "$lock"; then
    echo "== $name: busy in another queue, skipped"
    continue
  fi
  if [[ ! -s $model ]]; then
    echo "== train $name: $flags"
    start=$(date +%s)
    # shellcheck disable=SC2086
    # The CPU time too (user and system seconds), the machine being shared.
    /usr/bin/time -o "$out/$name.cpu" -f "%U s user, %S s system, %e s wall" \
      nice -n 10 "$bin" train --corpus "$corpus" --out "$model.part" $flags 2> "$out/$name.train.log" | tail -1
    mv "$model.part" "$model"
    echo "$name: trained in $(( $(date +%s) - start )) s" | tee "$out/$name.time"
  fi
  if [[ ! -s $out/$name.conditions.json ]]; then
    echo "== eval $name"
    nice -n 10 "$bin" eval --corpus "$corpus" --model "$model" --low-latency --no-baselines \
      --conditions standard --conditions-out "$out/$name.conditions.json.part" \
      > "$out/$name.eval.txt" 2> "$out/$name.eval.log"
    mv "$out/$name.conditions.json.part" "$out/$name.conditions.json"
  fi
  exec {lock}>&-
done
python3 "$here/tools/augment/table.py" "$out"/*.conditions.json || true
