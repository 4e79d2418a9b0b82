"""Knife-edge wheel–rail contact forces (DESIGN.md §2.2), scalar kernel and numpy twin.

Per wheelset (left wheel L at y = +b0, right wheel R at y = −b0, contact points at (0, ±b0, −r0)
from the wheelset centre), with Δy = y_w − y_rail:

- rolling radii      r_L = r0 + λ·Δy_L,  r_R = r0 − λ·Δy_R            (ideal cone, conicity λ)
- compressions       δ_L = z_rL − z_w − b0·φ_w + λ·Δy_L
                     δ_R = z_rR − z_w + b0·φ_w − λ·Δy_R              (z_w = 0: wheel just touches)
- Hertz normal load  P = (δ/G)^1.5 for δ > 0, else 0 (lift-off)
- creepages          ξx_L = −λΔy_L/r0 − b0ψ̇/V,  ξx_R = +λΔy_R/r0 + b0ψ̇/V
                     ξy = (ẏ_w + r0·φ̇_w − ẏ_rail)/V − ψ_w,  ξsp = ψ̇_w/V
- Kalker linear      Fx = −f11·ξx,  Fy = −f22·ξy − f23·ξsp,  Mz = f23·ξy − f33·ξsp
  with Shen–Hedrick–Elkins saturation of (Fx, Fy) and Mz by the same factor, limit μ·P
- normal-force lateral component on the wheel: −λ·P_L (left), +λ·P_R (right)
- flange: beyond the clearance the flanging wheel meets a lateral spring k_ry, as long as the
  wheel has not lifted by more than the flange height (then the flange has passed over the rail)

Q_i is the lateral force the wheel exerts on its rail, positive **outward** (toward that rail's
field side, the flange-climbing direction): Q_L = λP_L + F_flange,L − Fy_L, Q_R = λP_R +
F_flange,R + Fy_R. The derailment coefficient of a wheel is Q_i/P_i; a lifted wheel
(P_i < ``lifted_wheel_load_N``) pushing outward (Q_i > 0) counts as ``QP_LIFTED``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

QP_LIFTED = 10.0
"""Derailment coefficient recorded for a lifted wheel that still pushes its rail outward."""

# Indices into the contact-parameter vector ``cp``.
CP_R0, CP_LAM, CP_B0, CP_G, CP_F11, CP_F22, CP_F23, CP_F33 = 0, 1, 2, 3, 4, 5, 6, 7
CP_MU, CP_GAP, CP_KFL, CP_P0, CP_LIFT, CP_FLH = 8, 9, 10, 11, 12, 13
N_CP = 14


@numba.njit(cache=True, error_model="numpy", fastmath={"reassoc", "contract"})
def wheelset_forces_batch(
    n: int,
    st: NDArray[np.float64],
    rail: NDArray[np.float64],
    speed: float,
    cp: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """The contact law (module docstring) for ``n`` wheelsets at once, branch-free so that the
    loop over the wheelsets vectorises (the kernel's one implementation of the law; its numpy
    twin is :func:`wheelset_forces_numpy`). ``st`` rows: y, z, φ, ψ, ẏ, φ̇, ψ̇ (7, ≥ n); ``rail``
    rows: y_rL, y_rR, z_rL, z_rR, ẏ_rail (5, ≥ n); ``out`` rows: Fy, Fz, Mφ, Mψ, Q_L, Q_R, P_L,
    P_R (8, ≥ n). The wheelset lateral force H is Fy."""
    r0 = cp[CP_R0]
    lam = cp[CP_LAM]
    b0 = cp[CP_B0]
    G = cp[CP_G]
    f11 = cp[CP_F11]
    f22 = cp[CP_F22]
    f23 = cp[CP_F23]
    f33 = cp[CP_F33]
    mu = cp[CP_MU]
    gap = cp[CP_GAP]
    kfl = cp[CP_KFL]
    flh = cp[CP_FLH]
    for g in range(n):
        y = st[0, g]
        phi = st[2, g]
        vpsi = st[6, g]
        dyL = y - rail[0, g]
        dyR = y - rail[1, g]
        dL = rail[2, g] - st[1, g] - b0 * phi + lam * dyL
        dR = rail[3, g] - st[1, g] + b0 * phi - lam * dyR
        uL = max(dL, 0.0) / G
        uR = max(dR, 0.0) / G
        PL = uL * math.sqrt(uL)  # (δ/G)^1.5, zero when the wheel lifts
        PR = uR * math.sqrt(uR)
        xxL = -lam * dyL / r0 - b0 * vpsi / speed
        xxR = lam * dyR / r0 + b0 * vpsi / speed
        xy = (st[4, g] + r0 * st[5, g] - rail[4, g]) / speed - st[3, g]
        sp = vpsi / speed
        FxL = -f11 * xxL
        FxR = -f11 * xxR
        Fy0 = -f22 * xy - f23 * sp
        Mz0 = f23 * xy - f33 * sp
        # Shen–Hedrick–Elkins saturation factors ε = F'/F (selects, not branches): 0 when the
        # wheel carries no load, 1 without creep, else the cubic up to β = 3 and 1/β beyond
        fL = math.sqrt(FxL * FxL + Fy0 * Fy0)
        fR = math.sqrt(FxR * FxR + Fy0 * Fy0)
        mL = mu * PL
        mR = mu * PR
        bL = fL / mL
        bR = fR / mR
        eL = 1.0 - bL / 3.0 + bL * bL / 27.0 if bL <= 3.0 else 1.0 / bL
        eR = 1.0 - bR / 3.0 + bR * bR / 27.0 if bR <= 3.0 else 1.0 / bR
        eL = 1.0 if fL <= 0.0 else eL
        eR = 1.0 if fR <= 0.0 else eR
        eL = 0.0 if mL <= 0.0 else eL
        eR = 0.0 if mR <= 0.0 else eR
        flL = kfl * (dyL - gap) if (dyL > gap and dL > -flh) else 0.0
        flR = kfl * (-dyR - gap) if (-dyR > gap and dR > -flh) else 0.0
        FyTL = Fy0 * eL - lam * PL - flL
        FyTR = Fy0 * eR + lam * PR + flR
        Fy = FyTL + FyTR
        out[0, g] = Fy
        out[1, g] = PL + PR
        out[2, g] = b0 * (PL - PR) + r0 * Fy
        out[3, g] = -b0 * FxL * eL + b0 * FxR * eR + Mz0 * eL + Mz0 * eR
        out[4, g] = -FyTL
        out[5, g] = FyTR
        out[6, g] = PL
        out[7, g] = PR


@numba.njit(cache=True)
def wheelset_forces(
    y: float,
    z: float,
    phi: float,
    psi: float,
    vy: float,
    vphi: float,
    vpsi: float,
    yrL: float,
    yrR: float,
    zrL: float,
    zrR: float,
    vyr: float,
    speed: float,
    cp: NDArray[np.float64],
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """Contact forces on one wheelset (:func:`wheelset_forces_batch` for a single wheelset).

    Returns (Fy, Fz, Mphi, Mpsi, Q_L, Q_R, P_L, P_R, H): generalised forces on the wheelset's
    y, z, φ, ψ DOFs [N, N·m], outward lateral wheel forces and vertical loads per wheel [N], and
    the wheelset lateral force H = total lateral force from the rails on the wheelset [N].
    """
    st = np.empty((7, 1))
    st[0, 0], st[1, 0], st[2, 0], st[3, 0] = y, z, phi, psi
    st[4, 0], st[5, 0], st[6, 0] = vy, vphi, vpsi
    rail = np.empty((5, 1))
    rail[0, 0], rail[1, 0], rail[2, 0], rail[3, 0], rail[4, 0] = yrL, yrR, zrL, zrR, vyr
    out = np.empty((8, 1))
    wheelset_forces_batch(1, st, rail, speed, cp, out)
    o = out[:, 0]
    return o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[7], o[0]


def wheelset_forces_numpy(
    y: NDArray[np.float64],
    z: NDArray[np.float64],
    phi: NDArray[np.float64],
    psi: NDArray[np.float64],
    vy: NDArray[np.float64],
    vphi: NDArray[np.float64],
    vpsi: NDArray[np.float64],
    yrL: NDArray[np.float64],
    yrR: NDArray[np.float64],
    zrL: NDArray[np.float64],
    zrR: NDArray[np.float64],
    vyr: NDArray[np.float64],
    speed: float,
    cp: NDArray[np.float64],
) -> tuple[NDArray[np.float64], ...]:
    """Vectorised numpy twin of :func:`wheelset_forces_batch` over arrays of wheelsets."""
    r0, lam, b0, G = cp[CP_R0], cp[CP_LAM], cp[CP_B0], cp[CP_G]
    dyL = y - yrL
    dyR = y - yrR
    dL = zrL - z - b0 * phi + lam * dyL
    dR = zrR - z + b0 * phi - lam * dyR
    uL = np.maximum(dL, 0.0) / G
    uR = np.maximum(dR, 0.0) / G
    PL = uL * np.sqrt(uL)  # (δ/G)^1.5, zero when the wheel lifts
    PR = uR * np.sqrt(uR)
    xxL = -lam * dyL / r0 - b0 * vpsi / speed
    xxR = lam * dyR / r0 + b0 * vpsi / speed
    xy = (vy + r0 * vphi - vyr) / speed - psi
    sp = vpsi / speed
    FxL = -cp[CP_F11] * xxL
    FxR = -cp[CP_F11] * xxR
    Fy0 = -cp[CP_F22] * xy - cp[CP_F23] * sp
    Mz0 = cp[CP_F23] * xy - cp[CP_F33] * sp

    def she(f: NDArray[np.float64], mu_p: NDArray[np.float64]) -> NDArray[np.float64]:
        with np.errstate(divide="ignore", invalid="ignore"):
            beta = np.where(mu_p > 0, f / np.where(mu_p > 0, mu_p, 1.0), 0.0)
            eps = np.where(
                beta <= 3.0, 1.0 - beta / 3.0 + beta**2 / 27.0, 1.0 / np.maximum(beta, 3.0)
            )
        eps = np.where(f <= 0.0, 1.0, eps)
        return np.where(mu_p <= 0.0, 0.0, eps)

    mu = cp[CP_MU]
    eL = she(np.sqrt(FxL**2 + Fy0**2), mu * PL)
    eR = she(np.sqrt(FxR**2 + Fy0**2), mu * PR)
    FxL, FxR = FxL * eL, FxR * eR
    FyL, FyR = Fy0 * eL, Fy0 * eR
    MzL, MzR = Mz0 * eL, Mz0 * eR
    gap, kfl = cp[CP_GAP], cp[CP_KFL]
    flh = cp[CP_FLH]
    flL = np.where((dyL > gap) & (dL > -flh), kfl * (dyL - gap), 0.0)
    flR = np.where((-dyR > gap) & (dR > -flh), kfl * (-dyR - gap), 0.0)
    FyTL = FyL - lam * PL - flL
    FyTR = FyR + lam * PR + flR
    Fy = FyTL + FyTR
    Fz = PL + PR
    Mphi = b0 * (PL - PR) + r0 * Fy
    Mpsi = -b0 * FxL + b0 * FxR + MzL + MzR
    return Fy, Fz, Mphi, Mpsi, -FyTL, FyTR, PL, PR, Fy


def contact_vector(train, contact, creep) -> NDArray[np.float64]:
    """The kernel's contact-parameter vector ``cp`` (indices ``CP_*``) from the train and contact
    parameters and the Kalker coefficients ``creep`` (f11, f22, f23, f33)."""
    cp = np.zeros(N_CP)
    cp[CP_R0] = train.wheel_radius_m
    cp[CP_LAM] = contact.conicity
    cp[CP_B0] = contact.half_contact_distance_m
    cp[CP_G] = contact.hertz_G(train.wheel_radius_m)
    cp[CP_F11], cp[CP_F22], cp[CP_F23], cp[CP_F33] = creep.f11, creep.f22, creep.f23, creep.f33
    cp[CP_MU] = contact.friction
    cp[CP_GAP] = contact.flange_clearance_m
    cp[CP_KFL] = contact.flange_stiffness_Npm
    cp[CP_P0] = train.static_wheel_load_N
    cp[CP_LIFT] = contact.lifted_wheel_load_N
    cp[CP_FLH] = contact.flange_height_m
    return cp


def derailment_coefficient(Q: NDArray[np.float64], P: NDArray[np.float64], lifted_N: float):
    """Q/P per wheel with the lifted-wheel rule (P < lifted_N and Q > 0 -> QP_LIFTED)."""
    Q = np.asarray(Q, dtype=float)
    P = np.asarray(P, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        qp = np.where(P >= lifted_N, Q / np.where(P > 0, P, 1.0), np.where(Q > 0, QP_LIFTED, 0.0))
    return qp
