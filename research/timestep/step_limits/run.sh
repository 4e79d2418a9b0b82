#!/usr/bin/env bash
# The limit-level time-step study of docs/performance.md: six studies of the same 44 cases that
# differ only in the solver's step (and one in its force tolerance), then the reduction to
# docs/step-limits/ (CSV + JSON). Resumable: rerun to continue. Results go to out/step-limits/.
set -euo pipefail
cd "$(dirname "$0")/../../.."
RQ=${RQ:-.venv/bin/rq}
mkdir -p out/step-limits
for s in ref default tight fine 714 1e-3; do
  "$RQ" run "research/timestep/step_limits/step-$s.yaml" -o "out/step-limits/step-$s.h5" -j 2 \
    --log "out/step-limits/step-$s.log" --quiet || [ $? -eq 1 ]   # 1: a failed case, recorded
done
.venv/bin/python -m research.timestep.step_limits.reduce out/step-limits docs/step-limits
