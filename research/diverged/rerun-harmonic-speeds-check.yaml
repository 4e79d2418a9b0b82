# Copy beside rerun-harmonic-speeds.yaml; run and export it the same way: the committed done cases it reruns must come out the same
# check: harmonic-speeds.yaml restricted to two committed done cases
name: harmonic-threshold-speeds
records:
  - source: peer:.
    ids: [SINE_00p1Hz, SINE_00p2Hz]
speeds_kmh: [300]
periods_s: [1.5]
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
