"""Vehicle assembler invariants, the CRH2 car layout, and static equilibrium (validation 3)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from railquake_cli import G_MPS2
from railquake_cli.errors import ParameterError
from railquake_cli.model.params import ContactParams, TrainParams
from railquake_cli.model.vehicle import (
    Body,
    Element,
    assemble,
    build_car,
    build_formation,
    static_equilibrium,
    wheel_compressions,
)

STATIC_LOAD_TOL = 1e-3  # validation 3: every wheel at P0 within 0.1 %
RIGID_MOTION_TOL = 1e-12  # suspension force of a rigid motion, relative to |K|·|q|
SYMMETRY_TOL = 1e-12  # |K − Kᵀ| relative to |K|
PSD_TOL = 1e-9  # smallest eigenvalue of K, C relative to the largest
DEFLECTION_TOL = 1e-9  # static body deflection vs the series-spring hand calculation

TRAIN = TrainParams()
CONTACT = ContactParams()


@pytest.fixture(scope="module")
def car():
    return build_car(TRAIN)


@pytest.fixture(scope="module")
def suspension_car():
    # the suspension alone: gravity stiffness (on by default) is not PSD and resists a rigid roll
    # about rail level, as it should; it is tested in tests/test_lateral_gravity.py
    return build_car(dataclasses.replace(TRAIN, gravity_stiffness=False))


def test_layout_and_names(car):
    assert car.M.shape == car.K.shape == car.C.shape == (31, 31)
    assert car.dof_names[:5] == ("body.y", "body.z", "body.phi", "body.psi", "body.theta")
    assert car.dof_names[5] == "bogie0.y" and car.dof_names[14] == "bogie1.theta"
    for w in range(4):
        assert list(car.wheelset_dofs[w]) == [15 + 4 * w + k for k in range(4)]
        assert car.dof_names[15 + 4 * w + 3] == f"ws{w}.psi"
    d1, d2 = TRAIN.d1_m, TRAIN.d2_m
    np.testing.assert_allclose(car.wheelset_x_m, [d2 + d1, d2 - d1, -(d2 - d1), -(d2 + d1)])
    for i, name in enumerate(car.dof_names):
        expected = (
            -{"body": TRAIN.mc_kg, "bogie0": TRAIN.mt_kg, "bogie1": TRAIN.mt_kg}.get(
                name.split(".")[0], TRAIN.mw_kg
            )
            * G_MPS2
        )
        assert car.gravity_N[i] == (pytest.approx(expected) if name.endswith(".z") else 0.0)
    assert car.body_height_m == pytest.approx(
        TRAIN.wheel_radius_m + TRAIN.h3_m + TRAIN.h2_m + TRAIN.h1_m
    )


def test_mass_matrix_diagonal_positive(car):
    assert np.count_nonzero(car.M - np.diag(np.diag(car.M))) == 0
    assert np.all(np.diag(car.M) > 0)
    assert car.M[car.index("body.psi"), car.index("body.psi")] == TRAIN.Icz_kgm2
    assert car.M[car.index("ws3.phi"), car.index("ws3.phi")] == TRAIN.Iwx_kgm2
    assert car.total_mass_kg == pytest.approx(TRAIN.mc_kg + 2 * TRAIN.mt_kg + 4 * TRAIN.mw_kg)


@pytest.mark.parametrize("which", ["K", "C"])
def test_stiffness_damping_symmetric_psd(suspension_car, which):
    A = getattr(suspension_car, which)
    assert np.max(np.abs(A - A.T)) <= SYMMETRY_TOL * np.max(np.abs(A))
    ev = np.linalg.eigvalsh(A)
    assert ev.min() >= -PSD_TOL * ev.max()


def _rigid_motion(car, kind: str) -> np.ndarray:
    q = np.zeros(car.n_dof)
    asm = car.assembly
    for b in asm.bodies:
        i0 = asm.first_dof[b.name]
        for j, d in enumerate(b.dofs):
            if kind == "y" and d == "y":
                q[i0 + j] = 1.0
            elif kind == "z" and d == "z":
                q[i0 + j] = 1.0
            elif kind == "roll":  # rotation about the rail-level x axis
                if d == "phi":
                    q[i0 + j] = 1.0
                elif d == "y":
                    q[i0 + j] = -b.height_m
            elif kind == "yaw":  # rotation about the vertical axis through the car centre
                if d == "psi":
                    q[i0 + j] = 1.0
                elif d == "y":
                    q[i0 + j] = b.x_m
    return q


@pytest.mark.parametrize("kind", ["y", "z", "roll", "yaw"])
def test_rigid_motion_produces_no_suspension_force(suspension_car, kind):
    car = suspension_car
    q = _rigid_motion(car, kind)
    for A in (car.K, car.C):
        assert np.max(np.abs(A @ q)) <= RIGID_MOTION_TOL * np.max(np.abs(A)) * np.max(np.abs(q))


def test_only_the_four_rigid_motions_are_free(car):
    # lateral, vertical, roll and yaw of the whole car; pitch is not free because no body has a
    # longitudinal DOF. Everything else is held by some element.
    ev = np.linalg.eigvalsh(car.K)
    assert np.sum(ev < 1e-8 * ev.max()) == 4


def test_element_vector_by_hand():
    # primary z spring, front-left axle box of ws0: δ = (z_w + b1·φ_w) − (z_t + b1·φ_t − d1·θ_t)
    car = build_car(TRAIN)
    e = next(x for x in car.assembly.elements if x.name == "primary.ws0.L.z")
    g = car.assembly.element_vector(e)
    expected = np.zeros(31)
    b1, d1 = TRAIN.b1_m, TRAIN.d1_m
    expected[car.index("ws0.z")] = 1.0
    expected[car.index("ws0.phi")] = b1
    expected[car.index("bogie0.z")] = -1.0
    expected[car.index("bogie0.phi")] = -b1
    expected[car.index("bogie0.theta")] = d1
    np.testing.assert_allclose(g, expected, atol=1e-15)
    # anti-yaw damper, rear bogie right side: δ = u_x(body at (−d2, −b_yaw, −h1)) − u_x(bogie)
    e = next(x for x in car.assembly.elements if x.name == "antiyaw.bogie1.R")
    g = car.assembly.element_vector(e)
    expected = np.zeros(31)
    expected[car.index("body.theta")] = -TRAIN.h1_m
    expected[car.index("body.psi")] = TRAIN.b_yaw_m
    expected[car.index("bogie1.theta")] = -TRAIN.h2_m
    expected[car.index("bogie1.psi")] = -TRAIN.b_yaw_m
    np.testing.assert_allclose(g, expected, atol=1e-15)
    assert e.damping_Nspm == TRAIN.c_yaw_Nspm and e.stiffness_Npm == 0.0


def test_assembler_single_spring_to_ground():
    body = Body("m", ("z",), 2.0)
    asm = assemble([body], [Element("s", "z", None, (0, 0, 0), "m", (0, 0, 0), 5.0, 0.5)])
    assert asm.K[0, 0] == 5.0 and asm.C[0, 0] == 0.5 and asm.M[0, 0] == 2.0
    assert asm.gravity_N[0] == pytest.approx(-2.0 * G_MPS2)


@pytest.mark.parametrize(
    "bodies, elements",
    [
        ([Body("a", ("z", "y"), 1.0)], []),  # DOFs out of order
        ([Body("a", ("z",), 1.0), Body("a", ("y",), 1.0)], []),  # duplicate name
        ([Body("a", ("phi",), 1.0, Ix_kgm2=0.0)], []),  # zero inertia
        ([Body("a", ("z",), 1.0)], [Element("e", "w", None, (0, 0, 0), "a", (0, 0, 0), 1.0)]),
        ([Body("a", ("z",), 1.0)], [Element("e", "z", None, (0, 0, 0), "b", (0, 0, 0), 1.0)]),
        ([Body("a", ("z",), 1.0)], [Element("e", "z", None, (0, 0, 0), "a", (0, 0, 0), -1.0)]),
    ],
)
def test_assembler_refuses_bad_input(bodies, elements):
    with pytest.raises(ParameterError):
        assemble(bodies, elements)


def test_formation():
    t = dataclasses.replace(TRAIN, cars=3, car_spacing_m=26.0)
    f = build_formation(t)
    assert f.n_cars == 3 and f.n_dof == 93
    np.testing.assert_allclose(f.car_x_m, [0.0, -26.0, -52.0])
    np.testing.assert_allclose(f.wheelset_x_m[2], -52.0 + f.car.wheelset_x_m)


def test_static_equilibrium_validation_3(car):
    st = static_equilibrium(car, TRAIN, CONTACT)
    P0 = (TRAIN.mc_kg + 2 * TRAIN.mt_kg + 4 * TRAIN.mw_kg) * G_MPS2 / 8
    assert np.max(np.abs(st.wheel_load_N / P0 - 1.0)) < STATIC_LOAD_TOL
    assert st.wheel_load_N.sum() == pytest.approx(-car.gravity_N.sum(), rel=1e-10)
    np.testing.assert_allclose(st.compression_m, wheel_compressions(st.q0, car, CONTACT))
    # the wheel load follows Hertz from the compression
    G = CONTACT.hertz_G(TRAIN.wheel_radius_m)
    np.testing.assert_allclose(st.wheel_load_N, (st.compression_m / G) ** 1.5, rtol=1e-12)


def test_static_deflections_match_series_springs(car):
    st = static_equilibrium(car, TRAIN, CONTACT)
    t = TRAIN
    G = CONTACT.hertz_G(t.wheel_radius_m)
    P0 = t.static_wheel_load_N
    d_hertz = G * P0 ** (2 / 3)
    d_primary = (t.mc_kg + 2 * t.mt_kg) * G_MPS2 / (8 * t.kpz_Npm)
    d_secondary = t.mc_kg * G_MPS2 / (4 * t.ksz_Npm)
    z = st.q0
    assert z[car.index("ws0.z")] == pytest.approx(-d_hertz, rel=DEFLECTION_TOL)
    assert z[car.index("bogie1.z")] == pytest.approx(-d_hertz - d_primary, rel=DEFLECTION_TOL)
    assert z[car.index("body.z")] == pytest.approx(
        -d_hertz - d_primary - d_secondary, rel=DEFLECTION_TOL
    )
    lateral = [i for i, n in enumerate(car.dof_names) if not n.endswith(".z")]
    assert np.max(np.abs(z[lateral])) < 1e-12


def test_static_equilibrium_nonuniform_load_balances_moments(car):
    # An extra pitch torque on the car body moves load between the bogies: Newton must find the
    # nonlinear Hertz equilibrium, which has to satisfy the global force and moment balance.
    # No body has a longitudinal DOF, so each body is implicitly held in x; those reactions
    # (minus the x-element forces on the body) enter the moment balance about the y axis
    # through the car centre at rail level: T + Σ_w (−x_w·P_w) + Σ_i H_i·R_i = 0.
    torque = 2.0e5  # N·m about +y (nose down)
    g = car.gravity_N.copy()
    g[car.index("body.theta")] += torque
    car2 = dataclasses.replace(car, gravity_N=g)
    st = static_equilibrium(car2, TRAIN, CONTACT, tol_N=1e-7)
    P = st.wheel_load_N.sum(axis=1)
    assert P.sum() == pytest.approx(-car.gravity_N.sum(), rel=1e-10)
    asm = car.assembly
    moment_x_reactions = 0.0
    for e in asm.elements:
        if e.direction != "x":
            continue
        f = e.stiffness_Npm * float(asm.element_vector(e) @ st.q0)  # tension
        for name, sign in ((e.body_b, -1.0), (e.body_a, +1.0)):  # x-force on the body
            reaction = -sign * f
            moment_x_reactions += asm.body(name).height_m * reaction
    balance = torque - np.sum(car.wheelset_x_m * P) + moment_x_reactions
    assert abs(balance) < 1e-6 * torque
    assert P[0] > P[3]  # θ > 0 is nose down (u_z = −θ·px): the front wheelsets carry more
    assert st.iterations > 1
    assert st.residual_N < 1e-7


def test_nonrigid_motion_is_resisted(car):
    # control for the rigid-motion test: moving everything but the wheelsets stretches the
    # primary suspension, and a roll about the CG height (instead of rail level) shears the
    # secondary springs
    q = _rigid_motion(car, "y")
    q[car.wheelset_dofs[:, 0]] = 0.0
    assert np.max(np.abs(car.K @ q)) > 0.1 * TRAIN.kpy_Npm
    q = np.zeros(car.n_dof)
    for name in ("body.phi", "bogie0.phi", "bogie1.phi"):
        q[car.index(name)] = 1.0
    assert np.max(np.abs(car.K @ q)) > 0.1 * TRAIN.ksy_Npm
