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
* **Ties within noise** (``ties``, ``ties_period``; DESIGN §1.5): the winner is the measure with
  the smallest observed COV; for every measure the paired bootstrap gives the two-sided
  interval (``diff_ci``, ``diff_ci_period``) of COV(measure) − COV(winner), both COVs from the
  same resampled records: the percentile interval of the resampled differences, two-sided
  90 % (``tie_fraction`` = 5 % in each tail, with the small-sample expansion of the COV
  intervals: :func:`expanded_tail`; without it the interval calls equal measures different
  too often, about 12 % instead of 10 % at 44 records). A measure
  is **tied** with the winner (a *tie within noise*) when that interval holds zero; it is
  *worse* when the interval lies above zero (and *better*, which the observed order makes rare,
  when below; see :mod:`.paired`). The tie list starts with the winner (its own difference is
  zero); a list of one is a clear winner.
* **Bands** (``band_p_best``, ``band_p_best_all``, ``band_diff_ci``, ``band_tied``): for each
  recommended band, the fraction of resamples in which each measure has the smallest mean over
  the band's periods of the mean COV over speeds, and the paired 90 % interval of that band
  statistic's difference from the band's measure (the *leader*): the measures whose interval
  holds zero tie with the leader within noise (:meth:`CovBootstrap.band_ties`).
* **Realizations** (``realizations``: a :class:`RealizationSample`, studies with K > 1): a
  record's value is the measure of the realization whose limit is at the study's quantile of its
  K limits (the median; :func:`railquake_cli.study.case.run_case`). Then every resample also
  draws, for each drawn record, K of its realizations with replacement (one draw per drawn
  record, shared by all its speeds, periods and measures, since realization k is one track
  sample for the whole study) and takes that record's value in each case as the measure of the
  realization at the same quantile of the *drawn* realizations' limits (same ordering rule as
  the engine; a drawn realization that is censored or unsafe at zero leaves the case out of
  that resample, as the case would be left out). The record draws come from
  ``default_rng(seed)`` exactly as without realizations; the realization draws from a second
  generator ``default_rng((seed, 1))``, so a study whose realizations are identical gives
  exactly the numbers of the same study without realizations.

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
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr, ndtri
from scipy.stats import t as student_t

from railquake_cli.reduce.fragility import fit_lognormal
from railquake_cli.results.schema import CASE_CENSORED, CASE_DONE, CASE_UNSAFE_AT_ZERO

DEFAULT_RESAMPLES = 2000
DEFAULT_CONFIDENCE = 0.90
DEFAULT_TIE_FRACTION = 0.05
"""Each tail of the paired difference's interval: 0.05 makes it the two-sided 90 % interval."""
MIN_RECORDS = 5
"""Fewest records with a limit for an interval, a chance of ranking first or a winner: n records
give C(2n-1, n) distinct resamples (5 give 126, 4 only 35, 2 only 3)."""
ZERO_TOL = 1e-12
"""A difference of COVs within this of zero counts as zero (round-off of identical measures)."""
_CHUNK = 64  # resamples computed at once (memory: CHUNK × n_records × cells)
_REALIZATION_STREAM = 1  # the realization draws' generator: default_rng((seed, 1))


