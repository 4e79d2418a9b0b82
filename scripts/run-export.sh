# shellcheck shell=bash
# Sourced by the study scripts (scripts/reproduce.sh, research/*/run.sh, research/vehicle/*.sh).
#
# run_export NAME STUDY.yaml DEST: unless DEST/cases.csv is there already (FRESH=1 recomputes),
# run (or resume) the study into $OUT/NAME.h5 and, when it is complete, export it to DEST
# (rq export --csv). Exit 1 of rq run means a case failed: it is recorded in the results file
# (state failed, its reason) and exported as such, so the study goes on; any other failure (bad
# input, a locked file) stops the script. When a MAX_TIME stop left cases pending the script
# stops (exit 0: run it again to continue). Needs RQ, PY, OUT and JOBS; honours MAX_TIME, FRESH
# and WHO (the prefix of its messages).
run_export() {
  local name=$1 cfg=$2 dest=$3 fresh=() pending rc=0 who=${WHO:-$(basename "$0")}
  if [ -z "${FRESH:-}" ] && [ -f "$dest/cases.csv" ]; then
    echo "$who: $name already exported ($dest); FRESH=1 recomputes it" >&2
    return 0
  fi
  if [ -n "${FRESH:-}" ] && [ -f "$OUT/$name.h5" ]; then fresh=(--fresh); fi
  "$RQ" run "$cfg" -o "$OUT/$name.h5" -j "$JOBS" -q --log "$OUT/$name.log" \
    ${MAX_TIME:+--max-time "$MAX_TIME"} "${fresh[@]}" || rc=$?
  if [ "$rc" -eq 1 ]; then
    echo "$who: $name has failed cases (recorded; rq status $OUT/$name.h5 lists them)" >&2
  elif [ "$rc" -ne 0 ]; then
    exit "$rc"
  fi
  pending=$("$RQ" status "$OUT/$name.h5" --json | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["cases_pending"])')
  if [ "$pending" != "0" ]; then
    echo "$who: $name stopped with $pending cases pending; run again to continue" >&2
    exit 0
  fi
  mkdir -p "$dest"
  "$RQ" export "$OUT/$name.h5" --csv "$dest" --force
}
