# The reference study's CRH2 (Table 3 of Liu et al. 2021, which gives no yaw damper) with the
# yaw damper of the CRH2 family's 380 km/h member as its source publishes it: a Maxwell element
# with a blow-off, in place of the tuned linear dashpot of crh2-liu2021 (docs/model-vehicle.md,
# "The reference train").
preset: crh2-liu2021-sditt-yaw
base: crh2-liu2021
description: CRH2 EMU, Table 3 of Liu et al. (2021) with the CRH380A's yaw damper as published (8.82 MN/m in series with 2.4525e6 N·s/m, a 9.81 kN blow-off, then 49.95e3 N·s/m)
vehicle: >-
  CRH2 electric multiple unit as crh2-liu2021; its anti-yaw dampers those of the CRH380A car of
  the JBG_SDITT research code (the same family's 380 km/h member), with their joint stiffness and
  blow-off, one per bogie side at the same 1.35 m arm
running_range_kmh: 400
running_range_evidence: >-
  Linearly stable to 800 km/h (eigenvalues with the dampers' Maxwell states, their law linearised
  at its first slope, gravity stiffness on). On the quiet, irregular bridge (one car, 60 s,
  T1 = 0.3 s, seeds 2021, 1, 2) no run hunts or exceeds Q/P up to 420 km/h, the highest speed run
  (largest 2-s rms of the wheel-rail lateral displacement 1.6 mm, max Q/P 0.13), and the whole
  train (8 cars, 100 s, seed 2021) runs clean at 350-420 km/h (rms at most 1.6 mm, Q/P 0.13):
  docs/vehicle/running-range.json, docs/vehicle/running-range-8car.json. The range is the highest
  clean speed rounded down to 50 km/h, 400 km/h.
references:
  - >-
    zzh158shallow-tech/JBG_SDITT (GitHub), SDITT-RW-FT-250728/Par_Vehicle_CRH380A_v6.m at commit
    6d7a16683518ae815e5ab06d18d8eb12ed253f57 ("CRH380A vehicle parameters", v6 of 2023-06-19);
    cited below as SDITT v6
train:
  c_yaw_Nspm: {value: 0.0, unit: N·s/m per damper, assumed: "no dashpot in parallel: the yaw damper is the Maxwell element yaw_damper"}
  yaw_damper: {value: {series_stiffness_Npm: 8.82e+6, law: {slopes_Nspm: [2.4525e+6, 4.995e+4], breakpoints_mps: [0.004]}}, unit: "N/m; N·s/m, m/s per damper", source: "SDITT v6, the CRH380A's yaw damper (one per bogie side): joint stiffness 8.82 MN/m in series with 2.4525e6 N·s/m up to 0.004 m/s (a 9.81 kN blow-off), then 49.95e3 N·s/m; taken over to the CRH2 of Table 3, which gives none (the same family; the CRH380A's car body is 42 % heavier, 18 % in yaw inertia, so the damper is a sourced family value, not the CRH2's own)"}
