"""The kernel's batched, branch-free contact law (``contact.wheelset_forces_batch``, issue 12)
against the scalar law (``wheelset_forces``) and its numpy twin, on wheelset states drawn so that
every branch is taken: wheels in contact and lifted (one or both), creep below and beyond the
Shen–Hedrick–Elkins knee (β ≤ 3 and β > 3), zero creep, flange contact on either side, and a
flange that has passed over the rail (lifted by more than the flange height)."""

from __future__ import annotations

import numpy as np

from railquake_cli.model.contact import (
    CP_B0,
    CP_F11,
    CP_F22,
    CP_F23,
    CP_FLH,
    CP_G,
    CP_GAP,
    CP_LAM,
    CP_MU,
    CP_P0,
    CP_R0,
    contact_vector,
    wheelset_forces,
    wheelset_forces_batch,
    wheelset_forces_numpy,
)
from railquake_cli.model.creep import static_creep_coefficients
from railquake_cli.model.params import ContactParams, TrainParams

SPEED = 83.3  # m/s
N = 4000


def _cp() -> np.ndarray:
    train, contact = TrainParams(), ContactParams()
    return contact_vector(train, contact, static_creep_coefficients(train, contact))


def _states(cp: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(7, N) wheelset states and (5, N) rail states covering every branch of the law."""
    delta0 = cp[CP_G] * cp[CP_P0] ** (2.0 / 3.0)  # static compression
    gap, flh = cp[CP_GAP], cp[CP_FLH]
    st = np.zeros((7, N))
    rail = np.zeros((5, N))
    lam = cp[CP_LAM]
    # y: half near the centre (the cone's λ·y comparable to the static compression), half
    # anywhere inside the clearance and on either flange
    st[0] = np.where(
        rng.random(N) < 0.5,
        rng.normal(0.0, 0.5 * delta0 / lam, N),
        rng.uniform(-2.5 * gap, 2.5 * gap, N),
    )
    st[1] = -delta0 * rng.uniform(-0.7, 2.5, N)  # z: pressed in, just touching, lifted
    st[2] = rng.normal(0.0, 0.5 * delta0 / cp[CP_B0], N)  # roll: one wheel unloaded, one loaded
    st[3] = rng.normal(0.0, 2e-3, N)  # yaw
    st[4] = rng.normal(0.0, 0.3, N) * rng.choice([0.0, 0.01, 1.0], N)  # ẏ: zero, small, large
    st[5] = rng.normal(0.0, 0.5, N)
    st[6] = rng.normal(0.0, 0.5, N) * rng.choice([0.0, 1.0], N)
    rail[0] = rng.normal(0.0, 1e-3, N)
    rail[1] = rail[0] + rng.normal(0.0, 1e-4, N)
    rail[2] = rng.normal(0.0, 0.3 * delta0, N)
    rail[3] = rng.normal(0.0, 0.3 * delta0, N)
    rail[4] = rng.normal(0.0, 0.1, N)
    lifted_over = rng.random(N) < 0.05  # a wheel lifted past the flange height
    st[1, lifted_over] = 1.5 * flh
    zero = rng.random(N) < 0.05  # no creep at all: the saturation factor's f = 0 branch
    st[3, zero] = 0.0
    st[4:, zero] = 0.0
    rail[4, zero] = 0.0
    return st, rail


def test_batched_contact_law_equals_the_scalar_law_and_the_twin():
    cp = _cp()
    st, rail = _states(cp, np.random.default_rng(12))
    out = np.full((8, N), np.nan)
    wheelset_forces_batch(N, st, rail, SPEED, cp, out)
    ref = np.array(
        [
            wheelset_forces(*st[:, g], *rail[:, g], SPEED, cp)[:8]  # (y, z, φ, ψ, ẏ, φ̇, ψ̇)
            for g in range(N)
        ]
    ).T
    twin = np.array(wheelset_forces_numpy(*st, *rail, SPEED, cp))[:8]
    scale = np.maximum(np.abs(ref), 1.0)
    assert np.max(np.abs(out - ref) / scale) < 1e-12
    assert np.max(np.abs(out - twin) / scale) < 1e-12
    # the draw reached every branch (else the comparison proves less than it says)
    PL, PR, Fz = ref[6], ref[7], ref[1]
    assert np.sum(PL == 0.0) > 50 and np.sum(PR == 0.0) > 50 and np.sum(Fz == 0.0) > 20
    assert np.sum((PL > 0.0) & (PR > 0.0)) > 500
    dyL = st[0] - rail[0]
    assert np.sum(dyL > cp[CP_GAP]) > 200 and np.sum(-(st[0] - rail[1]) > cp[CP_GAP]) > 200


def test_the_draw_reaches_both_sides_of_the_creep_knee():
    """β = |F|/(μP) below and beyond 3 (the saturation polynomial and 1/β), so the first test
    compares both; and a wheelset with both wheels lifted inside the clearance feels nothing."""
    cp = _cp()
    st, rail = _states(cp, np.random.default_rng(12))
    r0, lam, b0, mu = cp[CP_R0], cp[CP_LAM], cp[CP_B0], cp[CP_MU]
    dyL = st[0] - rail[0]
    xxL = -lam * dyL / r0 - b0 * st[6] / SPEED
    xy = (st[4] + r0 * st[5] - rail[4]) / SPEED - st[3]
    FxL = -cp[CP_F11] * xxL
    Fy0 = -cp[CP_F22] * xy - cp[CP_F23] * st[6] / SPEED
    out = np.zeros((8, N))
    wheelset_forces_batch(N, st, rail, SPEED, cp, out)
    loaded = out[6] > 0.0
    beta = np.hypot(FxL, Fy0)[loaded] / (mu * out[6][loaded])
    assert np.sum(beta <= 3.0) > 200 and np.sum(beta > 3.0) > 200
    gap = cp[CP_GAP]
    inside = (np.abs(dyL) < gap) & (np.abs(st[0] - rail[1]) < gap)
    lifted_both = (out[6] == 0.0) & (out[7] == 0.0) & inside
    assert np.sum(lifted_both) > 20
    assert np.all(out[:4, lifted_both] == 0.0)
