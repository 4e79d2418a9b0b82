# The reference study's train: Table 3 of Liu et al. (2021) as railquake reads it (the suspension
# values per axle box, primary, and per side of a bogie, secondary), completed by the values the
# paper does not give. The default preset: a study without train.preset runs this train.
preset: crh2-liu2021
description: CRH2 EMU, Table 3 of Liu et al. (2021), secondary suspension per side (the reference)
vehicle: >-
  CRH2 electric multiple unit (Chinese high-speed EMU derived from the Shinkansen E2-1000), one car
  of car body, two bogies and four wheelsets, 31 DOF, cars not coupled
running_range_kmh: 350
running_range_evidence: >-
  Linear critical speed 673 km/h (eigenvalues, gravity stiffness on; 3.35 Hz, bogie and car-body
  lateral). On the quiet, irregular bridge (no earthquake, T1 = 0.3 s, TB/T 3352 ballastless
  spectrum; one car, 60 s, seeds 2021, 1, 2) it hunts subcritically, a flange-to-flange limit
  cycle at 2.5 Hz: clean to 380 km/h with seeds 2021 and 1, hunting from 380 km/h with seed 2 and
  from 400 km/h with all three (rms 8.0-8.1 mm, Q/P 0.67-0.77; 8 cars over 100 s: Q/P 1.16):
  docs/vehicle/running-range.json, docs/reproduction.md "A finding on the way". The range is the
  highest clean speed of every seed rounded down to 50 km/h, 350 km/h.
references:
  - >-
    Liu X, Jiang L, Xiang P, Lai Z, Feng Y, Cao S (2021). Dynamic response limit of high-speed
    railway bridge under earthquake considering running safety performance of train. Journal of
    Central South University 28:968-980, doi:10.1007/s11771-021-4657-2 (Table 3)
  - >-
    Hindawi Mathematical Problems in Engineering (2019), article 7163732, Numerical investigation
    into the critical speed and frequency of the hunting motion in railway vehicle system, Table 2
    (yaw-damper arm)
