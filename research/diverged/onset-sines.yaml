# Copy into the folder of `python -m research.harmonic.threshold records DIR` (its AT2 files), then
# python -m research.diverged.onset DIR/onset-sines.yaml --ladder 0.05,0.1,0.2,0.3,0.5,0.7,1
name: onset-sines
records:
  - source: peer:.
    ids: [SINE_00p1Hz, SINE_00p2Hz, SINE_00p3Hz]
speeds_kmh: [150, 250]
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
