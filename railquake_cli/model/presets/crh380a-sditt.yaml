# A second high-speed vehicle: the CRH380A car of a public train-bridge research code (no
# published table with every value was found: docs/model-vehicle.md, Presets and sources). The
# code's own sources are a SIMPACK model and a document "CRH2-380.pdf", neither published; its
# non-linear elements are read here as linear ones, each reading stated.
preset: crh380a-sditt
description: CRH380A EMU as parameterised in the JBG_SDITT research code (v6, 2023), its three dampers as Maxwell elements with blow-off and its anti-roll bar as published; a linear reading of its lateral stop
vehicle: >-
  CRH380A electric multiple unit (the CRH2 family's 380 km/h member), one car of car body, two
  bogies and four wheelsets; its yaw, secondary lateral and primary vertical dampers with their
  joint stiffnesses and blow-offs, and its anti-roll bar. Not modelled from the source: the
  traction rod (7.882 MN/m; the model has no longitudinal coordinate of the bodies) and the lateral
  stop's force table (read as a linear spring beyond its clearance)
running_range_kmh: 400
running_range_evidence: >-
  Linearly stable to 800 km/h (eigenvalues with the three dampers' Maxwell states, their laws
  linearised at their first slopes, gravity stiffness on). On the quiet, irregular bridge (one
  car, 60 s, T1 = 0.3 s, seeds 2021, 1, 2) no run hunts or exceeds Q/P up to 420 km/h, the
  highest speed run (largest 2-s rms of the wheel-rail lateral displacement 1.6 mm, max Q/P
  0.09): docs/vehicle/running-range.json. The range is the highest clean speed rounded down to
  50 km/h, 400 km/h.
references:
  - >-
    zzh158shallow-tech/JBG_SDITT (GitHub), SDITT-RW-FT-250728/Par_Vehicle_CRH380A_v6.m at commit
    6d7a16683518ae815e5ab06d18d8eb12ed253f57 ("CRH380A vehicle parameters", v6 of 2023-06-19;
    its own sources: a SIMPACK model and "CRH2-380.pdf"); cited below as SDITT v6
  - >-
    Zhang X, Chi M, et al. (2025). Fast recursive algorithm for reverse design of high speed wheel
    profiles. Journal of Mechanical Engineering 61(24):180-189, doi:10.3901/JME.2025.24.180
    (LMA04N on 60N rail, designed to reproduce LMA on 60 rail: nominal equivalent conicity 0.04)
train:
  cars: {value: 8, unit: "-", assumed: "an 8-car formation, as crh2-liu2021 (the source models one car)"}
  car_spacing_m: {value: 25.0, unit: m, assumed: "the CRH2-family car length of about 25 m (the source models one car)"}
  h1_m: {value: 0.52, unit: m, source: "SDITT v6, H_cB = 1.52 - 1.0 m (car-body CG to the secondary's upper plane)"}
  h2_m: {value: 0.29, unit: m, source: "SDITT v6, H_Bt = 0.8 - 0.51 m (secondary lower plane to the frame CG)"}
  h3_m: {value: 0.08, unit: m, source: "SDITT v6, H_tw = 0.51 - 0.43 m (frame CG to the wheelset centre)"}
  b1_m: {value: 1.0, unit: m, source: "SDITT v6, Lb1 = 2.00/2 m"}
  b2_m: {value: 1.23, unit: m, source: "SDITT v6, Lb2 = 2.46/2 m (air springs)"}
  d1_m: {value: 1.25, unit: m, source: "SDITT v6, Ll1 = 2.50/2 m"}
  d2_m: {value: 8.75, unit: m, source: "SDITT v6, Ll2 = 17.50/2 m"}
  kpx_Npm: {value: 1.47e+7, unit: N/m per axle box, source: "SDITT v6, coil spring K1x = 0.98 MN/m plus the axle-box arm node K_Jx = 13.72 MN/m in parallel (the code's v1 gives the sum, 14.68 MN/m)"}
  kpy_Npm: {value: 6.5e+6, unit: N/m per axle box, source: "SDITT v6, coil spring K1y = 0.98 MN/m plus the arm node K_Jy = 5.52 MN/m in parallel (v1: 6.47 MN/m)"}
  kpz_Npm: {value: 1.176e+6, unit: N/m per axle box, source: "SDITT v6, K1z"}
  cpx_Nspm: {value: 0.0, unit: N·s/m per axle box, source: "SDITT v6, C1x = 0"}
  cpy_Nspm: {value: 0.0, unit: N·s/m per axle box, source: "SDITT v6, C1y = 0"}
  cpz_Nspm: {value: 1.0e+4, unit: N·s/m per axle box, source: "SDITT v6, the coil spring's damping C1z = 1e4, in parallel with the primary vertical damper (primary_vertical_damper)"}
  ksx_Npm: {value: 1.689e+5, unit: N/m per side, source: "SDITT v6, K2x (per bogie side)"}
  ksy_Npm: {value: 1.689e+5, unit: N/m per side, source: "SDITT v6, K2y (per bogie side)"}
  ksz_Npm: {value: 2.6e+5, unit: N/m per side, source: "SDITT v6, K2z (per bogie side)"}
  csx_Nspm: {value: 0.0, unit: N·s/m per side, source: "SDITT v6, C2x = 0"}
  csy_Nspm: {value: 0.0, unit: N·s/m per side, source: "SDITT v6, no lateral dashpot besides the secondary lateral damper (secondary_lateral_damper)"}
  csz_Nspm: {value: 4.0e+4, unit: N·s/m per side, source: "SDITT v6, C2z (per bogie side)"}
  c_yaw_Nspm: {value: 0.0, unit: N·s/m per damper, source: "SDITT v6, no yaw dashpot besides the yaw damper (yaw_damper)"}
  b_yaw_m: {value: 1.35, unit: m, source: "SDITT v6, Lb_S = 2.70/2 m"}
  wheel_radius_m: {value: 0.43, unit: m, source: "SDITT v6, R0"}
  mc_kg: {value: 4.084e+4, unit: kg, source: "SDITT v6, Mc = 33.766e3 + 7.074e3 kg"}
  mt_kg: {value: 2280.0, unit: kg, source: "SDITT v6, Mb (frame)"}
  mw_kg: {value: 1901.8, unit: kg, source: "SDITT v6, Mw (the flexible wheelset's FE mass)"}
  Icx_kgm2: {value: 1.102e+5, unit: kg·m², source: "SDITT v6, Jcx"}
  Icy_kgm2: {value: 1.666e+6, unit: kg·m², source: "SDITT v6, Jcy"}
  Icz_kgm2: {value: 1.5722e+6, unit: kg·m², source: "SDITT v6, Jcz"}
  Itx_kgm2: {value: 1847.0, unit: kg·m², source: "SDITT v6, Jbx"}
  Ity_kgm2: {value: 1249.0, unit: kg·m², source: "SDITT v6, Jby"}
  Itz_kgm2: {value: 2280.0, unit: kg·m², source: "SDITT v6, Jbz"}
  Iwx_kgm2: {value: 685.0, unit: kg·m², source: "SDITT v6, Jwx"}
  Iwz_kgm2: {value: 685.0, unit: kg·m², source: "SDITT v6, Jwz"}
  gravity_stiffness: {value: true, unit: "-", source: "model option, DESIGN.md 2.1: gravity acts on displaced bodies"}
  lateral_bumpstop_clearance_m: {value: 0.02, unit: m, source: "SDITT v6, L0_ST = 0.02 m free clearance of the lateral stop (one per bogie, at the bogie centre)"}
  lateral_bumpstop_stiffness_Npm: {value: 1.75e+6, unit: N/m per bogie, assumed: "SDITT v6's stop is a force table (2, 5, 11, 25.5, 49 kN at 26, 32, 38, 44, 48 mm); linear reading: the secant through its last point, 49 kN / 28 mm"}
  yaw_damper: {value: {series_stiffness_Npm: 8.82e+6, law: {slopes_Nspm: [2.4525e+6, 4.995e+4], breakpoints_mps: [0.004]}}, unit: "N/m; N·s/m, m/s per damper", source: "SDITT v6, the yaw damper (one per bogie side): joint stiffness 8.82 MN/m in series with 2.4525e6 N·s/m up to 0.004 m/s (a 9.81 kN blow-off), then 49.95e3 N·s/m"}
  secondary_lateral_damper: {value: {series_stiffness_Npm: 8.575e+6, law: {slopes_Nspm: [2.94e+4, 1.23e+4], breakpoints_mps: [0.1]}}, unit: "N/m; N·s/m, m/s per side", source: "SDITT v6, the secondary lateral damper C_DPy (one per bogie): joint stiffness 17.15 MN/m in series with 58.8e3 N·s/m up to 0.1 m/s, then 24.6e3 N·s/m; read as two equal halves, one per bogie side (a lateral element's force does not depend on its lateral position)"}
  primary_vertical_damper: {value: {series_stiffness_Npm: 4.9e+6, law: {slopes_Nspm: [1.96e+4, 1.47e+4], breakpoints_mps: [0.1]}}, unit: "N/m; N·s/m, m/s per axle box", source: "SDITT v6, the primary vertical damper (one per axle box): joint stiffness 4.9 MN/m in series with 19.6e3 N·s/m up to 0.1 m/s, then 14.7e3 N·s/m"}
  antiroll_bar_Nmprad: {value: 1.0e+6, unit: N·m/rad per bogie, source: "SDITT v6, the anti-roll bar's roll stiffness 1 MN·m/rad between bogie frame and car body"}
contact:
  half_contact_distance_m: {value: 0.7465, unit: m, source: "SDITT v6, Dlb + Drc = 1.353/2 + 0.07 m"}
  conicity: {value: 0.04, unit: "-", source: "not in SDITT v6 (it uses the LMA profile itself); LMA04N on 60N rail, designed to reproduce LMA on 60 rail, 0.04 (Zhang et al. 2025, doi:10.3901/JME.2025.24.180), applied as an inference"}
  flange_clearance_m: {value: 0.010, unit: m, assumed: "the knife-edge contact's 10 mm flange clearance (DESIGN.md 2.2); the source uses profiles, not a clearance"}
  flange_height_m: {value: 0.028, unit: m, assumed: "28 mm, as crh2-liu2021 (docs/model.md)"}
