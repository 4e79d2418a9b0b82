#!/usr/bin/env bash
# The criterion-window evidence of docs/config.md: three studies that differ only in the window,
# then the reduction to docs/window-study/ (CSV + JSON). Resumable: rerun to continue.
# About 25 min on the 2-core development machine (docs/performance.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
RQ=${RQ:-.venv/bin/rq}
mkdir -p out/window-study
for w in a595 a298 whole; do
  "$RQ" run "research/window/window-$w.yaml" -o "out/window-study/window-$w.h5" -j 2 \
    --log "out/window-study/window-$w.log" --quiet
done
.venv/bin/python -m research.window.reduce out/window-study docs/window-study
