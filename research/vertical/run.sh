#!/usr/bin/env bash
# The vertical-component study (docs/vertical.md): configs/vertical.yaml (ground.vertical:
# record), its twin configs/vertical-none.yaml, the control configs/vertical-control.yaml (the
# vertical scaled by 0.01) and configs/vertical-stiff-fastening.yaml, each run (or resumed) into out/vertical/ and, when complete,
# exported to docs/vertical/<name>/ (rq export --csv); then the comparisons
# (research/vertical/compare.py -> docs/vertical/comparison*.json and the figures). JOBS,
# MAX_TIME as scripts/reproduce.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
RQ=.venv/bin/rq
PY=.venv/bin/python
OUT=out/vertical
DOCS=docs/vertical
JOBS=${JOBS:-2}
mkdir -p "$OUT" "$DOCS"
# shellcheck source=scripts/run-export.sh
. scripts/run-export.sh
for name in none record control stiff-fastening; do
  cfg=configs/vertical.yaml
  [ "$name" = none ] && cfg=configs/vertical-none.yaml
  [ "$name" = control ] && cfg=configs/vertical-control.yaml
  [ "$name" = stiff-fastening ] && cfg=configs/vertical-stiff-fastening.yaml
  run_export "$name" "$cfg" "$DOCS/$name"
done
"$PY" -m research.vertical.compare record
"$PY" -m research.vertical.compare control
"$PY" -m research.vertical.compare stiff-fastening
