"""Reductions on constructed limit-state values with answers known in closed form."""

from __future__ import annotations

import math
import statistics

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from railquake_cli.errors import InputError
from railquake_cli.reduce import (
    check_against_limit,
    cov_table,
    fit_lognormal,
    fragility_probability,
    limit_table,
    limits_at_period,
    locate_period,
    locate_speed,
    rank_cov,
    rank_periods,
    reduce_study,
)
from railquake_cli.reduce.cov import CaseCounts, CovTable
from railquake_cli.results import (
    CASE_CENSORED,
    CASE_DONE,
    CASE_FAILED,
    CASE_PENDING,
    CASE_UNSAFE_AT_ZERO,
)

SPEEDS = [200.0, 300.0]
PERIODS = [0.1, 0.3, 0.5]
MEASURES = ("PA", "PD", "HI")


def spread_values(cov: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Three records c(1 - d), c, c(1 + d): mean c, sample std c*d, so COV = d exactly."""
    factors = np.array([1.0, 1.0, 1.0])
    out = np.empty((3,) + cov.shape)
    for r, sign in enumerate((-1.0, 0.0, 1.0)):
        out[r] = centre * (factors[r] + sign * cov)
    return out


@pytest.fixture
def constructed():
    """3 used records + 1 censored + 1 failed + 1 unsafe-at-zero per case, COVs chosen."""
    rng = np.random.default_rng(7)
    cov = rng.uniform(0.05, 0.6, size=(len(SPEEDS), len(PERIODS), len(MEASURES)))
    centre = rng.uniform(0.5, 3.0, size=cov.shape)
    used = spread_values(cov, centre)
    garbage = np.full((3,) + cov.shape, 1e9)
    garbage[1] = np.nan
    values = np.concatenate([used, garbage], axis=0)
    state = np.empty(values.shape[:3], dtype=np.int8)
    state[:3] = CASE_DONE
    state[3] = CASE_CENSORED
    state[4] = CASE_FAILED
    state[5] = CASE_UNSAFE_AT_ZERO
    return values, state, cov, centre


def test_cov_closed_form_and_exclusions(constructed):
    values, state, cov, centre = constructed
    table = cov_table(values, state, SPEEDS, PERIODS, MEASURES)
    np.testing.assert_allclose(table.cov, cov, rtol=1e-12)
    np.testing.assert_allclose(table.mean, centre, rtol=1e-12)
    assert np.all(table.counts.n_used == 3)
    assert np.all(table.counts.n_censored == 1)
    assert np.all(table.counts.n_failed == 1)
    assert np.all(table.counts.n_unsafe_at_zero == 1)
    assert np.all(table.counts.n_pending == 0)


def test_cov_matches_statistics_module_with_mixed_states():
    rng = np.random.default_rng(3)
    n_rec = 9
    values = rng.lognormal(0.0, 0.5, size=(n_rec, 2, 3, 2))
    state = rng.choice(
        [CASE_DONE, CASE_DONE, CASE_CENSORED, CASE_FAILED, CASE_PENDING], size=(n_rec, 2, 3)
    ).astype(np.int8)
    table = cov_table(values, state, [100, 200], [0.1, 0.2, 0.3], ("A", "B"))
    for v in range(2):
        for t in range(3):
            sel = state[:, v, t] == CASE_DONE
            assert table.counts.n_used[v, t] == sel.sum()
            assert table.counts.n_pending[v, t] == np.sum(state[:, v, t] == CASE_PENDING)
            for m in range(2):
                x = list(values[sel, v, t, m])
                if len(x) < 2:
                    assert math.isnan(table.cov[v, t, m])
                else:
                    ref = statistics.stdev(x) / statistics.fmean(x)
                    assert table.cov[v, t, m] == pytest.approx(ref, rel=1e-12)


def test_cov_nan_below_two_records():
    values = np.ones((2, 1, 1, 1))
    state = np.array([CASE_DONE, CASE_CENSORED], dtype=np.int8).reshape(2, 1, 1)
    table = cov_table(values, state, [100], [0.5], ("PA",))
    assert math.isnan(table.cov[0, 0, 0])
    assert table.counts.n_used[0, 0] == 1
    assert table.counts.n_censored[0, 0] == 1


def test_cov_shape_errors_are_input_errors():
    with pytest.raises(InputError, match="expected"):
        cov_table(np.ones((2, 1, 1, 2)), np.ones((2, 1, 1)), [100], [0.5], ("PA",))
    with pytest.raises(InputError, match="increase"):
        cov_table(np.ones((2, 1, 2, 1)), np.ones((2, 1, 2)), [100], [0.5, 0.3], ("PA",))


@settings(max_examples=40, deadline=None)
@given(
    arrays(np.float64, (5, 1, 2, 2), elements=st.floats(0.01, 100.0)),
    st.floats(0.01, 1000.0),
    st.permutations(list(range(5))),
)
def test_cov_scale_and_permutation_invariant(values, scale, perm):
    state = np.full(values.shape[:3], CASE_DONE, dtype=np.int8)
    base = cov_table(values, state, [100], [0.1, 0.2], ("A", "B")).cov
    scaled = cov_table(values * scale, state, [100], [0.1, 0.2], ("A", "B")).cov
    shuffled = cov_table(values[list(perm)], state, [100], [0.1, 0.2], ("A", "B")).cov
    np.testing.assert_allclose(scaled, base, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(shuffled, base, rtol=1e-9, atol=1e-12)
    assert np.all(base >= 0)


def _table_from_cov(cov: np.ndarray, measures: tuple[str, ...], n_used: int = 5) -> CovTable:
    n_v, n_t, _ = cov.shape
    ones = np.full((n_v, n_t), n_used, dtype=np.int64)
    zeros = np.zeros((n_v, n_t), dtype=np.int64)
    return CovTable(
        speeds_kmh=np.arange(n_v, dtype=float) * 50 + 100,
        periods_s=np.arange(n_t, dtype=float) * 0.2 + 0.1,
        measures=measures,
        cov=cov,
        mean=np.ones_like(cov),
        std=cov,
        n_values=np.full(cov.shape, n_used, dtype=np.int64),
        counts=CaseCounts(ones, zeros, zeros, zeros, zeros),
    )


def test_rank_cov_fractional_ties_and_nan_last():
    ranks = rank_cov(np.array([0.3, np.nan, 0.1, 0.3]))
    np.testing.assert_array_equal(ranks, [2.5, 4.0, 1.0, 2.5])


def test_period_ranking_mean_cov_then_mean_rank():
    # Dyadic COVs so the means are exact. Speeds: 2, one period, measures B, A, D.
    # B: .25 .25 (mean .25); A: .125 .375 (mean .25); D: .1875 .1875 (mean .1875).
    # per-speed ranks: s1 A1 D2 B3, s2 D1 B2 A3 -> mean rank A 2, B 2.5, D 1.5.
    # Order: D (smallest mean COV), then A before B (equal mean COV, smaller mean rank),
    # although B is listed first.
    cov = np.array([[[0.25, 0.125, 0.1875]], [[0.25, 0.375, 0.1875]]])
    ranking = rank_periods(_table_from_cov(cov, ("B", "A", "D")))
    assert ranking.names(0) == ["D", "A", "B"]
    np.testing.assert_allclose(ranking.mean_cov[0], [0.25, 0.25, 0.1875])
    np.testing.assert_allclose(ranking.mean_rank[0], [2.5, 2.0, 1.5])
    assert list(ranking.position[0]) == [3, 2, 1]
    assert ranking.best() == ["D"]


def test_period_ranking_skips_speeds_without_two_records(constructed):
    values, state, cov, _ = constructed
    state = state.copy()
    state[1:3, 1, 0] = CASE_CENSORED  # speed 300 at T=0.1: a single used record
    table = cov_table(values, state, SPEEDS, PERIODS, MEASURES)
    ranking = rank_periods(table)
    assert ranking.n_speeds_used[0] == 1
    np.testing.assert_allclose(ranking.mean_cov[0], cov[0, 0], rtol=1e-12)
    np.testing.assert_allclose(ranking.mean_cov[1], cov[:, 1].mean(axis=0), rtol=1e-12)
    expected = [MEASURES[i] for i in np.argsort(cov[:, 2].mean(axis=0))]
    assert ranking.names(2) == expected


# --- limit table --------------------------------------------------------------------------


def limit_values(limit: np.ndarray) -> np.ndarray:
    """Four records L*(1, 1.5, 2, 3) per case."""
    f = np.array([1.0, 1.5, 2.0, 3.0])
    return f[:, None, None, None] * limit[None]


def test_limit_table_closed_form():
    limit = np.array([[[0.2, 0.01], [0.4, 0.02], [0.3, 0.03]]])  # (1 speed, 3 periods, 2)
    values = limit_values(limit)
    extra = np.full((1,) + limit.shape, 1e-6)  # a censored record far below: must be ignored
    values = np.concatenate([values, extra])
    state = np.full(values.shape[:3], CASE_DONE, dtype=np.int8)
    state[4] = CASE_CENSORED
    t = limit_table(values, state, [300], PERIODS, ("HI", "PD"), {"HI": "m", "PD": "m"})
    np.testing.assert_allclose(t.minimum, limit, rtol=1e-15)
    # numpy linear percentiles of (1, 1.5, 2, 3): positions 0.15, 0.48, 1.5 between order stats.
    np.testing.assert_allclose(t.p05, 1.075 * limit, rtol=1e-12)
    np.testing.assert_allclose(t.p16, 1.24 * limit, rtol=1e-12)
    np.testing.assert_allclose(t.median, 1.75 * limit, rtol=1e-12)
    logs = [math.log(f) for f in (1.0, 1.5, 2.0, 3.0)]
    np.testing.assert_allclose(t.theta, math.sqrt(3.0) * limit, rtol=1e-12)
    np.testing.assert_allclose(t.beta, statistics.stdev(logs), rtol=1e-12)
    np.testing.assert_allclose(t.beta_mle, statistics.pstdev(logs), rtol=1e-12)
    assert np.all(t.n_values == 4)
    assert np.all(t.governing_record == 0)


def test_limits_interpolate_linearly_and_refuse_outside():
    limit = np.array([[[1.0], [2.0], [4.0]], [[0.5], [1.0], [2.0]]])  # (2 speeds, 3 periods)
    t = limit_table(limit_values(limit), np.full((4, 2, 3), CASE_DONE), SPEEDS, PERIODS, ("HI",))
    at = limits_at_period(t, 0.2, "HI")
    assert at.point.interpolated
    np.testing.assert_allclose(at.minimum, [1.5, 0.75])
    at = limits_at_period(t, 0.45, "HI")
    np.testing.assert_allclose(at.minimum, [3.5, 1.75])
    np.testing.assert_allclose(at.median, 1.75 * np.array([3.5, 1.75]))
    exact = limits_at_period(t, 0.3, "hi")  # case-insensitive measure name
    assert not exact.point.interpolated and exact.measure == "HI"
    np.testing.assert_allclose(exact.minimum, [2.0, 1.0])
    for bad in (0.09, 0.5001, -1.0):
        with pytest.raises(InputError, match="outside the studied periods"):
            limits_at_period(t, bad, "HI")
    with pytest.raises(InputError, match="PA|HI"):
        limits_at_period(t, 0.3, "XYZ")


def test_speed_between_studied_speeds_is_governed_by_the_smaller_limit():
    limit = np.array([[[1.0]], [[0.5]], [[0.8]]])  # speeds 200 300 400, one period
    t = limit_table(
        limit_values(limit), np.full((4, 3, 1), CASE_DONE), [200, 300, 400], [0.5], ("PSD",)
    )
    at = limits_at_period(t, 0.5, "PSD")
    assert at.at_speed(300).minimum == 0.5 and at.at_speed(300).governing_speed_kmh == 300
    s = at.at_speed(250)
    assert s.minimum == 0.5 and s.governing_speed_kmh == 300 and "between" in s.rule
    s = at.at_speed(380)
    assert s.minimum == 0.5 and s.governing_speed_kmh == 300
    with pytest.raises(InputError, match="outside the studied speeds"):
        at.at_speed(420)
    assert locate_speed([200, 300], 300.0).studied
    assert locate_period([0.1, 0.3], 0.1 + 1e-12).lower_index == 0


def test_reduce_study_single_speed(constructed):
    values, state, cov, _ = constructed
    red = reduce_study(values, state, SPEEDS, PERIODS, MEASURES, speed_kmh=300)
    np.testing.assert_allclose(red.cov.cov[0], cov[1], rtol=1e-12)
    assert red.ranking.names(0) == [MEASURES[i] for i in np.argsort(cov[1, 0])]
    with pytest.raises(InputError, match="not a studied speed"):
        reduce_study(values, state, SPEEDS, PERIODS, MEASURES, speed_kmh=250)


# --- fragility and checks ------------------------------------------------------------------


def test_lognormal_fit_recovers_parameters():
    rng = np.random.default_rng(11)
    theta, beta = 0.2, 0.4
    x = theta * np.exp(beta * rng.standard_normal(20000))
    fit = fit_lognormal(x)
    # standard errors: ln theta ~ beta/sqrt(n) = 0.0028; beta ~ beta/sqrt(2n) = 0.002
    assert float(fit.theta) == pytest.approx(theta, rel=0.015)
    assert float(fit.beta) == pytest.approx(beta, rel=0.015)
    assert float(fit.beta_mle) < float(fit.beta)
    p = fragility_probability(np.array([theta, theta * math.exp(beta), 0.0]), theta, beta)
    np.testing.assert_allclose(p, [0.5, 0.8413447460685429, 0.0], rtol=1e-12)


def test_lognormal_fit_nan_for_nonpositive_or_too_few():
    fit = fit_lognormal(np.array([[1.0, 2.0, 1.0], [0.0, 3.0, np.nan]]))
    assert math.isnan(fit.theta[0])  # contains 0
    assert fit.theta[1] == pytest.approx(math.sqrt(6.0))
    assert math.isnan(fit.beta[2])  # one value only
    assert np.all(np.isnan(fragility_probability(np.array([1.0]), np.nan, 0.3)))


def test_check_against_limit_at_limit_is_safe():
    assert not check_against_limit(2.0, 2.0).exceeded
    assert check_against_limit(2.0, 2.0).ratio == 1.0
    assert not check_against_limit(2.0 * (1 + 1e-9), 2.0).exceeded
    v = check_against_limit(2.02, 2.0)
    assert v.exceeded and v.ratio == pytest.approx(1.01)
    assert not check_against_limit(1.0, 2.0).exceeded
    with pytest.raises(InputError, match="no usable limit"):
        check_against_limit(1.0, float("nan"))
