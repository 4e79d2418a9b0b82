"""Gravity on displaced bodies (issue 10): the gravity stiffness of the assembler, its effect on
the car-body modes and the hunting speed, and the quasi-static overturning ramp against hand
formulas (docs/model-validation.md, "Lateral validations").

Every reference here is computed outside the assembler: exact rigid-body kinematics with finite
differences, a rigid roll's lowering of the centres of gravity, a 5-DOF car body written from the
parameter table, and moment balances of the car about the leeward rail.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from railquake_cli import G_MPS2
from railquake_cli.model.params import (
    ContactParams,
    CriterionParams,
    ModelParams,
    TrackParams,
    TrainParams,
)
from railquake_cli.model.run import prepare_case
from railquake_cli.model.stability import (
    UNSTABLE_RE_TOL,
    critical_speed_kmh,
    linear_car,
    max_real_part,
    vehicle_modes,
)
from railquake_cli.model.vehicle import (
    assemble,
    build_car,
    car_bodies,
    car_elements,
    static_preloads,
)

TRAIN = TrainParams()
OFF = dataclasses.replace(TRAIN, gravity_stiffness=False)
CONTACT = ContactParams()

FD_TOL = 1e-6  # K_g vs finite differences of the exact elongations, relative to max |K_g|
ROLL_ENERGY_TOL = 1e-12  # rigid roll: qᵀK_g q vs −Σ m·g·(h − r0)
BODY_MODE_TOL = 1e-9  # car-body modes (rigid primary) vs the independent 5-DOF eigen-analysis
OVERTURN_TOL = 0.10  # issue 10: full-unloading acceleration vs the hand formula
MEAN_UNLOADING_TOL = 0.02  # mean windward-wheel ΔP/P0 at 0.3 g vs the hand formula, absolute
STABLE_TO_KMH = 420.0


@pytest.fixture(scope="module")
def car():
    return build_car(TRAIN)


# ------------------------------------------------------------------------------------------
# the matrix


def test_off_reproduces_the_suspension_model_exactly():
    old = assemble(car_bodies(OFF), car_elements(OFF))
    c0 = build_car(OFF)
    np.testing.assert_array_equal(c0.K, old.K)
    np.testing.assert_array_equal(c0.C, old.C)
    np.testing.assert_array_equal(c0.M, old.M)
    assert not np.any(c0.K_gravity)
    c1 = build_car(TRAIN)
    np.testing.assert_array_equal(c1.K - c1.K_gravity, old.K)
    assert TrainParams().gravity_stiffness is True  # on by default (DESIGN §2.1)


def test_gravity_stiffness_is_symmetric_and_only_lateral(car):
    Kg = car.K_gravity
    assert np.max(np.abs(Kg - Kg.T)) == 0.0
    touched = {car.dof_names[i].split(".")[1] for i in np.unique(np.nonzero(Kg)[0])}
    assert touched <= {"y", "phi", "psi"}
    # every nonzero entry has a roll DOF on one side (it is a preload times a roll angle)
    for i, j in zip(*np.nonzero(Kg), strict=True):
        assert "phi" in car.dof_names[i] or "phi" in car.dof_names[j]


def test_classical_body_terms(car):
    # a car body rolled about its CG on supports h1 below: −mc·g·h1; the bogie under the car
    # body's load (+h2, seat normal to the bogie: +mc·g/2·h2) on the primary (−h3):
    # −(mc/2 + mt)·g·h3
    t = TRAIN
    g = G_MPS2
    i = car.index("body.phi")
    assert car.K_gravity[i, i] == pytest.approx(-t.mc_kg * g * t.h1_m, rel=1e-12)
    j = car.index("bogie0.phi")
    expected = t.mc_kg * g / 2 * t.h2_m - (t.mc_kg / 2 + t.mt_kg) * g * t.h3_m
    assert car.K_gravity[j, j] == pytest.approx(expected, rel=1e-12)
    # the P-Δ couple of the secondary: body shifted by Δ relative to the bogie -> moment
    # (mc·g/2)·Δ on that bogie
    assert -car.K_gravity[j, car.index("body.y")] == pytest.approx(-t.mc_kg * g / 2, rel=1e-12)


def test_rigid_roll_lowers_every_centre_of_gravity(car):
    # roll of the whole car about the axle-level axis: the CG of a body at height h sinks by
    # ½·(h − r0)·φ², so the energy is ½·φ²·(−Σ m·g·(h − r0)); the wheelsets' own share (their
    # contact with the rail) belongs to the contact model
    asm = car.assembly
    r0 = TRAIN.wheel_radius_m
    q = np.zeros(car.n_dof)
    expected = 0.0
    for b in asm.bodies:
        q[asm.dof(b.name, "phi")] = 1.0
        q[asm.dof(b.name, "y")] = -(b.height_m - r0)
        expected -= b.mass_kg * G_MPS2 * (b.height_m - r0)
    assert q @ car.K_gravity @ q == pytest.approx(expected, rel=ROLL_ENERGY_TOL)


def _rx(phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_matches_finite_differences_of_exact_kinematics(car):
    # Independent of the derivation: the exact elongation of each vertical element along its
    # seat's normal (rotated with the supporting, lower, body), with exact rotations about x,
    # and the roll-plane Hessian of Σ T0·δ by central differences.
    asm = car.assembly
    T0 = static_preloads(asm, [f"ws{w}" for w in range(4)])
    dofs = [i for i, n in enumerate(car.dof_names) if n.endswith((".y", ".phi"))]

    def state(q, name):
        return q[asm.dof(name, "y")], q[asm.dof(name, "phi")]

    def energy(q):
        total = 0.0
        for e, t0 in zip(asm.elements, T0, strict=True):
            if e.direction != "z" or t0 == 0.0:
                continue
            xs = []
            for name, p in ((e.body_b, e.point_b), (e.body_a, e.point_a)):
                b = asm.body(name)
                y, phi = state(q, name)
                centre = np.array([b.x_m, y, b.height_m])
                xs.append(centre + _rx(phi) @ np.asarray(p))
            lower = (
                e.body_b if asm.body(e.body_b).height_m < asm.body(e.body_a).height_m else e.body_a
            )
            axis = _rx(state(q, lower)[1]) @ np.array([0.0, 0.0, 1.0])
            total += t0 * float(axis @ (xs[0] - xs[1]))
        return total

    h = 1e-4
    n = len(dofs)
    H = np.zeros((n, n))
    q0 = np.zeros(car.n_dof)
    for a in range(n):
        for b in range(a, n):
            vals = []
            for sa, sb in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
                q = q0.copy()
                q[dofs[a]] += sa * h
                q[dofs[b]] += sb * h
                vals.append(energy(q))
            H[a, b] = H[b, a] = (vals[0] - vals[1] - vals[2] + vals[3]) / (4 * h * h)
    Kg = car.K_gravity[np.ix_(dofs, dofs)]
    assert np.max(np.abs(H - Kg)) <= FD_TOL * np.max(np.abs(Kg))


# ------------------------------------------------------------------------------------------
# modes and stability


def _body_modes_by_hand(t: TrainParams, gravity: bool) -> dict[str, float]:
    """Car body on 4 secondary spring sets (bogies fixed), written from the parameter table."""
    g = G_MPS2
    ky = 4 * t.ksy_Npm
    # lateral spring at h1 below the CG: elongation y + h1·φ
    k_phi = ky * t.h1_m**2 + 4 * t.ksz_Npm * t.b2_m**2 - (t.mc_kg * g * t.h1_m if gravity else 0.0)
    K = np.array([[ky, ky * t.h1_m], [ky * t.h1_m, k_phi]])
    M = np.diag([t.mc_kg, t.Icx_kgm2])
    lo, hi = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(M, K)).real)) / (2 * math.pi)
    f = lambda k, m: math.sqrt(k / m) / (2 * math.pi)  # noqa: E731
    return {
        "body lower sway": lo,
        "body upper sway": hi,
        "body bounce": f(4 * t.ksz_Npm, t.mc_kg),
        "body pitch": f(4 * t.ksz_Npm * t.d2_m**2 + 4 * t.ksx_Npm * t.h1_m**2, t.Icy_kgm2),
        "body yaw": f(4 * t.ksy_Npm * t.d2_m**2 + 4 * t.ksx_Npm * t.b2_m**2, t.Icz_kgm2),
    }


@pytest.mark.parametrize("gravity", [True, False])
def test_body_modes_against_independent_eigen_analysis(gravity):
    t = dataclasses.replace(TRAIN, gravity_stiffness=gravity)
    model = {m.name: m.frequency_hz for m in vehicle_modes(build_car(t), primary_rigid=True)}
    hand = _body_modes_by_hand(t, gravity)
    assert set(model) == set(hand)
    for name, f in hand.items():
        assert model[name] == pytest.approx(f, rel=BODY_MODE_TOL), name


def test_gravity_lowers_the_sway_modes_only():
    on = {m.name: m.frequency_hz for m in vehicle_modes(build_car(TRAIN))}
    off = {m.name: m.frequency_hz for m in vehicle_modes(build_car(OFF))}
    assert on["body lower sway"] < 0.9 * off["body lower sway"]
    for name in ("body bounce", "body pitch"):
        assert on[name] == pytest.approx(off[name], rel=1e-12)


def test_stable_to_420_kmh_with_gravity_stiffness():
    lin = linear_car(TRAIN, CONTACT)
    for v in np.arange(20.0, STABLE_TO_KMH + 1.0, 20.0):
        assert max_real_part(lin, float(v)) < -UNSTABLE_RE_TOL, v
    v_on = critical_speed_kmh(TRAIN, CONTACT, v_max=1000.0, step_kmh=25.0)
    v_off = critical_speed_kmh(OFF, CONTACT, v_max=1000.0, step_kmh=25.0)
    assert STABLE_TO_KMH < v_on < v_off  # 673 vs 755 km/h (docs/model-validation.md)


# ------------------------------------------------------------------------------------------
# quasi-static overturning


def _hand_overturning(t: TrainParams, b0: float, gravity: bool) -> tuple[float, float]:
    """(a_full_unloading [g], ΔP/P0 per g of lateral acceleration) of one car on rigid track.

    Moment balance about the track centre at rail level: 8·b0·ΔP = Σ m·(a·h + g·y), y the lean of
    each CG relative to its wheelsets (suspension deflections, quasi-static, per unit a):
    secondary shear Δs = mc/(4·ksy), primary shear Δp = (mc/2 + mt)/(4·kpy); car-body roll on the
    secondary φc (relative to the bogie) and bogie roll on the primary φt from
    4·ksz·b2²·φc = mc·h1 + mc·g·h1·(φc + φt) and
    4·kpz·b1²·φt = (mc/2)·(h1 + h2 + h3) + mt·h3 + g·[(mc/2)·(Δs + h1·(φc + φt) + (h2 + h3)·φt)
    + mt·h3·φt] (everything above the primary, about the axle plane). Without gravity on the
    displaced bodies the lean does not enter: a = b0·Σm / Σ(m·h).
    """
    g = G_MPS2
    mc, mt, mw = t.mc_kg, t.mt_kg, t.mw_kg
    h1, h2, h3, r0 = t.h1_m, t.h2_m, t.h3_m, t.wheel_radius_m
    m_tot = mc + 2 * mt + 4 * mw
    mh = mc * (r0 + h3 + h2 + h1) + 2 * mt * (r0 + h3) + 4 * mw * r0
    lean = 0.0
    if gravity:
        ds = mc / (4 * t.ksy_Npm)
        dp = (mc / 2 + mt) / (4 * t.kpy_Npm)
        kc = 4 * t.ksz_Npm * t.b2_m**2
        kt = 4 * t.kpz_Npm * t.b1_m**2
        A = np.array(
            [
                [kc - mc * g * h1, -mc * g * h1],
                [-mc / 2 * g * h1, kt - g * (mc / 2 * (h1 + h2 + h3) + mt * h3)],
            ]
        )
        rhs = np.array([mc * h1, mc / 2 * (h1 + h2 + h3) + mt * h3 + g * mc / 2 * ds])
        phc, pht = np.linalg.solve(A, rhs)
        y_bogie = dp + h3 * pht
        y_body = dp + (h2 + h3) * pht + ds + h1 * (pht + phc)
        lean = mc * y_body + 2 * mt * y_bogie
    per_mps2 = (mh + g * lean) / (b0 * m_tot * g)
    return 1.0 / (per_mps2 * g), per_mps2 * g


def _ramp_run(gravity: bool):
    # one car, 100 km/h, rigid bridge (T1 = 0.1 s), smooth track; the ground acceleration ramps
    # smoothly from 0 to 1 g over 30 s (quasi-static: the lowest car mode is 0.34 Hz); the run
    # stops when a wheel is fully unloaded (ΔP/P0 >= 0.999)
    dt = 0.01
    t = np.arange(0.0, 37.0, dt)
    s = np.clip((t - 2.0) / 30.0, 0.0, 1.0)
    acc = s - np.sin(2 * np.pi * s) / (2 * np.pi)
    p = ModelParams(
        train=dataclasses.replace(TRAIN, cars=1, gravity_stiffness=gravity),
        track=TrackParams(spectrum="none"),
        criterion=CriterionParams(derailment_coefficient=None, unloading_rate=0.999),
    )
    case = prepare_case(p, acc, dt, 100.0, 0.1, (1.5, float(t[-1])))
    res = case.run(1.0, stop_on_exceed=True, histories=True)
    assert res.stopped_early and res.max_unloading >= 0.999
    return p, res


@pytest.mark.parametrize("gravity", [True, False])
def test_quasi_static_overturning_against_hand_formula(gravity):
    p, res = _ramp_run(gravity)
    h = res.histories
    P0 = p.train.static_wheel_load_N
    a = np.abs(h["ground_accel_mps2"]) / G_MPS2
    a_unload, slope = _hand_overturning(p.train, p.contact.half_contact_distance_m, gravity)
    # the first wheel fully unloaded
    assert a[-1] == pytest.approx(a_unload, rel=OVERTURN_TOL)
    # the mean of the four windward wheels follows the moment balance closely (the max wheel is
    # a trailing one, which carries more of the bogie's flange force: r0·ΔH/(2·b0) more unloading)
    P = h["P_N"]
    windward = np.argmin(P[-1].reshape(4, 2), axis=1) + 2 * np.arange(4)
    k = int(np.argmin(np.abs(a - 0.3)))
    mean_unloading = float(np.mean((P0 - P[k, windward]) / P0))
    assert mean_unloading == pytest.approx(slope * a[k], abs=MEAN_UNLOADING_TOL)


def test_gravity_stiffness_unloads_the_ramp_case_more():
    # issue 10, "done means": with gravity stiffness (no bump stops) ΔP/P0 >= 0.82 at 0.40 g
    for gravity, lo, hi in ((True, 0.82, 1.0), (False, 0.6, 0.8)):
        p, res = _ramp_run(gravity)
        h = res.histories
        a = np.abs(h["ground_accel_mps2"]) / G_MPS2
        P0 = p.train.static_wheel_load_N
        unloading = (P0 - h["P_N"]) / P0
        reached = np.nonzero(a >= 0.40)[0]
        upto = reached[0] + 1 if reached.size else len(a)
        assert lo <= float(unloading[:upto].max()) <= hi, gravity