@dataclass(frozen=True)
class RealizationSample:
    """Every realization of every case, for resampling the realizations within records.

    Shapes: ``measures`` (n_records, *cases, K, n_measures), ``limit_pga_g`` and ``state``
    (n_records, *cases, K), where *cases* is the case grid (speeds, periods) and the measures are
    those of the values bootstrapped beside it, in the same order. ``quantile`` is the study's
    ``search.realization_quantile`` (0.5: the median realization); the realization at position
    ⌊q·(K−1)⌋ of the limits sorted (unsafe at zero as 0, ties by realization index) is the one
    whose measures are the case's value, as in :func:`railquake_cli.study.case.run_case`.
    """

    measures: NDArray[np.float64]
    limit_pga_g: NDArray[np.float64]
    state: NDArray[np.integer]
    quantile: float = 0.5

    def __post_init__(self) -> None:
        m, lim, st = np.shape(self.measures), np.shape(self.limit_pga_g), np.shape(self.state)
        if len(lim) < 2 or st != lim or m[:-1] != lim:
            raise ValueError(
                f"realizations: measures {m}, limits {lim} and states {st} must be "
                "(n_rec, *cases, K, n_meas), (n_rec, *cases, K) and (n_rec, *cases, K)"
            )
        if not 0.0 <= self.quantile <= 1.0:
            raise ValueError(f"realizations: quantile {self.quantile} outside [0, 1]")

    @property
    def k(self) -> int:
        """Realizations per case (K)."""
        return int(np.shape(self.state)[-1])

    def take_measures(self, indices: Sequence[int]) -> RealizationSample:
        """The same realizations with the measures ``indices`` only (last axis, in that order)."""
        return RealizationSample(
            measures=np.asarray(self.measures)[..., list(indices)],
            limit_pga_g=self.limit_pga_g,
            state=self.state,
            quantile=self.quantile,
        )

    def take_cases(self, axis: int, indices: Sequence[int]) -> RealizationSample:
        """The same realizations on some of the cases along case axis ``axis`` (0: speeds)."""
        ax = 1 + axis
        idx = list(indices)
        return RealizationSample(
            measures=np.take(np.asarray(self.measures), idx, axis=ax),
            limit_pga_g=np.take(np.asarray(self.limit_pga_g), idx, axis=ax),
            state=np.take(np.asarray(self.state), idx, axis=ax),
            quantile=self.quantile,
        )


@dataclass(frozen=True)
class CovBootstrap:
    """Bootstrap results over records (see the module docstring).

    Shapes: ``cov_ci`` and ``diff_ci`` (n_speeds, n_periods, n_measures, 2); ``p_best`` and
    ``tied`` (n_speeds, n_periods, n_measures); ``p_best_period`` and ``tied_period``
    (n_periods, n_measures); ``diff_ci_period`` (n_periods, n_measures, 2); ``band_p_best`` one
    value per band given; ``band_p_best_all`` and ``band_tied`` (n_bands, n_measures);
    ``band_diff_ci`` (n_bands, n_measures, 2).
    """

    n_resamples: int
    seed: int
    confidence: float
    method: str
    tie_fraction: float
    """Each tail of the paired difference's interval (two-sided level 1 − 2·tie_fraction)."""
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
    diff_ci: NDArray[np.float64] | None = None
    """Paired interval of COV(measure) − COV(winner) per (speed, period)."""
    diff_ci_period: NDArray[np.float64] | None = None
    """... of the mean COV over speeds, per period."""
    band_leader: tuple[int, ...] = ()
    """Index of each band's measure."""
    band_p_best_all: NDArray[np.float64] | None = None
    band_diff_ci: NDArray[np.float64] | None = None
    """Paired interval of band statistic(measure) − band statistic(band's measure)."""
    band_tied: NDArray[np.bool_] | None = None
    realizations: int = 1
    """K of the realizations resampled within records (1: none)."""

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

    def band_ties(self, b: int) -> list[str]:
        """The measures that tie within noise with band b's measure over the band's periods:
        the band's measure first, then the tied ones by their chance of having the smallest
        band statistic; empty where the band has too few records."""
        if self.band_tied is None or self.band_p_best_all is None or not self.band_leader:
            return []
        tied, p, w = self.band_tied[b], self.band_p_best_all[b], self.band_leader[b]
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


def observed_cov(x: NDArray[np.float64]) -> NDArray[np.float64]:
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


