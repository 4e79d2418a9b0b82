#!/usr/bin/env bash
# The reference grid's 350 and 400 km/h columns with the sourced yaw damper
# (configs/reproduce-reference-train.yaml), in period slices: each slice is run (or resumed)
# into out/reference-train/T<period>.h5 and, when complete, exported to
# docs/reproduction/reference-train/T<period>/ (rq export --csv); after the first slice, the
# lower-speed check (configs/reproduce-reference-train-low.yaml, T1 = 0.9 s at 250 and 300 km/h,
# exported to docs/reproduction/reference-train/low-T0.9/). Options as scripts/reproduce.sh:
# JOBS, PERIODS, MAX_TIME; CONFIG and PREFIX run another grid of the same train the same way
# (research/vehicle/reference_train_rest.sh: the 100-300 km/h columns, without the low check).
set -euo pipefail
cd "$(dirname "$0")/../.."
RQ=.venv/bin/rq
PY=.venv/bin/python
OUT=out/reference-train
DOCS=docs/reproduction/reference-train
JOBS=${JOBS:-2}
PERIODS=${PERIODS:-"0.3 0.9 1.5 0.1 1.9 0.5 1.3 0.7 1.1 1.7"}
CONFIG=${CONFIG:-configs/reproduce-reference-train.yaml}
PREFIX=${PREFIX:-}
mkdir -p "$OUT" "$DOCS"
# shellcheck source=scripts/run-export.sh
. scripts/run-export.sh
first=1
for T in $PERIODS; do
  name=${PREFIX}T$(printf '%.1f' "$T")
  "$PY" -m research.reproduction slice "$CONFIG" "$T" > "$OUT/$name.yaml"
  run_export "$name" "$OUT/$name.yaml" "$DOCS/$name"
  if [ -n "$first" ] && [ -z "$PREFIX" ]; then
    run_export low configs/reproduce-reference-train-low.yaml "$DOCS/low-T0.9"
    first=
  fi
done
