# The lower-speed check of configs/reproduce-reference-train.yaml: the same train at 250 and 300 km/h,
# T1 = 0.9 s (88 cases), against the committed grid's cases with the dashpot (how much the yaw damper
# moves the limits below the columns that are rerun).
name: reference-train-low

records:
  - source: fema-p695:farfield      # all 44 components

speeds_kmh: [250, 300]
periods_s: [0.9]

train:
  preset: crh2-liu2021-sditt-yaw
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