class _Realized:
    """A :class:`RealizationSample` flattened to (n_rec, G cases, K[, n_meas]) with the keys of
    the realization ordering, for drawing the resampled records' values."""

    def __init__(self, sample: RealizationSample, n_rec: int, n_cells: int) -> None:
        meas = np.asarray(sample.measures, dtype=np.float64)
        k, n_m = sample.k, int(meas.shape[-1])
        if meas.shape[0] != n_rec:
            raise ValueError(f"realizations: {meas.shape[0]} records, the values have {n_rec}")
        g = int(np.prod(meas.shape[1:-2], dtype=np.int64))
        if g * n_m != n_cells:
            raise ValueError(
                f"realizations: {g} cases × {n_m} measures do not match the values' {n_cells} cells"
            )
        st = np.asarray(sample.state).reshape(n_rec, g, k)
        lim = np.asarray(sample.limit_pga_g, dtype=np.float64).reshape(n_rec, g, k)
        self.meas = meas.reshape(n_rec, g, k, n_m)
        # the engine's order: by limit, a case unsafe at zero as 0 (a censored one: its bound)
        self.key = np.where(st == CASE_UNSAFE_AT_ZERO, 0.0, np.where(np.isfinite(lim), lim, np.inf))
        self.done: NDArray[np.bool_] = np.asarray(st == CASE_DONE)
        # a case with a failed (or unfinished) realization is failed: never used
        finished = np.isin(st, (CASE_DONE, CASE_CENSORED, CASE_UNSAFE_AT_ZERO))
        self.eligible: NDArray[np.bool_] = np.asarray(finished.all(axis=2))
        self.k, self.g, self.n_m = k, g, n_m
        self.pos = int(math.floor(sample.quantile * (k - 1) + 1e-12))

    def values(self, draws: NDArray[np.int64], rdraws: NDArray[np.int64]) -> NDArray[np.float64]:
        """(b, n_rec, cells) values of the drawn records ``draws`` (b, n_rec), each with the
        drawn realizations ``rdraws`` (b, n_rec, K): the measures of the realization at the
        quantile of the drawn realizations' limits; NaN where that one has no limit."""
        b, s = draws.shape
        g = np.arange(self.g)
        rk = np.sort(rdraws, axis=2)[:, :, None, :]  # ties of the limit by realization index
        keys = self.key[draws[:, :, None, None], g[None, None, :, None], rk]  # (b, s, G, K)
        at = np.argsort(keys, axis=3, kind="stable")[..., self.pos : self.pos + 1]
        chosen = np.take_along_axis(np.broadcast_to(rk, keys.shape), at, axis=3)[..., 0]
        r2, g2 = draws[:, :, None], g[None, None, :]
        ok = self.done[r2, g2, chosen] & self.eligible[r2, g2]
        x = self.meas[r2, g2, chosen]  # (b, s, G, n_m)
        x = np.where(ok[..., None] & np.isfinite(x), x, np.nan)
        return x.reshape(b, s, self.g * self.n_m)

    def observed(self) -> NDArray[np.float64]:
        """(n_rec, cells): every record with its own K realizations (the stored values)."""
        n_rec = self.meas.shape[0]
        draws = np.arange(n_rec)[None, :]
        rdraws = np.broadcast_to(np.arange(self.k), (1, n_rec, self.k))
        return self.values(draws, np.ascontiguousarray(rdraws))[0]


def median_realization_values(sample: RealizationSample) -> NDArray[np.float64]:
    """(n_rec, *cases, n_meas): each case's value by the realization rule of
    :class:`RealizationSample` on its own K realizations (NaN where that realization has no
    limit, or a realization failed): what the results file stores as the case's values."""
    meas = np.asarray(sample.measures)
    n_rec = meas.shape[0]
    cells = int(np.prod(meas.shape[1:-2], dtype=np.int64)) * int(meas.shape[-1])
    out = _Realized(sample, n_rec, cells).observed()
    return out.reshape(meas.shape[:-2] + meas.shape[-1:])


def _record_weights(draws: NDArray[np.int64], n_rec: int) -> NDArray[np.float64]:
    w = np.zeros((draws.shape[0], n_rec))
    np.add.at(w, (np.arange(draws.shape[0])[:, None], draws), 1.0)
    return w


