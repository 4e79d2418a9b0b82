"""How sure the ranking is: bootstrap intervals of the COVs, the chance of ranking first, ties.

The sampling unit is the **record**: a study's records are a sample of the earthquakes a bridge
may see, so every resample draws the records with replacement (the same draw for every speed,
period and measure: a record's limit states move together) and recomputes every COV from the
drawn records' limit-state values (censored and failed cases stay out, as in :mod:`.cov`).

* **Intervals** (``cov_ci``): bias-corrected and accelerated (BCa, Efron 1987; the acceleration
  from the leave-one-record-out jackknife) at 90 % by default. The sample COV of a few records
  is biased low and its sampling distribution is skewed; the plain percentile interval then
  covers the true COV less often than it says (tests/test_bootstrap.py measures both on normal
  samples of known COV). Where BCa is undefined (fewer than 3 records, or every resample equal)
  the percentile interval is reported.
* **Chance of ranking first** (``p_best``): the fraction of resamples in which a measure has the
  smallest COV at that (speed, period); a resample where several measures share the smallest
  COV gives each an equal share, so two identical measures get 0.5 each. ``p_best_period``: the
  same on the mean COV over speeds (the ranking's key). Resamples in which no measure has a COV
  (fewer than two of the drawn records with a limit there) do not count.
* **Ties** (``ties``, ``ties_period``): the winner is the measure with the smallest observed COV;
  another measure is **tied** with it when its COV is at or below the winner's in at least
  ``tie_fraction`` (5 %) of the resamples, i.e. the paired 90 % interval of
  COV(measure) − COV(winner) reaches zero. The tie list starts with the winner; a list of one is
  a clear winner.
* **Bands** (``band_p_best``): for each recommended band, the fraction of resamples in which its
  measure has the smallest mean over the band's periods of the mean COV over speeds.

* **Too few records** (``too_few``, ``too_few_period``): with fewer than :data:`MIN_RECORDS`
  records with a limit in a (speed, period) cell, its resamples are too few and too alike to say
  anything (two records give only three distinct resamples, four give 35): the cell gets no
  interval (NaN), no chance of ranking first (NaN) and no winner or tie (docs/reduce.md). A period
  is too few for the ranking over speeds when any of its speeds is.

Resamples are drawn by ``numpy.random.default_rng(seed)``: the same seed gives the same numbers.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr, ndtri
from scipy.stats import t as student_t

DEFAULT_RESAMPLES = 2000
DEFAULT_CONFIDENCE = 0.90
DEFAULT_TIE_FRACTION = 0.05
MIN_RECORDS = 5
"""Fewest records with a limit for an interval, a chance of ranking first or a winner: n records
give C(2n-1, n) distinct resamples (5 give 126, 4 only 35, 2 only 3)."""
_CHUNK = 64  # resamples computed at once (memory: CHUNK × n_records × cells)


@dataclass(frozen=True)
class CovBootstrap:
    """Bootstrap results over records (see the module docstring).

    Shapes: ``cov_ci`` (n_speeds, n_periods, n_measures, 2); ``p_best`` and ``tied``
    (n_speeds, n_periods, n_measures); ``p_best_period`` and ``tied_period``
    (n_periods, n_measures); ``band_p_best`` one value per band given.
    """

    n_resamples: int
    seed: int
    confidence: float
    method: str
    tie_fraction: float
    measures: tuple[str, ...]
    cov_ci: NDArray[np.float64]
    p_best: NDArray[np.float64]
    tied: NDArray[np.bool_]
    p_best_period: NDArray[np.float64]
    tied_period: NDArray[np.bool_]
    band_p_best: tuple[float, ...]
    winner: NDArray[np.int64]
    """Index of the measure with the smallest observed COV per (speed, period)."""
    winner_period: NDArray[np.int64]
    """... per period, by mean COV over speeds."""
    too_few: NDArray[np.bool_]
    """(n_speeds, n_periods): fewer than ``min_records`` records with a limit there (no interval,
    no chance of ranking first, no winner)."""
    too_few_period: NDArray[np.bool_]
    """(n_periods,): too few records at some speed of that period."""
    min_records: int = MIN_RECORDS

    def ties(self, k: int, j: int | None = None) -> list[str]:
        """The measures not distinguishable from the best at period index k (over speeds, or
        at speed index j): the best (smallest observed COV) first, then the tied ones by
        their chance of ranking first; empty where no measure has a COV."""
        if j is None:
            tied, p, w = self.tied_period[k], self.p_best_period[k], int(self.winner_period[k])
        else:
            tied, p, w = self.tied[j, k], self.p_best[j, k], int(self.winner[j, k])
        if not tied[w]:
            return []
        others = [i for i in range(len(self.measures)) if tied[i] and i != w]
        others.sort(key=lambda i: -p[i])
        return [self.measures[i] for i in [w, *others]]


def _cov(x: NDArray[np.float64], w: NDArray[np.float64]) -> NDArray[np.float64]:
    """Weighted COV (ddof 1 with frequency weights) over axis 1 of x (B, n_rec, cells); NaN
    values carry no weight."""
    ok = np.isfinite(x)
    ww = np.where(ok, w[:, :, None], 0.0)
    xv = np.where(ok, x, 0.0)
    n = ww.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = (ww * xv).sum(axis=1) / n
        var = (ww * (xv - mean[:, None, :]) ** 2).sum(axis=1) / (n - 1.0)
        cov = np.sqrt(var) / mean
    return np.where((n > 1.5) & (mean > 0), cov, np.nan)


def _observed_cov(x: NDArray[np.float64]) -> NDArray[np.float64]:
    return _cov(x[None], np.ones((1, x.shape[0])))[0]


def _jackknife_acceleration(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """BCa acceleration per cell from the leave-one-record-out COVs (records without a value in
    a cell are not left out there)."""
    n_rec = x.shape[0]
    w = np.ones((n_rec, n_rec)) - np.eye(n_rec)
    jack = _cov(np.broadcast_to(x, (n_rec,) + x.shape), w)  # (n_rec, cells)
    used = np.isfinite(x) & np.isfinite(jack)
    jm = np.where(used, jack, 0.0)
    cnt = used.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = jm.sum(axis=0) / cnt
        d = np.where(used, mean[None] - jack, 0.0)
        num = (d**3).sum(axis=0)
        den = 6.0 * ((d**2).sum(axis=0)) ** 1.5
        a = np.where(den > 0, num / den, 0.0)
    return np.where(cnt >= 3, a, np.nan)


def _bca_interval(
    boot: NDArray[np.float64],
    observed: NDArray[np.float64],
    accel: NDArray[np.float64],
    confidence: float,
    n_used: NDArray[np.int64],
) -> NDArray[np.float64]:
    """(cells, 2) BCa interval from the bootstrap replicates boot (B, cells); percentile where
    BCa is undefined."""
    alpha = 0.5 * (1.0 - confidence)
    finite = np.isfinite(boot)
    nb = finite.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        below = np.where(finite, boot < observed[None], False).sum(axis=0)
        equal = np.where(finite, boot == observed[None], False).sum(axis=0)
        frac = (below + 0.5 * equal) / nb
    out = np.full(observed.shape + (2,), np.nan)
    for c in range(observed.size):
        b = boot[finite[:, c], c]
        if b.size < 2 or not math.isfinite(float(observed[c])):
            continue
        # Hesterberg's expansion for small samples: z_α → √(n/(n−1))·t_{α, n−1}
        n = int(n_used[c])
        if n < 2:
            continue
        z_hi = math.sqrt(n / (n - 1.0)) * float(student_t.ppf(1.0 - alpha, n - 1))
        z_lo = -z_hi
        lo_q, hi_q = float(ndtr(z_lo)), float(ndtr(z_hi))
        a = float(accel[c])
        f = float(frac[c])
        if math.isfinite(a) and 0.0 < f < 1.0 and np.ptp(b) > 0:
            z0 = float(ndtri(f))
            lo_q = float(ndtr(z0 + (z0 + z_lo) / (1.0 - a * (z0 + z_lo))))
            hi_q = float(ndtr(z0 + (z0 + z_hi) / (1.0 - a * (z0 + z_hi))))
        out[c] = np.quantile(b, [lo_q, hi_q])
    return out


def _best_shares(c: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per row of c (..., n_measures): 1/k for each of the k measures with the smallest COV
    (relative tolerance 1e-12), 0 for the others; all 0 where no measure has a COV."""
    key = np.where(np.isfinite(c), c, np.inf)
    m = key.min(axis=-1, keepdims=True)
    best = np.isfinite(m) & (key <= m * (1.0 + 1e-12) + 1e-300)
    k = best.sum(axis=-1, keepdims=True)
    return np.where(k > 0, best / np.maximum(k, 1), 0.0)


