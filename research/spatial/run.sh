#!/usr/bin/env bash
# The spatially varying input study (docs/spatial.md): configs/spatial-uniform.yaml and its five
# variants (wave passage against the train at 500 m/s; with the train at 500, 250 and 1000 m/s;
# 500 m/s with Harichandran–Vanmarcke's coherency), each run (or resumed) into
# out/spatial/<name>.h5 and, when complete, exported to docs/spatial/<name>/ (rq export --csv);
# then the whole-record check (configs/spatial-whole-{uniform,against}.yaml, exported to
# docs/spatial/whole-record/) and the comparison (research/spatial/compare.py). JOBS, MAX_TIME,
# FRESH as scripts/reproduce.sh; NAMES picks inputs.
set -euo pipefail
cd "$(dirname "$0")/../.."
RQ=.venv/bin/rq
PY=.venv/bin/python
OUT=out/spatial
DOCS=docs/spatial
JOBS=${JOBS:-2}
mkdir -p "$OUT" "$DOCS"
# shellcheck source=scripts/run-export.sh
. scripts/run-export.sh
for name in ${NAMES:-uniform v500-against v500 v250 v1000 v500-hv}; do
  run_export "$name" "configs/spatial-$name.yaml" "$DOCS/$name"
done
for name in against uniform; do
  run_export "whole-$name" "configs/spatial-whole-$name.yaml" "$DOCS/whole-record/$name"
done
"$PY" -m research.spatial.compare
