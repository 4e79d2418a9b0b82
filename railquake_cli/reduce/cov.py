"""Coefficient of variation of the limit-state measures over records (reference study Eq. 7).

For every (speed, period, measure) the study stores one value per record: the measure of the
track-surface acceleration at that record's derailment limit. A good measure gives nearly the
same value whatever the record, so its coefficient of variation

    COV = s / m,   s = sample standard deviation (ddof = 1),   m = sample mean,

over the records is small. Only records whose limit search ended in a limit (state
:data:`CASE_DONE`) take part; censored (safe at the upper bound), failed and unsafe-at-zero cases
are left out and counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import InputError
from railquake_cli.results.schema import (
    CASE_CENSORED,
    CASE_DONE,
    CASE_FAILED,
    CASE_UNSAFE_AT_ZERO,
)


@dataclass(frozen=True)
class CaseCounts:
    """How many records took part in each (speed, period) and why the others did not.

    All arrays have shape (n_speeds, n_periods).
    """

    n_used: NDArray[np.int64]
    """Records with state CASE_DONE (the sample the statistics are computed on)."""
    n_censored: NDArray[np.int64]
    n_failed: NDArray[np.int64]
    n_unsafe_at_zero: NDArray[np.int64]
    n_pending: NDArray[np.int64]
    """Records not run yet, or with a state code this version does not know."""


@dataclass(frozen=True)
class CovTable:
    """COV of each measure over records, per (speed, period).

    Arrays ``cov``, ``mean``, ``std`` and ``n_values`` have shape (n_speeds, n_periods,
    n_measures); ``cov`` is NaN where fewer than two finite values exist or the mean is not
    positive.
    """

    speeds_kmh: NDArray[np.float64]
    periods_s: NDArray[np.float64]
    measures: tuple[str, ...]
    cov: NDArray[np.float64]
    mean: NDArray[np.float64]
    std: NDArray[np.float64]
    """Sample standard deviation (ddof = 1), in the measure's unit."""
    n_values: NDArray[np.int64]
    """Finite values used per (speed, period, measure) (= n_used unless a value is non-finite)."""
    counts: CaseCounts

    def select_speeds(self, speed_indices: NDArray[np.intp] | list[int]) -> CovTable:
        """The same table restricted to some speeds (by index)."""
        idx = np.asarray(speed_indices, dtype=np.intp)
        c = self.counts
        return CovTable(
            speeds_kmh=self.speeds_kmh[idx],
            periods_s=self.periods_s,
            measures=self.measures,
            cov=self.cov[idx],
            mean=self.mean[idx],
            std=self.std[idx],
            n_values=self.n_values[idx],
            counts=CaseCounts(
                n_used=c.n_used[idx],
                n_censored=c.n_censored[idx],
                n_failed=c.n_failed[idx],
                n_unsafe_at_zero=c.n_unsafe_at_zero[idx],
                n_pending=c.n_pending[idx],
            ),
        )


def check_shapes(
    values: NDArray[np.float64],
    state: NDArray[np.integer],
    speeds_kmh: NDArray[np.float64],
    periods_s: NDArray[np.float64],
    measures: tuple[str, ...] | list[str],
) -> None:
    """Raise :class:`InputError` unless the arrays describe one (record, speed, period) grid."""
    values = np.asarray(values)
    state = np.asarray(state)
    n_v, n_t, n_m = len(speeds_kmh), len(periods_s), len(measures)
    if state.ndim != 3 or state.shape[1:] != (n_v, n_t):
        raise InputError(
            f"case state has shape {state.shape}; expected (n_records, {n_v} speeds, {n_t} periods)"
        )
    if values.shape != state.shape + (n_m,):
        raise InputError(
            f"measure values have shape {values.shape}; expected {state.shape + (n_m,)} "
            "(records, speeds, periods, measures)"
        )
    if n_t > 1 and np.any(np.diff(np.asarray(periods_s, dtype=float)) <= 0):
        raise InputError(f"studied periods must increase strictly; got {list(periods_s)}")


