# Copy into the folder of `python -m research.harmonic.threshold records DIR` (its AT2 files), then
# rq run DIR/rerun-harmonic.yaml -o OUT.h5 -j 2; rq export OUT.h5 --csv EXPORT; python -m research.diverged.splice (research/diverged/splice.py)
# harmonic.yaml (research/harmonic/threshold.py records) restricted to the (record, speed, period) of its 11 failed-by-divergence cases (+ SINE_00p2Hz 250 km/h 1.5 s, done, as a check); otherwise identical
name: harmonic-threshold
records:
  - source: peer:.
    ids: [SINE_00p1Hz, SINE_00p2Hz]
speeds_kmh: [150, 250]
periods_s: [0.1, 0.9, 1.5]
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