def bootstrap_cov(
    values: NDArray[np.float64],
    measures: Sequence[str],
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = 0,
    confidence: float = DEFAULT_CONFIDENCE,
    tie_fraction: float = DEFAULT_TIE_FRACTION,
    bands: Sequence[tuple[Sequence[int], str]] = (),
) -> CovBootstrap:
    """Bootstrap the COV table over records.

    Parameters
    ----------
    values
        The limit-state values that take part, (n_records, n_speeds, n_periods, n_measures), NaN
        for cases without a limit (``StudyReduction.used_values``).
    measures
        The measure names (last axis).
    n_resamples, seed, confidence, tie_fraction
        Resamples (>= 1), the generator's seed, the interval's level, the tie rule's fraction.
    bands
        (period indices, measure) of each recommended band, for ``band_p_best``.
    """
    x = np.asarray(values, dtype=np.float64)
    if x.ndim != 4 or x.shape[3] != len(measures):
        raise ValueError(f"values must be (n_rec, n_v, n_T, {len(measures)}), got {x.shape}")
    if n_resamples < 1:
        raise ValueError(f"n_resamples = {n_resamples}: expected >= 1")
    n_rec, n_v, n_t, n_m = x.shape
    cells = x.reshape(n_rec, -1)
    observed = _observed_cov(cells)
    rng = np.random.default_rng(seed)
    boot = np.empty((n_resamples, cells.shape[1]))
    p_best = np.zeros((n_v, n_t, n_m))
    p_best_period = np.zeros((n_t, n_m))
    obs4 = observed.reshape(n_v, n_t, n_m)
    winner = np.argmin(np.where(np.isfinite(obs4), obs4, np.inf), axis=2)  # (n_v, n_t)
    obs_mean = np.where(np.all(np.isfinite(obs4), axis=0), obs4.mean(axis=0), np.nan)
    winner_p = np.argmin(np.where(np.isfinite(obs_mean), obs_mean, np.inf), axis=1)  # (n_t,)
    at_or_below = np.zeros((n_v, n_t, n_m))
    at_or_below_p = np.zeros((n_t, n_m))
    band_hits = np.zeros(len(bands))
    valid = np.zeros((n_v, n_t))  # resamples in which some measure has a COV
    valid_p = np.zeros(n_t)
    valid_band = np.zeros(len(bands))
    band_idx = [(list(ks), list(measures).index(m)) for ks, m in bands]
    for start in range(0, n_resamples, _CHUNK):
        stop = min(n_resamples, start + _CHUNK)
        draws = rng.integers(0, n_rec, size=(stop - start, n_rec))
        w = np.zeros((stop - start, n_rec))
        np.add.at(w, (np.arange(stop - start)[:, None], draws), 1.0)
        c = _cov(np.broadcast_to(cells, (stop - start,) + cells.shape), w)
        boot[start:stop] = c
        c4 = c.reshape(stop - start, n_v, n_t, n_m)
        shares = _best_shares(c4)
        p_best += shares.sum(axis=0)
        valid += shares.sum(axis=3).sum(axis=0)
        win = np.take_along_axis(c4, winner[None, :, :, None], axis=3)
        at_or_below += (c4 <= win * (1.0 + 1e-12)).sum(axis=0)
        cm = np.where(np.all(np.isfinite(c4), axis=1), c4.mean(axis=1), np.nan)  # (b, n_t, n_m)
        shares_p = _best_shares(cm)
        p_best_period += shares_p.sum(axis=0)
        valid_p += shares_p.sum(axis=2).sum(axis=0)
        win_p = np.take_along_axis(cm, winner_p[None, :, None], axis=2)
        at_or_below_p += (cm <= win_p * (1.0 + 1e-12)).sum(axis=0)
        for b_i, (ks, i) in enumerate(band_idx):
            with np.errstate(invalid="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                band_mean = np.nanmean(cm[:, ks, :], axis=1)
            sb = _best_shares(band_mean)
            band_hits[b_i] += sb[:, i].sum()
            valid_band[b_i] += sb.sum()
    accel = _jackknife_acceleration(cells)
    n_used = np.isfinite(cells).sum(axis=0)
    ci = _bca_interval(boot, observed, accel, confidence, n_used).reshape(n_v, n_t, n_m, 2)
    vd = np.maximum(valid, 1.0)[..., None]
    vp = np.maximum(valid_p, 1.0)[:, None]
    has = np.isfinite(obs4)
    tied = has & (at_or_below / vd >= tie_fraction)
    has_p = np.isfinite(obs_mean)
    tied_p = has_p & (at_or_below_p / vp >= tie_fraction)
    p_cell = p_best / vd
    p_period = p_best_period / vp
    # too few records with a limit: no interval, no chance of ranking first, no winner
    n_cell = n_used.reshape(n_v, n_t, n_m).max(axis=2)  # records with a limit per (speed, period)
    few = n_cell < MIN_RECORDS
    few_p = few.any(axis=0)
    if few.any():
        ci = np.where((n_used.reshape(n_v, n_t, n_m) < MIN_RECORDS)[..., None], np.nan, ci)
        p_cell = np.where(few[..., None], np.nan, p_cell)
        tied = tied & ~few[..., None]
        p_period = np.where(few_p[:, None], np.nan, p_period)
        tied_p = tied_p & ~few_p[:, None]
        for b_i, (ks, _) in enumerate(band_idx):
            if few_p[ks].any():
                band_hits[b_i], valid_band[b_i] = 0.0, 0.0
    return CovBootstrap(
        n_resamples=int(n_resamples),
        seed=int(seed),
        confidence=float(confidence),
        method="BCa (record resampling; percentile where BCa is undefined)",
        tie_fraction=float(tie_fraction),
        measures=tuple(measures),
        cov_ci=ci,
        p_best=p_cell,
        tied=tied,
        p_best_period=p_period,
        tied_period=tied_p,
        band_p_best=tuple(
            float(h / v) if v > 0 else math.nan for h, v in zip(band_hits, valid_band, strict=True)
        ),
        winner=winner.astype(np.int64),
        winner_period=winner_p.astype(np.int64),
        too_few=few,
        too_few_period=few_p,
    )


@dataclass(frozen=True)
class DerailmentProbability:
    """P(derailment | value) from the lognormal fit of the limit-state values over records.

    ``p`` uses θ and β (ddof 1) of the governing speed, each interpolated linearly between the
    two studied periods around the query, as the limit table does; ``ci90`` is the 90 % percentile
    interval of the same probability over record resamples (the same draw at both periods)."""

    p: float
    ci90: tuple[float, float]
    theta: float
    beta: float
    n_resamples: int


def derailment_probability(
    values: NDArray[np.float64],
    speed_index: int,
    period_indices: tuple[int, int],
    weight: float,
    measure_index: int,
    value: float,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = 0,
) -> DerailmentProbability:
    """P(derailment | measure = ``value``) with its record-bootstrap interval.

    Parameters
    ----------
    values
        ``StudyReduction.used_values`` (n_records, n_speeds, n_periods, n_measures).
    speed_index, period_indices, weight
        The governing speed, the studied periods below and above the query and the query's
        interpolation weight between them (0: the lower one).
    measure_index, value
        The measure and the designer's value of it.
    """
    x = np.asarray(values, dtype=np.float64)[:, speed_index, list(period_indices), measure_index]

    def prob(lx: NDArray[np.float64], w: NDArray[np.float64]) -> NDArray[np.float64]:
        # lx: (n_rec, 2) log values (NaN: not used); w: (B, n_rec) frequency weights
        ok = np.isfinite(lx)
        ww = np.where(ok[None], w[:, :, None], 0.0)
        lv = np.where(ok, lx, 0.0)
        n = ww.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = (ww * lv[None]).sum(axis=1) / n
            sd = np.sqrt((ww * (lv[None] - mean[:, None, :]) ** 2).sum(axis=1) / (n - 1.0))
            theta = (1.0 - weight) * np.exp(mean[:, 0]) + weight * np.exp(mean[:, 1])
            beta = (1.0 - weight) * sd[:, 0] + weight * sd[:, 1]
            z = (
                (math.log(value) - np.log(theta)) / beta
                if value > 0
                else np.full(theta.shape, -np.inf)
            )
            p = ndtr(z)
        bad = (n < 1.5).any(axis=1) | ~(beta > 0)
        return np.where(bad, np.nan, p)

    with np.errstate(invalid="ignore", divide="ignore"):
        lx = np.where(np.isfinite(x) & (x > 0), np.log(np.where(x > 0, x, 1.0)), np.nan)
    n_rec = lx.shape[0]
    p_obs = float(prob(lx, np.ones((1, n_rec)))[0])
    rng = np.random.default_rng(seed)
    out = []
    for start in range(0, n_resamples, _CHUNK):
        b = min(n_resamples, start + _CHUNK) - start
        draws = rng.integers(0, n_rec, size=(b, n_rec))
        w = np.zeros((b, n_rec))
        np.add.at(w, (np.arange(b)[:, None], draws), 1.0)
        out.append(prob(lx, w))
    boot = np.concatenate(out) if out else np.zeros(0)
    boot = boot[np.isfinite(boot)]
    ci = (
        (float(np.quantile(boot, 0.05)), float(np.quantile(boot, 0.95)))
        if boot.size
        else (math.nan, math.nan)
    )
    with np.errstate(invalid="ignore"):
        mean_l = np.nanmean(lx, axis=0)
        sd_l = np.nanstd(lx, axis=0, ddof=1)
    theta = float((1.0 - weight) * np.exp(mean_l[0]) + weight * np.exp(mean_l[1]))
    beta = float((1.0 - weight) * sd_l[0] + weight * sd_l[1])
    return DerailmentProbability(
        p=p_obs, ci90=ci, theta=theta, beta=beta, n_resamples=int(n_resamples)
    )
