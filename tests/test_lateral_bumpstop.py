"""Secondary lateral bump stops (issue 10, DESIGN §2.1): parameters, their validation and the
kernel's piecewise-linear stop (docs/model-vehicle.md, "Secondary lateral bump stops";
docs/model-validation.md, L6)."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from railquake_cli import G_MPS2
from railquake_cli.bench import standard_case
from railquake_cli.errors import ParameterError
from railquake_cli.model.params import (
    CriterionParams,
    ModelParams,
    SolverParams,
    TrackParams,
    TrainParams,
)
from railquake_cli.model.run import prepare_case
from railquake_cli.model.vehicle import build_car, bumpstop_force_N, secondary_lateral_vectors
from tests.tolerances import RUN_PEAK_RTOL

BUMPSTOP_CLEARANCE_M = 0.04  # a clearance of a few centimetres (DESIGN §2.1; unsourced)
PLATEAU_TOL = 0.01  # quasi-static deflection on the stop vs the balance of the car body, relative
TWIN_RTOL = 1e-9

# the committed behaviour without stops (before the stop was built): max Q/P, max ΔP/P0 and max
# |H| of standard_case(cars=2, window_duration_s=1.0) at 0.3 g, written bit for bit by the numba
# kernel on the development VM (2026-12-15, fixed-point force iteration). Numbers from another
# machine: kept to the cross-machine tolerance of a run's peaks (tests/tolerances.py,
# RUN_PEAK_RTOL; docs/results-format.md, "Reproducibility"), not to their bits: the row-major
# modal projection of the lateral loads (issue 12) changed a summation order, which moved these
# by 2e-11, and kernels compiled for another CPU move a run's max Q/P by up to 1.3e-9
COMMITTED_NO_STOP = (0.2890008889473494, 0.4050975398259549, 25219.003615364232)
COMMITTED_RTOL = RUN_PEAK_RTOL


def test_default_is_no_bump_stop():
    t = TrainParams()
    assert t.lateral_bumpstop_clearance_m is None
    assert t.lateral_bumpstop_stiffness_Npm > 0


@pytest.mark.parametrize(
    "values",
    [
        {"lateral_bumpstop_clearance_m": -0.01},
        {"lateral_bumpstop_clearance_m": 0.0},
        {"lateral_bumpstop_clearance_m": float("nan")},
        {"lateral_bumpstop_clearance_m": float("inf")},
        {"lateral_bumpstop_stiffness_Npm": 0.0},
        {"lateral_bumpstop_stiffness_Npm": -1.0e6},
        {"gravity_stiffness": "yes"},
    ],
)
def test_impossible_values_are_refused(values):
    name = next(iter(values))
    with pytest.raises(ParameterError, match=name):
        TrainParams().with_overrides(values)


def test_a_clearance_is_accepted():
    t = TrainParams().with_overrides({"lateral_bumpstop_clearance_m": BUMPSTOP_CLEARANCE_M})
    assert t.lateral_bumpstop_clearance_m == BUMPSTOP_CLEARANCE_M


def test_deflection_vectors_are_body_minus_bogie_at_the_secondary_plane():
    train = TrainParams()
    car = build_car(train)
    G = secondary_lateral_vectors(car)
    assert G.shape == (2, car.n_dof)
    for b, xb in ((0, train.d2_m), (1, -train.d2_m)):
        # rigid lateral shift of the whole car: no deflection; a body shift alone: +1
        q = np.zeros(car.n_dof)
        q[[car.index(n) for n in car.dof_names if n.endswith(".y")]] = 1.0
        assert G[b] @ q == pytest.approx(0.0, abs=1e-15)
        q = np.zeros(car.n_dof)
        q[car.index("body.y")] = 1.0
        assert G[b] @ q == 1.0
        # u_y = y + ψ·px − φ·pz: body yaw moves the body's point at x = ±d2 by ψ·x, body roll
        # by +φ·h1 (pz = −h1); bogie roll moves the bogie's point by −φ_t·h2 (pz = +h2)
        q = np.zeros(car.n_dof)
        q[car.index("body.psi")] = 1e-3
        q[car.index("body.phi")] = 2e-3
        q[car.index(f"bogie{b}.phi")] = 3e-3
        expect = 1e-3 * xb + 2e-3 * train.h1_m + 3e-3 * train.h2_m
        assert G[b] @ q == pytest.approx(expect, rel=1e-12)
    assert bumpstop_force_N(0.05, 0.04, 1e6) == pytest.approx(1e4)
    assert bumpstop_force_N(-0.05, 0.04, 1e6) == pytest.approx(-1e4)
    assert bumpstop_force_N(0.039, 0.04, 1e6) == 0.0
    assert bumpstop_force_N(0.5, None, 1e6) == 0.0


# ------------------------------------------------------------------------------------------
# the quasi-static ramp (the case of tests/test_lateral_gravity.py, L3, at 0.30 g)
# ------------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=8)
def _ramp_run(clearance_m: float | None, stiffness_Npm: float = 1.0e6, kernel: str = "numba"):
    # one car, 100 km/h, rigid bridge (T1 = 0.1 s), smooth track; the ground acceleration ramps
    # smoothly from 0 to 0.3 g over 30 s (t = 2 … 32 s), then holds to 36.9 s
    train = TrainParams(cars=1).with_overrides(
        {
            "lateral_bumpstop_clearance_m": clearance_m,
            "lateral_bumpstop_stiffness_Npm": stiffness_Npm,
        }
    )
    dt = 0.01
    t = np.arange(0.0, 37.0, dt)
    s = np.clip((t - 2.0) / 30.0, 0.0, 1.0)
    acc = s - np.sin(2 * np.pi * s) / (2 * np.pi)
    p = ModelParams(
        train=train,
        track=TrackParams(spectrum="none"),
        criterion=CriterionParams(derailment_coefficient=None, unloading_rate=0.999),
        solver=SolverParams(kernel=kernel),
    )
    res = prepare_case(p, acc, dt, 100.0, 0.1, (1.5, 36.9)).run(0.3, histories=True)
    assert res.steps > 0 and not res.stopped_early
    return p, res


def _plateau(res):
    """Mean secondary deflection per bogie over the last 2 s (0.3 g held since t = 32 s) and
    the ground acceleration there."""
    h = res.histories
    k = h["time_s"] >= h["time_s"][-1] - 2.0
    a = h["ground_accel_mps2"][k]
    assert np.ptp(a) == 0.0
    return h["secondary_lateral_deflection_m"][k].mean(axis=0), float(a[0])


def test_bump_stop_limits_the_secondary_lateral_deflection():
    # without a stop the secondary shears by about mc·a/(4·ksy) = 0.128 m at 0.30 g (the model:
    # 0.135 m, gravity stiffness on); with a 40 mm stop of 1e6 N/m per bogie about 0.064 m, and
    # the car unloads less
    _, res = _ramp_run(BUMPSTOP_CLEARANCE_M)
    _, free = _ramp_run(None)
    d_stop = np.abs(res.histories["secondary_lateral_deflection_m"]).max()
    d_free = np.abs(free.histories["secondary_lateral_deflection_m"]).max()
    assert d_free > 0.12
    assert BUMPSTOP_CLEARANCE_M < d_stop < 0.07
    assert res.max_unloading < free.max_unloading - 0.03


@pytest.mark.parametrize("stiffness_Npm", [1.0e6, 1.0e7])
def test_deflection_on_the_stop_is_clearance_plus_force_over_stiffness(stiffness_Npm):
    # quasi-static lateral balance of the car body, per bogie: mc·a/2 = 2·ksy·δ + F_stop + X,
    # with X the lateral load the secondary carries besides its lateral springs (the weight on
    # the tilted vertical springs, gravity stiffness: it follows the bogie roll, which the stop
    # hardly changes), measured on the run without a stop: X = mc·a/2 − 2·ksy·δ_free. The stop
    # carries F_stop = k·(δ − c), so δ = c + (mc·a/2 − X − 2·ksy·c)/(k + 2·ksy)
    p, res = _ramp_run(BUMPSTOP_CLEARANCE_M, stiffness_Npm)
    _, free = _ramp_run(None)
    t = p.train
    d_free, a = _plateau(free)
    d, a_stop = _plateau(res)
    assert a_stop == a == pytest.approx(0.3 * G_MPS2)
    Fb = t.mc_kg * a / 2.0
    X = Fb - 2 * t.ksy_Npm * np.abs(d_free)  # magnitudes (the car body leans to -y here)
    c = BUMPSTOP_CLEARANCE_M
    f_stop = (Fb - X - 2 * t.ksy_Npm * c) * stiffness_Npm / (stiffness_Npm + 2 * t.ksy_Npm)
    expect = c + f_stop / stiffness_Npm
    np.testing.assert_allclose(np.abs(d), expect, rtol=PLATEAU_TOL)
    assert np.all(np.abs(d) > c)


def test_a_stop_never_reached_changes_nothing_bit_for_bit():
    # a clearance larger than any deflection: the kernel adds exact zeros
    _, free = _ramp_run(None)
    _, wide = _ramp_run(1.0)
    assert np.abs(free.histories["secondary_lateral_deflection_m"]).max() < 1.0
    for key in free.histories:
        assert np.array_equal(free.histories[key], wide.histories[key]), key
    assert (free.max_qp, free.max_unloading) == (wide.max_qp, wide.max_unloading)


def test_no_stop_reproduces_the_committed_behaviour():
    # the committed values were computed with the plain fixed-point force iteration; the
    # default modified-Newton iteration converges to the same forces within the 1 N tolerance
    import dataclasses

    case = standard_case("numba", cars=2, window_duration_s=1.0)
    newton = case.run(0.3, stop_on_exceed=False, histories=True)
    sol = dataclasses.replace(case.params.solver, iteration="fixed_point")
    case.params = dataclasses.replace(case.params, solver=sol)
    r = case.run(0.3, stop_on_exceed=False, histories=True)
    got = (r.max_qp, r.max_unloading, r.max_wheelset_lateral_N)
    np.testing.assert_allclose(got, COMMITTED_NO_STOP, rtol=COMMITTED_RTOL, atol=0.0)
    got_newton = (newton.max_qp, newton.max_unloading, newton.max_wheelset_lateral_N)
    np.testing.assert_allclose(got_newton, COMMITTED_NO_STOP, rtol=2e-5, atol=0.0)


def _with_stop(case, clearance_m, stiffness_Npm, kernel):
    from railquake_cli.bench import STANDARD_RECORD
    from railquake_cli.records import load_record

    rec = load_record(STANDARD_RECORD)
    p = case.params
    p = dataclasses.replace(
        p,
        train=p.train.with_overrides(
            {
                "lateral_bumpstop_clearance_m": clearance_m,
                "lateral_bumpstop_stiffness_Npm": stiffness_Npm,
            }
        ),
        solver=SolverParams(kernel=kernel),
    )
    acc = np.asarray(rec.accel_g, dtype=float)
    return prepare_case(p, acc, rec.meta.dt_s, case.speed_kmh, case.period_s, case.window_s)


def test_numba_and_numpy_twin_agree_with_stops_on():
    # three cars, a small clearance so that the stops act in the short window
    base = standard_case("numba", cars=3, window_duration_s=0.6)
    clearance = 0.002
    a = _with_stop(base, clearance, 5.0e6, "numba")
    b = _with_stop(base, clearance, 5.0e6, "numpy")
    ra = a.run(0.3, stop_on_exceed=False, histories=True)
    rb = b.run(0.3, stop_on_exceed=False, histories=True)
    free = base.run(0.3, stop_on_exceed=False, histories=True)
    assert ra.steps == rb.steps > 0
    d = ra.histories["secondary_lateral_deflection_m"]
    assert d.shape[1] == 6 and np.abs(d).max() > clearance  # the stops act
    assert ra.max_qp != free.max_qp
    assert abs(ra.max_qp - rb.max_qp) <= TWIN_RTOL * abs(ra.max_qp)
    for key in ("Q_N", "P_N", "body_lateral_accel_mps2", "secondary_lateral_deflection_m"):
        x, y = ra.histories[key], rb.histories[key]
        assert x.shape == y.shape
        assert np.max(np.abs(x - y)) <= TWIN_RTOL * np.max(np.abs(x)), key
