"""A single wheelset on rigid, straight track under lateral load (issue 10), through the
model's contact law (``contact.wheelset_forces_numpy``) and a small solver written here.

The wheelset has its lateral DOF integrated in time; its vertical position and roll follow
quasi-statically (the Hertz springs are ~1e9 N/m): the axle load W = 2·P0 and the roll balance
b0·(P_L − P_R) + r0·F_y = 0 fix P_L, P_R, hence the compressions and (z, φ). Yaw is held at 0
(as the primary's yaw stiffness nearly does). References are closed forms:

- creep curve: total lateral creep force 2·f22·ξ·ε(β), β = f22·|ξ|/(μ·P0), Shen–Hedrick–Elkins,
  plateau μ·(P_L + P_R) = 2·μ·P0;
- slow lateral force F: the wheelset drifts until its flange touches (|y| > 10 mm) and then
  rests on the flange spring: P_f = P0 + r0·F/(2·b0), flange force F·(1 − λ·r0/b0),
  Q/P = λ + F·(1 − λ·r0/b0)/P_f;
- flange impact at lateral velocity v: peak flange force v·√(m·k_ry), contact time π·√(m/k_ry)
  (free wheelset: no creep, no cone); with the cone, the roll balance stiffens the flange to
  k_ry/(1 − λ·r0/b0).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from railquake_cli.model.contact import CP_F22, CP_G, contact_vector, wheelset_forces
from railquake_cli.model.creep import static_creep_coefficients
from railquake_cli.model.params import ContactParams, TrainParams

TRAIN = TrainParams()
CONTACT = ContactParams()
SPEED = 30.0  # m/s
CREEP_TOL = 1e-9  # creep curve vs closed form, relative
REST_TOL = 1e-3  # wheelset at rest on the flange vs closed form, relative
IMPACT_TOL = 0.02  # issue 10: peak force and contact time vs the closed form
IMPACT_FINE_TOL = 2e-3  # the same against the closed form with the cone's roll coupling


def _cp(contact: ContactParams) -> np.ndarray:
    return contact_vector(TRAIN, contact, static_creep_coefficients(TRAIN, contact))


def _forces(cp, y, vy):
    """Contact forces with (z, φ) in quasi-static vertical and roll balance, yaw 0."""
    r0, b0, lam, G = TRAIN.wheel_radius_m, cp[2], cp[1], cp[CP_G]
    P0 = TRAIN.static_wheel_load_N
    dP = 0.0  # P_L − P_R
    for _ in range(60):
        PL, PR = P0 + dP / 2, P0 - dP / 2
        dL, dR = G * PL ** (2 / 3), G * PR ** (2 / 3)
        z = -(dL + dR) / 2
        phi = (2 * lam * y - (dL - dR)) / (2 * b0)
        out = wheelset_forces(y, z, phi, 0.0, vy, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, SPEED, cp)
        new = -r0 * out[0] / b0  # roll balance b0·(P_L − P_R) + r0·F_y = 0
        if abs(new - dP) < 1e-9:
            break
        dP = new
    return out  # Fy, Fz, Mphi, Mpsi, QL, QR, PL, PR, H


def test_creep_curve_saturates_at_two_mu_p0():
    cp = _cp(CONTACT)
    P0, mu, f22 = TRAIN.static_wheel_load_N, CONTACT.friction, cp[CP_F22]
    for xi in (1e-5, 1e-4, 5e-4, 1e-3, 3e-3, 1e-2, 0.1):
        out = _forces(cp, 0.0, xi * SPEED)
        # per wheel: F = f22·ξ, β = F/(μ·P); the loads shift by r0·Fy/b0 between the wheels and
        # the normal forces' lateral components λ·(P_R − P_L) add to the creep forces
        PL, PR = out[6:8]
        Fy = out[0] - CONTACT.conicity * (PR - PL)
        expected = 0.0
        for P in (PL, PR):
            beta = f22 * xi / (mu * P)
            eps = 1 - beta / 3 + beta**2 / 27 if beta <= 3 else 1 / beta
            expected -= f22 * xi * eps
        assert Fy == pytest.approx(expected, rel=CREEP_TOL)
        assert abs(Fy) <= 2 * mu * P0 * (1 + 1e-12)
    out = _forces(cp, 0.0, 0.1 * SPEED)
    creep = out[0] - CONTACT.conicity * (out[7] - out[6])
    assert creep == pytest.approx(-2 * mu * P0, rel=1e-12)  # the plateau μ·(P_L + P_R)


def test_no_lateral_stiffness_inside_the_clearance_then_the_flange():
    # at rest (no slip) the knife-edge cone has no lateral stiffness: the contact force is 0
    # until the flange touches at the clearance, then the (roll-coupled) flange spring
    cp = _cp(CONTACT)
    gap, k = CONTACT.flange_clearance_m, CONTACT.flange_stiffness_Npm
    lam, b0, r0 = CONTACT.conicity, CONTACT.half_contact_distance_m, TRAIN.wheel_radius_m
    for y in (0.0, 0.003, 0.0099, -0.0099):
        assert abs(_forces(cp, y, 0.0)[0]) < 1e-6
    for x in (1e-4, 1e-3):
        Fy = _forces(cp, gap + x, 0.0)[0]
        assert -Fy == pytest.approx(k * x / (1 - lam * r0 / b0), rel=1e-9)
        assert _forces(cp, -gap - x, 0.0)[0] == pytest.approx(-Fy, rel=1e-9)


def _slow_force_run(F_max: float, ramp_s: float = 2.0, hold_s: float = 1.0, dt: float = 1e-4):
    cp = _cp(CONTACT)
    m = TRAIN.mw_kg
    y = vy = 0.0
    n = int((ramp_s + hold_s) / dt)
    drift = []
    for i in range(n):
        t = i * dt
        F = F_max * min(t / ramp_s, 1.0)
        out = _forces(cp, y, vy)
        if 0.0 < y < CONTACT.flange_clearance_m * 0.5:
            drift.append((F, vy, out[0]))
        acc = (F + out[0]) / m
        vy += acc * dt  # semi-implicit Euler
        y += vy * dt
    return cp, y, out, drift


def test_slow_lateral_force_drifts_to_the_flange_and_rests_on_it():
    F = 40.0e3  # > 2·μ·P0 = 30.8 kN: creep alone could not carry it
    cp, y, out, drift = _slow_force_run(F)
    gap, k_ry = CONTACT.flange_clearance_m, CONTACT.flange_stiffness_Npm
    lam, b0, r0 = CONTACT.conicity, CONTACT.half_contact_distance_m, TRAIN.wheel_radius_m
    P0 = TRAIN.static_wheel_load_N
    # below the flange the creep force carries the applied force: the wheelset drifts at the
    # slip velocity of the creep law, ẏ = V·ξ with 2·f22·ξ·ε ≈ F (ε = 1 − β/3 + β²/27)
    F_d, vy_d, Fy_d = drift[len(drift) // 2]
    assert Fy_d == pytest.approx(-F_d, rel=2e-2)  # the rest accelerates the drift (m·ÿ)
    xi = vy_d / SPEED
    expected = 0.0
    for P in (P0, P0):
        beta = cp[CP_F22] * xi / (CONTACT.friction * P)
        expected += cp[CP_F22] * xi * (1 - beta / 3 + beta**2 / 27)
    # (the creep part of the contact force; the rest, λ·(P_R − P_L), is the cone's share)
    assert expected == pytest.approx(-Fy_d * (1 - lam * r0 / b0), rel=1e-2)
    # at rest on the flange: closed form
    fl = F * (1 - lam * r0 / b0)
    P_f = P0 + r0 * F / (2 * b0)
    assert y == pytest.approx(gap + fl / k_ry, rel=REST_TOL)
    assert out[6] == pytest.approx(P_f, rel=REST_TOL)
    assert out[4] / out[6] == pytest.approx(lam + fl / P_f, rel=REST_TOL)


def _impact(contact: ContactParams, v: float, dt: float = 2e-6, t_max: float = 0.1):
    """Wheelset leaving the clearance at lateral velocity v into the flange: (peak flange force,
    contact time, rebound velocity)."""
    cp = _cp(contact)
    m, k = TRAIN.mw_kg, contact.flange_stiffness_Npm
    gap = contact.flange_clearance_m
    y, vy, t, peak = gap, v, 0.0, 0.0
    while True:
        out = _forces(cp, y, vy)
        peak = max(peak, k * (y - gap))
        vy += out[0] / m * dt
        y += vy * dt
        t += dt
        if y <= gap or t > t_max:
            return peak, t, vy


@pytest.mark.parametrize("v", [0.1, 0.3])
def test_flange_impact_peak_force_and_contact_time(v):
    m, k = TRAIN.mw_kg, CONTACT.flange_stiffness_Npm
    tiny = dataclasses.replace(CONTACT, friction=1e-9, conicity=1e-9)
    peak, duration, v_out = _impact(tiny, v)
    assert peak == pytest.approx(v * math.sqrt(m * k), rel=IMPACT_TOL / 10)
    assert duration == pytest.approx(math.pi * math.sqrt(m / k), rel=IMPACT_TOL / 10)
    assert v_out == pytest.approx(-v, rel=1e-3)  # elastic: no creep, no damping
    # with the 1:20 cone the roll balance moves load to the flanging wheel and the lateral
    # components λ·P stiffen the flange by 1/(1 − λ·r0/b0) (3.2 %)
    cone = dataclasses.replace(CONTACT, friction=1e-9)
    peak_c, duration_c, _ = _impact(cone, v)
    assert peak_c == pytest.approx(v * math.sqrt(m * k), rel=IMPACT_TOL)
    assert duration_c == pytest.approx(math.pi * math.sqrt(m / k), rel=IMPACT_TOL)
    lam, b0, r0 = CONTACT.conicity, CONTACT.half_contact_distance_m, TRAIN.wheel_radius_m
    k_eff = k / (1 - lam * r0 / b0)
    assert peak_c == pytest.approx(v * math.sqrt(m / k_eff) * k, rel=IMPACT_FINE_TOL)
    assert duration_c == pytest.approx(math.pi * math.sqrt(m / k_eff), rel=IMPACT_FINE_TOL)


def test_flange_impact_with_friction_loses_energy():
    # the default μ = 0.3: the sliding wheelset is braked by the creep force (saturated at
    # 2·μ·P0 while ξy = ẏ/V is large, then viscous, c = 2·f22/V, overdamping the flange
    # spring), so the peak is lower than the elastic one and there is no rebound
    v = 0.3
    peak, t, v_out = _impact(CONTACT, v, t_max=0.1)
    m, k = TRAIN.mw_kg, CONTACT.flange_stiffness_Npm
    assert 0.5 * v * math.sqrt(m * k) < peak < v * math.sqrt(m * k)
    assert t > 0.1 and abs(v_out) < 0.05 * v