def case_counts(state: NDArray[np.integer]) -> CaseCounts:
    """Count the records per (speed, period) by case state; ``state`` is (n_rec, n_v, n_T)."""
    state = np.asarray(state)
    known = (CASE_DONE, CASE_CENSORED, CASE_FAILED, CASE_UNSAFE_AT_ZERO)
    return CaseCounts(
        n_used=np.sum(state == CASE_DONE, axis=0).astype(np.int64),
        n_censored=np.sum(state == CASE_CENSORED, axis=0).astype(np.int64),
        n_failed=np.sum(state == CASE_FAILED, axis=0).astype(np.int64),
        n_unsafe_at_zero=np.sum(state == CASE_UNSAFE_AT_ZERO, axis=0).astype(np.int64),
        n_pending=np.sum(~np.isin(state, known), axis=0).astype(np.int64),
    )


def used_values(values: NDArray[np.float64], state: NDArray[np.integer]) -> NDArray[np.float64]:
    """The measure values with every case that did not end in a limit (or is non-finite) as NaN.

    ``values`` is (n_rec, n_v, n_T, n_meas), ``state`` (n_rec, n_v, n_T).
    """
    values = np.asarray(values, dtype=np.float64)
    done = np.asarray(state) == CASE_DONE
    out = np.where(done[..., None], values, np.nan)
    out[~np.isfinite(out)] = np.nan
    return out


def cov_table(
    values: NDArray[np.float64],
    state: NDArray[np.integer],
    speeds_kmh: NDArray[np.float64] | list[float],
    periods_s: NDArray[np.float64] | list[float],
    measures: tuple[str, ...] | list[str],
) -> CovTable:
    """COV = std (ddof = 1) / mean over the records whose search ended in a limit.

    Parameters
    ----------
    values
        Measure values at the limit state, shape (n_records, n_speeds, n_periods, n_measures),
        each in its measure's unit.
    state
        Case states, shape (n_records, n_speeds, n_periods), codes ``CASE_*`` of this module.
    speeds_kmh, periods_s, measures
        The grid's axes [km/h], [s] and measure names.

    Returns
    -------
    CovTable
        NaN COV where fewer than two records ended in a limit, or the mean is not positive.
    """
    speeds = np.asarray(speeds_kmh, dtype=np.float64)
    periods = np.asarray(periods_s, dtype=np.float64)
    measures = tuple(measures)
    check_shapes(values, state, speeds, periods, measures)
    x = used_values(values, state)
    n = np.sum(np.isfinite(x), axis=0).astype(np.int64)
    with np.errstate(invalid="ignore", divide="ignore"):
        total = np.nansum(x, axis=0)
        mean = np.where(n > 0, total / np.maximum(n, 1), np.nan)
        dev2 = np.nansum((x - mean[None]) ** 2, axis=0)
        std = np.where(n > 1, np.sqrt(dev2 / np.maximum(n - 1, 1)), np.nan)
        cov = np.where((n > 1) & (mean > 0), std / mean, np.nan)
    return CovTable(
        speeds_kmh=speeds,
        periods_s=periods,
        measures=measures,
        cov=cov,
        mean=mean,
        std=std,
        n_values=n,
        counts=case_counts(state),
    )


def within_record_cov(
    realization_values: NDArray[np.float64], realization_state: NDArray[np.integer]
) -> NDArray[np.float64]:
    """The mean over records of each record's COV over its realizations (ddof 1).

    Parameters
    ----------
    realization_values
        (n_rec, n_v, n_T, K, n_meas) limit-state values of every realization.
    realization_state
        (n_rec, n_v, n_T, K) their states; only realizations that ended in a limit take part.

    Returns
    -------
    (n_v, n_T, n_meas) array; NaN where no record has two realizations with a limit.
    """
    x = np.asarray(realization_values, dtype=np.float64)
    done = np.asarray(realization_state) == CASE_DONE
    x = np.where(done[..., None] & np.isfinite(x), x, np.nan)
    n = np.sum(np.isfinite(x), axis=3)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.nansum(x, axis=3) / n
        var = np.nansum((x - mean[:, :, :, None, :]) ** 2, axis=3) / (n - 1)
        cov = np.where((n > 1) & (mean > 0), np.sqrt(var) / mean, np.nan)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(cov, axis=0)


def noise_dominated(
    between_cov: NDArray[np.float64], within_cov: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Where a measure's between-record COV does not exceed its within-record COV over the
    realizations (both defined): its ranking there reads the irregularity's noise."""
    b = np.asarray(between_cov, dtype=np.float64)
    w = np.asarray(within_cov, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return np.isfinite(b) & np.isfinite(w) & (b <= w)
