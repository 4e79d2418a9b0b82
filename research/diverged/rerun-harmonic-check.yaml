# Copy beside rerun-harmonic.yaml; run and export it the same way: the committed done cases it reruns must come out the same
# check: harmonic.yaml restricted to two committed done cases
name: harmonic-threshold
records:
  - source: peer:.
    ids: [SINE_00p1Hz, SINE_01p0Hz]
speeds_kmh: [350]
periods_s: [0.9]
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
