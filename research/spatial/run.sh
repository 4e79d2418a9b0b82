#!/usr/bin/env bash
# The spatially varying input study (docs/spatial.md): configs/spatial-uniform.yaml and its five
# variants (wave passage against the train at 500 m/s; with the train at 500, 250 and 1000 m/s;
# 500 m/s with Harichandran–Vanmarcke's coherency), each run (or resumed) into
# out/spatial/<name>.h5 and, when
# complete, exported to docs/spatial/<name>/ (rq export --csv); then the comparison
# (research/spatial/compare.py). JOBS, MAX_TIME as scripts/reproduce.sh; NAMES picks inputs.
set -euo pipefail
cd "$(dirname "$0")/../.."
RQ=.venv/bin/rq
PY=.venv/bin/python
OUT=out/spatial
DOCS=docs/spatial
JOBS=${JOBS:-2}
mkdir -p "$OUT" "$DOCS"
for name in ${NAMES:-uniform v500-against v500 v250 v1000 v500-hv}; do
  cfg=configs/spatial-$name.yaml
  if [ -f "$DOCS/$name/cases.csv" ]; then echo "$name: already exported" >&2; continue; fi
  rc=0
  "$RQ" run "$cfg" -o "$OUT/$name.h5" -j "$JOBS" -q --log "$OUT/$name.log" \
    ${MAX_TIME:+--max-time "$MAX_TIME"} || rc=$?
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 1 ]; then exit "$rc"; fi
  pending=$("$RQ" status "$OUT/$name.h5" --json | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["cases_pending"])')
  if [ "$pending" != "0" ]; then echo "$name: $pending cases pending; run again" >&2; exit 0; fi
  mkdir -p "$DOCS/$name"
  "$RQ" export "$OUT/$name.h5" --csv "$DOCS/$name" --force
done
if [ -f research/spatial/compare.py ]; then "$PY" -m research.spatial.compare; fi
