"""Linear stability with dampers as Maxwell elements (model/stability.py, ``series_stiffness``):
the first-order force states recover the dashpot model as k_s → ∞ and the car without the
damper as k_s → 0; with a stiff series spring the spectrum is the dashpot's plus the force
states' relaxation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from railquake_cli.errors import ParameterError
from railquake_cli.model.presets import load_preset
from railquake_cli.model.stability import (
    critical_speed,
    linear_car,
    max_real_part,
    maxwell_elements,
    state_matrix,
)


@pytest.fixture(scope="module")
def sourced():
    """The sourced preset with its yaw damper read as a dashpot of its first slope (MPE 2019's
    3.0e5 N·s/m, no series stiffness): the reading the series stiffness is tested against."""
    p = load_preset("crh2-liu2021-sourced")
    train = dataclasses.replace(p.train(), yaw_damper=None, c_yaw_Nspm=3.0e5)
    return train, p.contact()


def test_without_series_stiffness_the_state_matrix_is_the_dashpot_models(sourced):
    lin = linear_car(*sourced)
    np.testing.assert_array_equal(state_matrix(lin, 300.0, {}), state_matrix(lin, 300.0))
    A = state_matrix(lin, 300.0, {"antiyaw": 8.8e6})
    assert A.shape == (62 + 4, 62 + 4)  # one force state per anti-yaw damper (2 bogies × 2)


def test_a_stiff_series_spring_recovers_the_dashpot_and_a_soft_one_no_damper(sourced):
    train, contact = sourced
    dashpot = critical_speed(train, contact, v_max=900).speed_kmh
    assert dashpot == pytest.approx(317.2, abs=0.5)  # the sourced preset's hunting, as documented
    stiff = critical_speed(train, contact, v_max=900, series_stiffness={"antiyaw": 1e13})
    assert stiff.speed_kmh == pytest.approx(dashpot, abs=0.2)
    none = critical_speed(dataclasses.replace(train, c_yaw_Nspm=0.0), contact, v_max=900)
    soft = critical_speed(train, contact, v_max=900, series_stiffness={"antiyaw": 1e2})
    assert soft.speed_kmh == pytest.approx(none.speed_kmh, abs=1.0)


def test_the_published_series_stiffness_lifts_the_sourced_yaw_damper_out_of_hunting(sourced):
    """With MPE 2019's own joint stiffness range (8.8–10 MN/m) the 3.0e5 N·s/m yaw damper no
    longer locks the bogies to the car body: no eigenvalue is unstable up to 500 km/h, where the
    same damper as a dashpot hunts from 317 km/h."""
    lin = linear_car(*sourced)
    for k in (8.8e6, 1.0e7):
        worst = max(max_real_part(lin, v, {"antiyaw": k}) for v in range(200, 501, 50))
        assert worst < 0.0, k
    assert max_real_part(lin, 350.0) > 0.0  # the dashpot at 350 km/h: unstable


def test_with_a_stiff_series_spring_the_spectrum_is_the_dashpots_plus_fast_force_modes(sourced):
    """k_s = 1e10 N/m: the 62 slow eigenvalues are the dashpot model's, and the 4 added ones are
    the force states' own relaxation, real, near −k_s/c and shifted by the bodies' inertia."""
    lin = linear_car(*sourced)
    k = 1e10
    c = sourced[0].c_yaw_Nspm
    ev = np.linalg.eigvals(state_matrix(lin, 250.0, {"antiyaw": k}))
    fast = ev[np.abs(ev) > 0.1 * k / c]
    slow = np.sort_complex(ev[np.abs(ev) <= 0.1 * k / c])
    assert fast.size == 4
    # their closed form to first order in c/k: eig(−(k/c)·I + c·Gᵀ M⁻¹ G), G the dampers' rows
    G = np.column_stack([g for g, _, _ in maxwell_elements(lin.car, {"antiyaw": k})])
    expected = np.linalg.eigvalsh(-(k / c) * np.eye(4) + c * G.T @ np.linalg.inv(lin.car.M) @ G)
    # the shift from −k/c (≈ 1.3 %) is the inertia's, to within 2 % of itself (higher orders)
    np.testing.assert_allclose(
        np.sort(fast.real) + k / c, np.sort(expected) + k / c, rtol=2e-2, atol=0
    )
    assert np.all(np.abs(fast.imag) < 1e-6 * k / c)
    ref = np.sort_complex(np.linalg.eigvals(state_matrix(lin, 250.0)))
    # the series compliance moves a mode of rate |s| by O(c·|s|/k) of itself
    from scipy.optimize import linear_sum_assignment

    rows, cols = linear_sum_assignment(np.abs(slow[:, None] - ref[None, :]))  # pair them
    slow, ref = slow[rows], ref[cols]
    bound = 3.0 * (c * np.abs(ref) / k) * np.abs(ref) + 1e-6
    assert np.all(np.abs(slow - ref) <= bound), np.max(np.abs(slow - ref) / bound)


def test_a_prefix_that_names_no_damper_is_refused(sourced):
    lin = linear_car(*sourced)
    with pytest.raises(ParameterError, match="names no damper"):
        maxwell_elements(lin.car, {"yaw": 1e7})
    with pytest.raises(ParameterError, match="must be > 0"):
        maxwell_elements(lin.car, {"antiyaw": 0.0})


# --------------------------------------------------------------------------------------------
# The planar two-axle bogie of tests/test_stability_reference.py, its yaw dampers made Maxwell
# elements: the reference's own first-order equations, against railquake's state matrix with
# ``train.yaw_damper`` and against a general ODE solver's decay rate
# --------------------------------------------------------------------------------------------

# a soft joint on the default damper: the planar bogie (car body fixed) then hunts at 583 km/h,
# where the dashpot alone hunts at 1051 km/h (measured; with the CRH380A's 8.82 MN/m and
# 2.4525e6 N·s/m the planar bogie is stable to 1500 km/h, no critical speed to compare)
YAW_K, YAW_C = 1.0e6, 1.2e5
DECAY_TOL = 1e-4  # decay rate of the ODE solution vs the eigenvalue's real part (measured 6e-6)


def _reference_with_maxwell_yaw(b, train, speed_kmh):
    """First-order matrix of the reference bogie (q = [y1, ψ1, y2, ψ2, yb, ψb]) plus one force
    state per yaw damper (left, right: stroke s·b_yaw·ψb, moment −s·b_yaw·F_s on the frame,
    Ḟ_s = k (s·b_yaw·ψ̇b − F_s/c)); the frame's yaw damping ``cpsi`` without the dashpot."""
    from tests.test_stability_reference import reference_matrices

    M, C, K = reference_matrices(b, speed_kmh / 3.6)
    Minv = np.linalg.inv(M)
    n = 6
    A = np.zeros((2 * n + 2, 2 * n + 2))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n] = -Minv @ K
    A[n : 2 * n, n : 2 * n] = -Minv @ C
    by = train.b_yaw_m
    for j, side in enumerate((1.0, -1.0)):
        A[n + 5, 2 * n + j] = -side * by / M[5, 5]
        A[2 * n + j, n + 5] = YAW_K * side * by
        A[2 * n + j, 2 * n + j] = -YAW_K / YAW_C
    return A


