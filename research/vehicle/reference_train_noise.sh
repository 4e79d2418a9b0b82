#!/usr/bin/env bash
# The K = 3 subset with the reference train's sourced yaw damper: its 350 km/h column
# (configs/reproduce-reference-train-noise.yaml) run (or resumed) into
# out/reference-train/noise-350.h5 and, when complete, exported to
# docs/reproduction/reference-train/noise-350/; with the argument `low`, its 150 and 250 km/h
# columns (configs/reproduce-reference-train-noise-low.yaml) into noise-low.h5 and noise-low/.
# JOBS, MAX_TIME as scripts/reproduce.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
RQ=.venv/bin/rq
PY=.venv/bin/python
OUT=out/reference-train
JOBS=${JOBS:-2}
case "${1:-}" in
  "") name=noise-350 cfg=configs/reproduce-reference-train-noise.yaml ;;
  low) name=noise-low cfg=configs/reproduce-reference-train-noise-low.yaml ;;
  *) echo "usage: $0 [low]" >&2; exit 2 ;;
esac
mkdir -p "$OUT"
# shellcheck source=scripts/run-export.sh
. scripts/run-export.sh
run_export "$name" "$cfg" "docs/reproduction/reference-train/$name"
