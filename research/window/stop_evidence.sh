#!/usr/bin/env bash
# The evidence for the safe-run stop's default (docs/performance.md, "The safe-run stop's
# speed-up"), resumable piece by piece:
# 1. the reference grid's T1 = 0.3 s slice searched case by case without and then with
#    search.safe_run_stop (python -m research.costmodel.runs, two shards on two cores):
#    limits, integration steps counted run by run, the alternated wall-clock ratio
#    -> docs/safe-run-stop/T0.3/runs.json;
# 2. the T1 = 1.9 s slice (the longest period) run with the rule by rq run and compared with
#    the committed slice (docs/reproduction/cases/T1.9/) -> docs/safe-run-stop/T1.9/with-stop.json.
# JOBS, MAX_TIME as scripts/reproduce.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
RQ=.venv/bin/rq
PY=.venv/bin/python
OUT=out/stop
JOBS=${JOBS:-2}
mkdir -p "$OUT" docs/safe-run-stop/T0.3 docs/safe-run-stop/T1.9
"$PY" -m research.reproduction slice configs/reference.yaml 0.3 |
  sed 's/^search:/search:\n  safe_run_stop: on/' > "$OUT/T0.3-stop.yaml"
"$PY" -m research.reproduction slice configs/reference.yaml 1.9 |
  sed 's/^search:/search:\n  safe_run_stop: on/' > "$OUT/T1.9-stop.yaml"
if [ ! -f docs/safe-run-stop/T0.3/runs.json ]; then
  pids=()
  for i in $(seq 0 $((JOBS - 1))); do
    if [ ! -f "$OUT/T0.3-runs-$i.json" ]; then
      "$PY" -m research.costmodel.runs "$OUT/T0.3-stop.yaml" "$OUT/T0.3-runs-$i.json" "$i/$JOBS" \
        > "$OUT/T0.3-runs-$i.out" 2>&1 &
      pids+=($!)
    fi
  done
  for p in "${pids[@]}"; do wait "$p"; done
  parts=()
  for i in $(seq 0 $((JOBS - 1))); do parts+=("$OUT/T0.3-runs-$i.json"); done
  "$PY" -m research.costmodel.runs merge docs/safe-run-stop/T0.3/runs.json "${parts[@]}"
fi
# shellcheck source=scripts/run-export.sh
. scripts/run-export.sh
run_export T1.9-stop "$OUT/T1.9-stop.yaml" docs/safe-run-stop/T1.9/with-stop-export
"$PY" -m research.window.stop_slice_compare docs/reproduction/cases/T1.9 \
  docs/safe-run-stop/T1.9/with-stop-export docs/safe-run-stop/T1.9/with-stop.json
