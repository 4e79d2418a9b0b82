# The rest of the reference study's grid, 100-300 km/h, with the reference train's yaw damper as
# a sourced Maxwell element (train preset crh2-liu2021-sditt-yaw), so that with
# configs/reproduce-reference-train.yaml (350 and 400 km/h) the whole grid is one train: the
# sourced damper moves the limits at 100-300 km/h too (docs/reproduction.md, "The reference
# train at every speed"), so the limit-trend claims of a grid mixing the two trains would measure
# the change of train.
#
# Size: 44 x 5 x 10 = 2200 cases, about 4 h on 2 cores (19-33 min a slice). Run in period slices by
#   bash research/vehicle/reference_train_rest.sh
# (resumable; each complete slice exported to docs/reproduction/reference-train/rest-T<period>/).
name: reference-train-rest

records:
  - source: fema-p695:farfield      # all 44 components

speeds_kmh: {from: 100, to: 300, step: 50}
periods_s: {from: 0.1, to: 1.9, step: 0.2}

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
