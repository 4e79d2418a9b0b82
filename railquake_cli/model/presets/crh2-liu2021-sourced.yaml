# crh2-liu2021 with the two unsourced parameters that decide its hunting replaced by the nearest
# published values found (docs/model-vehicle.md, Presets and sources): the anti-yaw damper of a
# Chinese high-speed car and the equivalent conicity of the CRH2's LMA wheel on CHN60 rail.
preset: crh2-liu2021-sourced
base: crh2-liu2021
description: CRH2 EMU, Table 3 of Liu et al. (2021) with a published anti-yaw damper (a Maxwell element, 10 MN/m in series with 3.0e5 N·s/m and a 3 kN blow-off) and conicity 0.04 (LMA on CHN60)
vehicle: >-
  CRH2 electric multiple unit as crh2-liu2021, anti-yaw damper and conicity from the literature;
  the damper as published, with its 10 MN/m series stiffness and its 3 kN blow-off
running_range_kmh: 350
running_range_evidence: >-
  Linearly stable to 800 km/h (eigenvalues with the yaw damper's Maxwell state, its law linearised
  at its first slope, gravity stiffness on). The blow-off matters more: on the quiet, irregular
  bridge (one car, 60 s, T1 = 0.3 s, seeds 2021, 1, 2) it runs clean to 380 km/h with every seed
  and hunts at 400 km/h with seed 2021 and at 420 km/h with seeds 1 and 2 (flange-to-flange limit cycles
  at 2.5-2.6 Hz: the saturated damper no longer holds the bogies' yaw):
  docs/vehicle/running-range.json. The range is the highest clean speed rounded down to 50 km/h,
  350 km/h. Read as a linear dashpot of its first slope, the same damper hunts from 300 km/h
  (linear critical speed 317 km/h).
references:
  - >-
    Zhang X, Chi M, et al. (2025). Fast recursive algorithm for reverse design of high speed wheel
    profiles. Journal of Mechanical Engineering 61(24):180-189, doi:10.3901/JME.2025.24.180
    (LMA04N on 60N rail, designed to reproduce LMA on 60 rail: nominal equivalent conicity 0.04)
  - >-
    Lin FT, Wang YM, Dong XQ, Wen B, Wu N (2014). A study on the feasibility of adopting identical
    wheel profiles for the electric multiple unit. Proc. 2nd Int. Conf. on Railway Technology,
    Civil-Comp Press, paper 272, doi:10.4203/ccp.104.272 (CRH2 runs the LMA profile on CHN60 rail)
train:
  c_yaw_Nspm: {value: 0.0, unit: N·s/m per damper, assumed: "no dashpot in parallel: the yaw damper is the Maxwell element yaw_damper"}
  yaw_damper: {value: {series_stiffness_Npm: 1.0e+7, law: {slopes_Nspm: [3.0e+5, 2.0e+4], breakpoints_mps: [0.01]}}, unit: "N/m; N·s/m, m/s per damper", source: "the yaw damper of a Chinese high-speed car, Hindawi MPE 2019/7163732 Table 2: series stiffness 10 MN/m, first-stage damping 3.0e5 N·s/m up to its 3000 N blow-off at 0.01 m/s, second stage 2.0e4 N·s/m; one per bogie side; not a CRH2-specific value"}
contact:
  conicity: {value: 0.04, unit: "-", source: "nominal equivalent conicity of LMA04N on 60N rail, designed to reproduce LMA on 60 rail (Zhang et al. 2025, doi:10.3901/JME.2025.24.180); applied to the CRH2's LMA on CHN60 (Lin et al. 2014) as an inference; new wheel, no worn value found"}