def resampled_covs(
    cells: NDArray[np.float64],
    n_resamples: int,
    seed: int,
    realizations: RealizationSample | None = None,
    generator: np.random.Generator | None = None,
) -> Iterator[NDArray[np.float64]]:
    """The COV of every cell of ``cells`` (n_rec, n_cells) in each record resample, in chunks of
    (b, n_cells): records drawn with replacement by ``default_rng(seed)`` (or ``generator``),
    the same draw for every cell; with ``realizations`` (cases × measures = the cells, in that
    order) also the realizations within each drawn record, by ``default_rng((seed, 1))``."""
    x = np.asarray(cells, dtype=np.float64)
    n_rec = x.shape[0]
    rng = generator if generator is not None else np.random.default_rng(seed)
    real = None if realizations is None else _Realized(realizations, n_rec, x.shape[1])
    rng_r = np.random.default_rng((seed, _REALIZATION_STREAM)) if real is not None else None
    for start in range(0, n_resamples, _CHUNK):
        b = min(n_resamples, start + _CHUNK) - start
        draws = rng.integers(0, n_rec, size=(b, n_rec))
        if real is None or rng_r is None:
            yield _cov(np.broadcast_to(x, (b,) + x.shape), _record_weights(draws, n_rec))
        else:
            rdraws = rng_r.integers(0, real.k, size=(b, n_rec, real.k))
            yield _cov(real.values(draws, rdraws), np.ones((b, n_rec)))


def expanded_tail(tail: float, n: int) -> float:
    """The quantile level that replaces ``tail`` for a statistic of ``n`` records: Hesterberg's
    small-sample expansion z → √(n/(n−1))·t_{n−1} (as the COV intervals use). The plain
    percentile interval of a paired COV difference calls two measures of equal true COV
    different in about 12 % of samples of 44 records at the nominal 10 %; expanded, about
    11 % (docs/reduce.md)."""
    if n < 2:
        return math.nan
    z = math.sqrt(n / (n - 1.0)) * float(student_t.ppf(1.0 - tail, n - 1))
    return float(ndtr(-z))


def difference_interval(
    d: NDArray[np.float64], tail: float, n_records: NDArray[np.integer] | int
) -> NDArray[np.float64]:
    """(..., 2) percentile interval over axis 0 of resampled differences ``d`` (B, ...): the
    quantiles at :func:`expanded_tail` (``tail``, the cell's ``n_records``) and one minus it;
    NaN resamples left out (NaN where none is finite or fewer than 2 records)."""
    x = np.asarray(d, dtype=np.float64)
    n = np.broadcast_to(np.asarray(n_records), x.shape[1:])
    out = np.full(x.shape[1:] + (2,), np.nan)
    for value in np.unique(n):
        lev = expanded_tail(tail, int(value))
        if not math.isfinite(lev):
            continue
        at = n == value
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            q = np.nanquantile(x[:, at], [lev, 1.0 - lev], axis=0)  # (2, cells)
        out[at] = q.T
    return out


