#!/usr/bin/env bash
# The reference grid's 100-300 km/h columns with the sourced yaw damper
# (configs/reproduce-reference-train-rest.yaml), in period slices: each slice is run (or resumed)
# into out/reference-train/rest-T<period>.h5 and, when complete, exported to
# docs/reproduction/reference-train/rest-T<period>/ (rq export --csv). With these and the
# 350/400 km/h slices the whole grid is the sourced train's
# (python -m research.vehicle.reference_train_compare docs/reproduction). Options as
# scripts/reproduce.sh: JOBS, PERIODS, MAX_TIME.
set -euo pipefail
cd "$(dirname "$0")/../.."
RQ=.venv/bin/rq
PY=.venv/bin/python
OUT=out/reference-train
DOCS=docs/reproduction/reference-train
JOBS=${JOBS:-2}
PERIODS=${PERIODS:-"0.3 0.9 1.5 0.1 1.9 0.5 1.3 0.7 1.1 1.7"}
mkdir -p "$OUT" "$DOCS"
# shellcheck source=scripts/run-export.sh
. scripts/run-export.sh
for T in $PERIODS; do
  name=rest-T$(printf '%.1f' "$T")
  "$PY" -m research.reproduction slice configs/reproduce-reference-train-rest.yaml "$T" > "$OUT/$name.yaml"
  run_export "$name" "$OUT/$name.yaml" "$DOCS/$name"
done
