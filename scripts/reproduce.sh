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

# run_export NAME STUDY.yaml DEST: run (or resume) the study into $OUT/NAME.h5; when it is
# complete, export it to DEST (rq export --csv); when a MAX_TIME stop left cases pending, stop
# here (exit 0: run make reproduce again to continue)
run_export() {
  local name=$1 cfg=$2 dest=$3 fresh=() pending rc=0
  if [ -n "${FRESH:-}" ] && [ -f "$OUT/$name.h5" ]; then fresh=(--fresh); fi
  # exit 1 means a case failed: it is recorded in the results file (state failed, its reason)
  # and exported as such, so the study goes on; anything else (bad input, locked) stops here
  "$RQ" run "$cfg" -o "$OUT/$name.h5" -j "$JOBS" -q --log "$OUT/$name.log" \
    ${MAX_TIME:+--max-time "$MAX_TIME"} "${fresh[@]}" || rc=$?
  if [ "$rc" -eq 1 ]; then
    echo "reproduce: $name has failed cases (recorded; rq status $OUT/$name.h5 lists them)" >&2
  elif [ "$rc" -ne 0 ]; then
    exit "$rc"
  fi
  pending=$("$RQ" status "$OUT/$name.h5" --json | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["cases_pending"])')
  if [ "$pending" != "0" ]; then
    echo "reproduce: $name stopped with $pending cases pending; run make reproduce again" >&2
    exit 0
  fi
  mkdir -p "$(dirname "$dest")"
  "$RQ" export "$OUT/$name.h5" --csv "$dest" --force
}

for T in $PERIODS; do
  name=T$(printf '%.1f' "$T")
  if [ -z "${FRESH:-}" ] && [ -f "$DOCS/cases/$name/cases.csv" ]; then
    echo "reproduce: $name already exported ($DOCS/cases/$name); FRESH=1 recomputes it" >&2
    continue
  fi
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
  if [ -z "${FRESH:-}" ] && [ -f "$DOCS/sensitivity/$name/cases.csv" ]; then
    echo "reproduce: $name already exported ($DOCS/sensitivity/$name); FRESH=1 recomputes it" >&2
    continue
  fi
  run_export "$name" "$cfg" "$DOCS/sensitivity/$name"
done
"$PY" -m research.reproduction reduce "$DOCS"
echo "reproduce: done; reduced results in $DOCS/, figures in $DOCS/figures/" >&2
