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
    p = load_preset("crh2-liu2021-sourced")  # MPE 2019's yaw damper, 3.0e5 N·s/m
    return p.train(), p.contact()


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
