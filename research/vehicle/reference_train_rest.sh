#!/usr/bin/env bash
# The reference grid's 100-300 km/h columns with the sourced yaw damper
# (configs/reproduce-reference-train-rest.yaml), in period slices: each slice is run (or resumed)
# into out/reference-train/rest-T<period>.h5 and, when complete, exported to
# docs/reproduction/reference-train/rest-T<period>/ (rq export --csv). With these and the
# 350/400 km/h slices the whole grid is the sourced train's
# (python -m research.vehicle.reference_train_compare docs/reproduction). Options as
# scripts/reproduce.sh: JOBS, PERIODS, MAX_TIME.
set -euo pipefail
cd "$(dirname "$0")/../.."
CONFIG=configs/reproduce-reference-train-rest.yaml PREFIX=rest- exec bash research/vehicle/reference_train.sh
