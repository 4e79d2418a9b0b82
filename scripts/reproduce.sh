#!/usr/bin/env bash
# `make reproduce`: the reference study (configs/reference.yaml: 44 far-field components ×
# 7 speeds × 10 periods, 8 halvings) in period slices, each exported to
# docs/reproduction/cases/T<period>/ when complete, then reduced into docs/reproduction/
# (docs/reproduction.md). Resumable: a killed or time-limited slice continues where it stopped
# (its results file is under out/reproduce/); a slice whose export is already in docs/ is
# skipped unless FRESH=1. Options (environment): JOBS (workers, default 2), PERIODS (the slices
# to run, default all ten in the order of PERIOD_ORDER), MAX_TIME (stop a slice after this long,
# e.g. 50m; rerun to continue), FRESH=1 (recompute every slice), SENSITIVITY (the sensitivity
# studies to run after the slices, default "window-arias realizations nearfield bumpstops"; "" for none;
# "small-magnitude" needs third-party records in records/small-magnitude/).
set -euo pipefail
cd "$(dirname "$0")/.."
RQ=.venv/bin/rq
PY=.venv/bin/python
OUT=out/reproduce
DOCS=docs/reproduction
JOBS=${JOBS:-2}
PERIODS=${PERIODS:-"0.3 0.9 1.5 0.1 1.9 0.5 1.3 0.7 1.1 1.7"}
mkdir -p "$OUT" "$DOCS/cases"

WHO=reproduce
# shellcheck source=scripts/run-export.sh
. scripts/run-export.sh

for T in $PERIODS; do
  name=T$(printf '%.1f' "$T")
  "$PY" -m research.reproduction slice configs/reference.yaml "$T" > "$OUT/$name.yaml"
  run_export "$name" "$OUT/$name.yaml" "$DOCS/cases/$name"
done
# the sensitivity studies (docs/reproduction.md, "Sensitivity runs"): name:config; each is
# exported to $DOCS/sensitivity/<name>/ when complete and compared with the slices by the
# reduction; SENSITIVITY="" skips them, SENSITIVITY="window-arias" runs only that one
SENSITIVITY=${SENSITIVITY-"window-arias realizations nearfield bumpstops"}
for name in $SENSITIVITY; do
  case $name in
    window-arias) cfg=configs/reproduce-window.yaml ;;
    realizations) cfg=configs/reproduce-realizations.yaml ;;
    nearfield) cfg=configs/reproduce-nearfield.yaml ;;
    small-magnitude) cfg=configs/reproduce-small-magnitude.yaml ;;
    bumpstops) cfg=configs/reproduce-bumpstops.yaml ;;
    *) echo "reproduce: unknown sensitivity study $name (window-arias, realizations, nearfield, bumpstops, small-magnitude)" >&2; exit 2 ;;
  esac
  if [ "$name" = small-magnitude ] && [ ! -d records/small-magnitude ]; then
    echo "reproduce: small-magnitude needs its records in records/small-magnitude/ (not shipped; $DOCS/sensitivity/small-magnitude-records.csv lists where each is); skipped" >&2
    continue
  fi
  run_export "$name" "$cfg" "$DOCS/sensitivity/$name"
done
"$PY" -m research.reproduction reduce "$DOCS"
echo "reproduce: done; reduced results in $DOCS/, figures in $DOCS/figures/" >&2