train:
  cars: {value: 8, unit: "-", assumed: "an 8-car CRH2 formation; the paper does not state the number of cars (DESIGN.md 2.1 default)"}
  car_spacing_m: {value: 25.0, unit: m, assumed: "distance between car centres = the CRH2 car length of about 25 m (DESIGN.md 2.1)"}
  h1_m: {value: 0.569, unit: m, source: "Liu et al. 2021, Table 3 (h1)"}
  h2_m: {value: 0.39, unit: m, source: "Liu et al. 2021, Table 3 (h2)"}
  h3_m: {value: 0.185, unit: m, source: "Liu et al. 2021, Table 3 (h3)"}
  b1_m: {value: 1.0, unit: m, source: "Liu et al. 2021, Table 3 (2b1 = 2.0 m)"}
  b2_m: {value: 1.0, unit: m, source: "Liu et al. 2021, Table 3 (2b2 = 2.0 m)"}
  d1_m: {value: 1.23, unit: m, source: "Liu et al. 2021, Table 3 (2d1 = 2.46 m)"}
  d2_m: {value: 8.75, unit: m, source: "Liu et al. 2021, Table 3 (2d2 = 17.5 m)"}
  kpx_Npm: {value: 1.47e+7, unit: N/m per axle box, assumed: "not in the paper and no published CRH2 value found; DESIGN.md 2.1's axle-box arm node value for the CRH2 family, which a public CRH380A research code matches (coil spring 0.98 + arm node 13.72 MN/m per axle box; JBG_SDITT Par_Vehicle_CRH380A.m, 14.68 MN/m; preset crh380a-sditt); a generic Chinese high-speed car: 85 MN/m (Hindawi MPE 2019/7163732 Table 2)"}
  kpy_Npm: {value: 9.8e+5, unit: N/m per axle box, source: "Liu et al. 2021, Table 3 (kpy)"}
  kpz_Npm: {value: 1.176e+6, unit: N/m per axle box, source: "Liu et al. 2021, Table 3 (kpz)"}
  cpx_Nspm: {value: 0.0, unit: N·s/m per axle box, assumed: "not in the paper; no longitudinal primary damper (axle-box arm)"}
  cpy_Nspm: {value: 0.0, unit: N·s/m per axle box, source: "Liu et al. 2021, Table 3 (cpy = 0)"}
  cpz_Nspm: {value: 1.96e+4, unit: N·s/m per axle box, source: "Liu et al. 2021, Table 3 (cpz; printed with the unit N/m)"}
  ksx_Npm: {value: 1.66e+5, unit: N/m per side, assumed: "not in the paper; the air spring's longitudinal stiffness taken equal to its lateral ksy (DESIGN.md 2.1)"}
  ksy_Npm: {value: 1.66e+5, unit: N/m per side, source: "Liu et al. 2021, Table 3 (ksy), read per side of a bogie"}
  ksz_Npm: {value: 1.764e+5, unit: N/m per side, source: "Liu et al. 2021, Table 3 (ksz), read per side of a bogie"}
  csx_Nspm: {value: 0.0, unit: N·s/m per side, assumed: "not in the paper; no longitudinal secondary damper besides the anti-yaw dampers"}
  csy_Nspm: {value: 5.88e+4, unit: N·s/m per side, source: "Liu et al. 2021, Table 3 (csy), read per side of a bogie (the table does not say; crh2-liu2021-per-bogie is the other reading)"}
  csz_Nspm: {value: 9.8e+3, unit: N·s/m per side, source: "Liu et al. 2021, Table 3 (csz), read per side of a bogie (the table does not say; crh2-liu2021-per-bogie is the other reading)"}
  c_yaw_Nspm: {value: 1.2e+5, unit: N·s/m per damper, assumed: "not in the paper and no CRH2 value found; linear, no series stiffness, no blow-off; chosen so that the linear critical speed stays >= 420 km/h over conicities 0.03-0.12 (docs/model-vehicle.md, Why c_yaw = 1.2e5). The one published value found, for a generic Chinese high-speed car, is 3.0e5 N·s/m first stage with a 10 MN/m series stiffness and a 3 kN blow-off (Hindawi MPE 2019/7163732 Table 2; preset crh2-liu2021-sourced)"}
  b_yaw_m: {value: 1.35, unit: m, source: "half lateral arm of the yaw dampers of a Chinese high-speed car, Hindawi MPE 2019/7163732 Table 2"}
  wheel_radius_m: {value: 0.46, unit: m, source: "Liu et al. 2021, Table 3 (Rw)"}
  mc_kg: {value: 28.8e+3, unit: kg, source: "Liu et al. 2021, Table 3 (mc)"}
  mt_kg: {value: 2.6e+3, unit: kg, source: "Liu et al. 2021, Table 3 (mt)"}
  mw_kg: {value: 1.97e+3, unit: kg, source: "Liu et al. 2021, Table 3 (mw)"}
  Icx_kgm2: {value: 93.3e+3, unit: kg·m², source: "Liu et al. 2021, Table 3 (Icx)"}
  Icy_kgm2: {value: 1411.2e+3, unit: kg·m², source: "Liu et al. 2021, Table 3 (Icy)"}
  Icz_kgm2: {value: 1331.7e+3, unit: kg·m², source: "Liu et al. 2021, Table 3 (Icz; printed without a unit)"}
  Itx_kgm2: {value: 2.106e+3, unit: kg·m², source: "Liu et al. 2021, Table 3 (Itx; printed without a unit)"}
  Ity_kgm2: {value: 1.424e+3, unit: kg·m², source: "Liu et al. 2021, Table 3 (Ity; printed without a unit)"}
  Itz_kgm2: {value: 2.60e+3, unit: kg·m², source: "Liu et al. 2021, Table 3 (Itz; printed without a unit)"}
  Iwx_kgm2: {value: 970.0, unit: kg·m², assumed: "not in the paper, no CRH2 value found (DESIGN.md 2.1); comparable wheelsets: CRH6 950 kg·m² (Hindawi ACE 2020/4515319 Table 1), 1050 kg·m² (Hindawi SV 2021/5530474 Table 1)"}
  Iwz_kgm2: {value: 970.0, unit: kg·m², assumed: "not in the paper, no CRH2 value found (DESIGN.md 2.1); CRH6 950 kg·m², a generic high-speed wheelset 1029 kg·m² (Hindawi MPE 2019/7163732 Table 2)"}
  gravity_stiffness: {value: true, unit: "-", source: "model option, DESIGN.md 2.1: gravity acts on displaced bodies (docs/model.md, Gravity stiffness)"}
  lateral_bumpstop_clearance_m: {value: null, unit: m, assumed: "no bump stop: the reference study has none and no CRH2 clearance was found (docs/model-vehicle.md, Secondary lateral bump stops)"}
  lateral_bumpstop_stiffness_Npm: {value: 1.0e+6, unit: N/m per bogie, assumed: "unsourced placeholder, used only when a clearance is given"}
  yaw_damper: {value: null, unit: "-", assumed: "no damper element: the linear dashpot c_yaw_Nspm alone (the paper gives no yaw damper)"}
  secondary_lateral_damper: {value: null, unit: "-", assumed: "no damper element: the paper's linear csy_Nspm alone"}
  primary_vertical_damper: {value: null, unit: "-", assumed: "no damper element: the paper's linear cpz_Nspm alone"}
  antiroll_bar_Nmprad: {value: 0.0, unit: N·m/rad per bogie, assumed: "none: the paper gives no anti-roll bar"}
contact:
  half_contact_distance_m: {value: 0.7465, unit: m, assumed: "half the distance between the nominal contact points of a standard-gauge (1435 mm) wheelset, 1493 mm (DESIGN.md 2.1)"}
  conicity: {value: 0.05, unit: "-", assumed: "ideal 1:20 cone (DESIGN.md 2.1); the CRH2's LMA wheel on CHN60 rail is about 0.04 new (Zhang et al. 2025, J. Mech. Eng. 61(24):180, doi:10.3901/JME.2025.24.180, for LMA04N on 60N, designed to reproduce LMA-60; Lin et al. 2014, doi:10.4203/ccp.104.272, LMA for CRH2); no worn value found"}
  flange_clearance_m: {value: 0.010, unit: m, source: "DESIGN.md 2.2 (the knife-edge contact of the reference study: 10 mm lateral flange clearance)"}
  flange_height_m: {value: 0.028, unit: m, assumed: "a lifted wheel higher than the flange passes over the rail head; 28 mm, a typical flange height (docs/model.md)"}
