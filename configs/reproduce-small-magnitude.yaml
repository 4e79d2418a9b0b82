# Sensitivity study of the reproduction (docs/reproduction.md, "Sensitivity runs"): the reference
# method (configs/reference.yaml) on records of SMALLER earthquakes, the half of the paper's
# cloud chart (M 5.0–6.5) that the bundled FEMA P695 sets lack: 52 real PEER horizontal
# components of 17 events, M 5.19–6.5, from public repositories (NHERI-SimCenter/EE-UQ,
# OpenSees/OpenSees), listed with repository, commit and path in the catalogue below.
# The records are not shipped (they are third-party files): put them in records/small-magnitude/
# under the names of the catalogue's `id` column (+ .AT2) to run it. 52 × 3 speeds × 3 periods
# = 468 cases, about 30 min at -j 2 (records of 10–100 s, mean 33 s).
#   rq run configs/reproduce-small-magnitude.yaml -o out/reproduce/small-magnitude.h5 -j 2
name: reproduce-small-magnitude

records:
  - source: peer:../records/small-magnitude
    catalogue: ../docs/reproduction/sensitivity/small-magnitude-records.csv

speeds_kmh: [150, 250, 350]
periods_s: [0.3, 0.9, 1.5]

train:
  cars: 8

criterion:
  derailment_coefficient: 0.8

search:
  method: bisection
  steps: 8
  pga_max_g: 1.0
  on_safe_at_bound: censor
  check_zero: false

execution:
  workers: 2