def holds_zero(ci: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether intervals ``ci`` (..., 2) hold zero (within :data:`ZERO_TOL`); False for NaN."""
    c = np.asarray(ci, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return (c[..., 0] <= ZERO_TOL) & (c[..., 1] >= -ZERO_TOL)


def bootstrap_cov(
    values: NDArray[np.float64],
    measures: Sequence[str],
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = 0,
    confidence: float = DEFAULT_CONFIDENCE,
    tie_fraction: float = DEFAULT_TIE_FRACTION,
    bands: Sequence[tuple[Sequence[int], str]] = (),
    realizations: RealizationSample | None = None,
) -> CovBootstrap:
    """Bootstrap the COV table over records.

    Parameters
    ----------
    values
        The limit-state values that take part, (n_records, n_speeds, n_periods, n_measures), NaN
        for cases without a limit (``StudyReduction.used_values``).
    measures
        The measure names (last axis).
    n_resamples, seed, confidence
        Resamples (>= 1), the generator's seed, the COV interval's level.
    tie_fraction
        Each tail of the paired difference's interval (0.05: two-sided 90 %): a measure ties
        with the winner when that interval of COV(measure) − COV(winner) holds zero.
    bands
        (period indices, measure) of each recommended band, for ``band_p_best`` and the band's
        ties within noise.
    realizations
        Every case's K realizations (:class:`RealizationSample`, cases (n_speeds, n_periods),
        the measures of ``values``): resampled within each drawn record too.
    """
    x = np.asarray(values, dtype=np.float64)
    if x.ndim != 4 or x.shape[3] != len(measures):
        raise ValueError(f"values must be (n_rec, n_v, n_T, {len(measures)}), got {x.shape}")
    if n_resamples < 1:
        raise ValueError(f"n_resamples = {n_resamples}: expected >= 1")
    if not 0.0 < tie_fraction < 0.5:
        raise ValueError(f"tie_fraction = {tie_fraction}: expected in (0, 0.5)")
    n_rec, n_v, n_t, n_m = x.shape
    if realizations is not None and np.shape(realizations.state)[1:-1] != (n_v, n_t):
        raise ValueError(
            f"realizations have cases {np.shape(realizations.state)[1:-1]}, values {(n_v, n_t)}"
        )
    cells = x.reshape(n_rec, -1)
    observed = observed_cov(cells)
    boot = np.empty((n_resamples, cells.shape[1]))
    boot_p = np.empty((n_resamples, n_t, n_m))  # mean COV over speeds
    p_best = np.zeros((n_v, n_t, n_m))
    p_best_period = np.zeros((n_t, n_m))
    obs4 = observed.reshape(n_v, n_t, n_m)
    winner = np.argmin(np.where(np.isfinite(obs4), obs4, np.inf), axis=2)  # (n_v, n_t)
    obs_mean = np.where(np.all(np.isfinite(obs4), axis=0), obs4.mean(axis=0), np.nan)
    winner_p = np.argmin(np.where(np.isfinite(obs_mean), obs_mean, np.inf), axis=1)  # (n_t,)
    band_idx = [(list(ks), list(measures).index(m)) for ks, m in bands]
    band_stat = np.empty((len(bands), n_resamples, n_m))
    band_shares = np.zeros((len(bands), n_m))
    valid = np.zeros((n_v, n_t))  # resamples in which some measure has a COV
    valid_p = np.zeros(n_t)
    valid_band = np.zeros(len(bands))
    start = 0
    for c in resampled_covs(cells, n_resamples, seed, realizations):
        stop = start + c.shape[0]
        boot[start:stop] = c
        c4 = c.reshape(stop - start, n_v, n_t, n_m)
        shares = _best_shares(c4)
        p_best += shares.sum(axis=0)
        valid += shares.sum(axis=3).sum(axis=0)
        cm = np.where(np.all(np.isfinite(c4), axis=1), c4.mean(axis=1), np.nan)  # (b, n_t, n_m)
        boot_p[start:stop] = cm
        shares_p = _best_shares(cm)
        p_best_period += shares_p.sum(axis=0)
        valid_p += shares_p.sum(axis=2).sum(axis=0)
        for b_i, (ks, _) in enumerate(band_idx):
            with np.errstate(invalid="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                band_mean = np.nanmean(cm[:, ks, :], axis=1)
            band_stat[b_i, start:stop] = band_mean
            sb = _best_shares(band_mean)
            band_shares[b_i] += sb.sum(axis=0)
            valid_band[b_i] += sb.sum()
        start = stop
    accel = _jackknife_acceleration(cells)
    n_used = np.isfinite(cells).sum(axis=0)
    ci = _bca_interval(boot, observed, accel, confidence, n_used).reshape(n_v, n_t, n_m, 2)
    # paired differences from the winner, the same resamples for both
    boot4 = boot.reshape(n_resamples, n_v, n_t, n_m)
    win = np.take_along_axis(boot4, winner[None, :, :, None], axis=3)
    n_cell = n_used.reshape(n_v, n_t, n_m).max(axis=2)  # records with a limit per (speed, period)
    diff = difference_interval(boot4 - win, tie_fraction, n_cell[..., None])  # (n_v, n_t, n_m, 2)
    win_p = np.take_along_axis(boot_p, winner_p[None, :, None], axis=2)
    n_period = n_cell.min(axis=0)  # records with a limit at every speed of the period
    diff_p = difference_interval(boot_p - win_p, tie_fraction, n_period[:, None])  # (n_t, n_m, 2)
    band_diff = np.full((len(bands), n_m, 2), np.nan)
    for b_i, (ks, i) in enumerate(band_idx):
        band_diff[b_i] = difference_interval(
            band_stat[b_i] - band_stat[b_i][:, i : i + 1], tie_fraction, int(n_period[ks].min())
        )
    vd = np.maximum(valid, 1.0)[..., None]
    vp = np.maximum(valid_p, 1.0)[:, None]
    has = np.isfinite(obs4)
    tied = has & holds_zero(diff)
    has_p = np.isfinite(obs_mean)
    tied_p = has_p & holds_zero(diff_p)
    band_tied = holds_zero(band_diff)
    p_cell = p_best / vd
    p_period = p_best_period / vp
    with np.errstate(invalid="ignore", divide="ignore"):
        p_band = np.where(valid_band[:, None] > 0, band_shares / valid_band[:, None], np.nan)
    # too few records with a limit: no interval, no chance of ranking first, no winner
    few = n_cell < MIN_RECORDS
    few_p = few.any(axis=0)
    if few.any():
        ci = np.where((n_used.reshape(n_v, n_t, n_m) < MIN_RECORDS)[..., None], np.nan, ci)
        diff = np.where(few[..., None, None], np.nan, diff)
        diff_p = np.where(few_p[:, None, None], np.nan, diff_p)
        p_cell = np.where(few[..., None], np.nan, p_cell)
        tied = tied & ~few[..., None]
        p_period = np.where(few_p[:, None], np.nan, p_period)
        tied_p = tied_p & ~few_p[:, None]
        for b_i, (ks, _) in enumerate(band_idx):
            if few_p[ks].any():
                p_band[b_i] = np.nan
                band_diff[b_i] = np.nan
                band_tied[b_i] = False
    method = "BCa (record resampling; percentile where BCa is undefined)"
    k_real = 1 if realizations is None else realizations.k
    if k_real > 1:
        method = (
            f"BCa (record resampling, {k_real} realizations resampled within each record; "
            "percentile where BCa is undefined)"
        )
    return CovBootstrap(
        n_resamples=int(n_resamples),
        seed=int(seed),
        confidence=float(confidence),
        method=method,
        tie_fraction=float(tie_fraction),
        measures=tuple(measures),
        cov_ci=ci,
        p_best=p_cell,
        tied=tied,
        p_best_period=p_period,
        tied_period=tied_p,
        band_p_best=tuple(float(p_band[b_i, i]) for b_i, (_, i) in enumerate(band_idx)),
        winner=winner.astype(np.int64),
        winner_period=winner_p.astype(np.int64),
        too_few=few,
        too_few_period=few_p,
        diff_ci=diff,
        diff_ci_period=diff_p,
        band_leader=tuple(i for _, i in band_idx),
        band_p_best_all=p_band,
        band_diff_ci=band_diff,
        band_tied=band_tied,
        realizations=int(k_real),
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
    n_records: tuple[int, int] = (0, 0)
    """Records with a limit-state value at the two periods (the fit needs two at each)."""
    reason: str = ""
    """Why ``p``, ``theta`` and ``beta`` are NaN, in words (empty when they are numbers)."""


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
    # θ and β by the limit table's rule (reduce.fragility): NaN where fewer than two records
    # have a value, said in `reason` (numpy's ddof=1 deviation of one value warns instead)
    fit = fit_lognormal(np.where(np.isfinite(lx), x, np.nan))
    theta = float((1.0 - weight) * fit.theta[0] + weight * fit.theta[1])
    beta = float((1.0 - weight) * fit.beta[0] + weight * fit.beta[1])
    counts = (int(fit.n[0]), int(fit.n[1]))
    reason = ""
    if min(counts) < 2:
        reason = (
            f"{min(counts)} record(s) with a limit-state value, the lognormal fit needs 2: no "
            "theta, beta or probability"
        )
    elif not math.isfinite(p_obs):
        reason = "the records' limit-state values do not spread (beta 0): no probability"
    return DerailmentProbability(
        p=p_obs,
        ci90=ci,
        theta=theta,
        beta=beta,
        n_resamples=int(n_resamples),
        n_records=counts,
        reason=reason,
    )