@pytest.fixture(scope="module")
def planar_maxwell():
    from railquake_cli.model.creep import static_creep_coefficients
    from tests.test_stability_reference import CONTACT, SAME_DOFS, TRAIN, Bogie

    yaw = {"series_stiffness_Npm": YAW_K, "law": {"c_Nspm": YAW_C}}
    train = dataclasses.replace(TRAIN, **SAME_DOFS).with_overrides(
        {"c_yaw_Nspm": 0.0, "yaw_damper": yaw}
    )
    b = Bogie.of(train, CONTACT, static_creep_coefficients(train, CONTACT))
    return train, CONTACT, b


def test_the_planar_bogie_with_maxwell_yaw_dampers_matches_the_reference(planar_maxwell):
    from tests.test_stability_reference import (
        EXACT_TOL,
        FREQ_TOL,
        fixed_body_car,
        hunting_frequency_hz,
        scan_critical_speed,
    )

    train, contact, b = planar_maxwell
    lin = fixed_body_car(train, contact)
    assert len(lin.car.maxwell) == 4

    def ref_max(v):
        return float(np.max(np.linalg.eigvals(_reference_with_maxwell_yaw(b, train, v)).real))

    v_ref = scan_critical_speed(ref_max)
    v_rq = scan_critical_speed(lambda v: max_real_part(lin, v))
    assert np.isfinite(v_ref) and 200.0 < v_ref < 1500.0
    assert v_rq == pytest.approx(v_ref, rel=EXACT_TOL)
    ev_rq = np.linalg.eigvals(state_matrix(lin, v_rq))
    ev_ref = np.linalg.eigvals(_reference_with_maxwell_yaw(b, train, v_ref))
    assert hunting_frequency_hz(ev_rq) == pytest.approx(hunting_frequency_hz(ev_ref), rel=FREQ_TOL)
    # the series spring matters: as a dashpot of its first slope the critical speed differs
    dash = dataclasses.replace(train, yaw_damper=None, c_yaw_Nspm=YAW_C)
    v_dash = scan_critical_speed(lambda v: max_real_part(fixed_body_car(dash, contact), v))
    assert abs(v_dash - v_ref) > 0.05 * v_ref


@pytest.mark.parametrize("offset_kmh", [-40.0, 40.0])
def test_the_ode_solvers_decay_rate_is_the_eigenvalues_real_part(planar_maxwell, offset_kmh):
    """A general ODE solver (DOP853, rtol 1e-11) of the reference's linear equations with the
    Maxwell states, from a perturbation of the least stable mode's real part, decays (or grows)
    at the rate of that eigenvalue's real part, below and above the critical speed."""
    from scipy.integrate import solve_ivp

    from tests.test_stability_reference import scan_critical_speed

    train, _, b = planar_maxwell

    def ref_max(v):
        return float(np.max(np.linalg.eigvals(_reference_with_maxwell_yaw(b, train, v)).real))

    v = scan_critical_speed(ref_max) + offset_kmh
    A = _reference_with_maxwell_yaw(b, train, v)
    ev, vec = np.linalg.eig(A)
    i = int(np.argmax(ev.real))
    x0 = np.real(vec[:, i]) * 1e-3 / np.max(np.abs(vec[:, i]))
    periods = 12
    t_end = periods * 2 * np.pi / abs(ev[i].imag)
    sol = solve_ivp(lambda t, x: A @ x, (0.0, t_end), x0, method="DOP853", rtol=1e-11, atol=1e-16,
                    dense_output=True)  # fmt: skip
    assert sol.success
    t = np.linspace(0.0, t_end, 20001)
    y = np.abs(sol.sol(t)[0])  # the leading wheelset's lateral displacement
    # peaks of |y1| over the last 8 periods: their log falls (or rises) at Re λ
    from scipy.signal import find_peaks

    pk, _ = find_peaks(y)
    pk = pk[t[pk] > 4 * 2 * np.pi / abs(ev[i].imag)]
    slope = np.polyfit(t[pk], np.log(y[pk]), 1)[0]
    assert np.sign(slope) == np.sign(ev[i].real)
    assert slope == pytest.approx(ev[i].real, rel=DECAY_TOL)
