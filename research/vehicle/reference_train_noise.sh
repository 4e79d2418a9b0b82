#!/usr/bin/env bash
# The K = 3 subset's 350 km/h column with the reference train's sourced yaw damper
# (configs/reproduce-reference-train-noise.yaml), run (or resumed) into
# out/reference-train/noise-350.h5 and, when complete, exported to
# docs/reproduction/reference-train/noise-350/. JOBS, MAX_TIME as scripts/reproduce.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
RQ=.venv/bin/rq
PY=.venv/bin/python
OUT=out/reference-train
DEST=docs/reproduction/reference-train/noise-350
JOBS=${JOBS:-2}
mkdir -p "$OUT"
# shellcheck source=scripts/run-export.sh
. scripts/run-export.sh
run_export noise-350 configs/reproduce-reference-train-noise.yaml "$DEST"
