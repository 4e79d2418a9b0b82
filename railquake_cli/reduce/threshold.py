"""The train's threshold spectra (``rq threshold``): each measure's value at the limit against
the frequency of a synthetic input, and its scatter over a band of frequencies.

For a narrow-band ground motion the bridge is only a filter, so a measure's value at the limit,
as a function of the input's frequency, is the train's *threshold spectrum* in that measure: a
measure whose threshold is flat over the frequencies an earthquake's track record carries
predicts derailment whatever the record's frequency content. Per speed, each measure's

    COV = s / m   (s: sample standard deviation, ddof = 1; m: mean)

over the frequencies inside the band whose search ended in a limit (state done) is the scatter
it would show on records that were pure sines of random frequencies in the band; at least
:data:`MIN_BAND_FREQUENCIES` frequencies are needed (the one rule: the harmonic threshold
study, research/harmonic/threshold.py, reduces with it too). Pure: arrays in, a named result out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import InputError
from railquake_cli.results.schema import CASE_DONE

DEFAULT_BAND_HZ = (0.3, 2.0)
"""Where the 8-car train derails below 1 g at every period and speed of the harmonic study,
the car body's lower sway mode (0.34–0.36 Hz, docs/model-vehicle.md) included."""
MIN_BAND_FREQUENCIES = 3
BAND_TOLERANCE_HZ = 1e-9


@dataclass(frozen=True)
class ThresholdSpectra:
    """Threshold spectra at one bridge period, per speed and frequency.

    Arrays over cases have shape (n_speeds, n_freqs); ``values`` a third axis over
    ``measures``. Values of cases that are not done are as the results file holds them
    (censored: the bound and its measures; failed or pending: NaN)."""

    speeds_kmh: NDArray[np.float64]
    freqs_hz: NDArray[np.float64]
    measures: tuple[str, ...]
    units: dict[str, str]
    state: NDArray[np.int8]
    limit_pga_g: NDArray[np.float64]
    values: NDArray[np.float64]
    band_hz: tuple[float, float]
    in_band: NDArray[np.bool_]
    """(n_speeds, n_freqs): the frequency is inside the band and its case is done."""
    band_cov: NDArray[np.float64]
    """(n_speeds, n_measures) each measure's COV over the band's done frequencies (NaN with
    fewer than :data:`MIN_BAND_FREQUENCIES`, or a mean that is not positive)."""
    band_geomean: NDArray[np.float64]
    """(n_speeds, n_measures) the geometric mean of the positive values over the band's done
    frequencies (NaN where there is none): the figure's reference."""

    def band_frequencies_hz(self, j: int) -> list[float]:
        """The frequencies speed ``j``'s band COV is computed over."""
        return [float(f) for f in self.freqs_hz[self.in_band[j]]]


def check_band(band_hz: tuple[float, float]) -> tuple[float, float]:
    """The band as (lo, hi) [Hz]; InputError naming ``--band`` unless 0 ≤ lo < hi, finite."""
    lo, hi = (float(x) for x in band_hz)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
        raise InputError(f"--band {lo:g},{hi:g}: expected LO,HI in Hz with 0 <= LO < HI")
    return lo, hi


def threshold_spectra(
    speeds_kmh: NDArray[np.float64],
    freqs_hz: NDArray[np.float64],
    measures: tuple[str, ...],
    units: dict[str, str],
    state: NDArray[np.int8],
    limit_pga_g: NDArray[np.float64],
    values: NDArray[np.float64],
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ,
) -> ThresholdSpectra:
    """Each measure's threshold spectrum and its COV over the band, per speed.

    Parameters
    ----------
    speeds_kmh, freqs_hz
        The axes (n_speeds,), (n_freqs,) [km/h, Hz].
    state, limit_pga_g
        (n_speeds, n_freqs) case states (:mod:`railquake_cli.results.schema`) and limits [g].
    values
        (n_speeds, n_freqs, n_measures) the measures at the limit, in ``units``.
    band_hz
        (lo, hi) [Hz], both ends included.
    """
    lo, hi = check_band(band_hz)
    freqs = np.asarray(freqs_hz, dtype=np.float64)
    state = np.asarray(state)
    vals = np.asarray(values, dtype=np.float64)
    inside = (freqs >= lo - BAND_TOLERANCE_HZ) & (freqs <= hi + BAND_TOLERANCE_HZ)
    in_band = (state == CASE_DONE) & inside[None, :]
    n_v, _, n_m = vals.shape
    cov = np.full((n_v, n_m), np.nan)
    gm = np.full((n_v, n_m), np.nan)
    for j in range(n_v):
        x = vals[j, in_band[j], :]
        for q in range(n_m):
            col = x[:, q]
            col = col[np.isfinite(col)]
            if col.size >= MIN_BAND_FREQUENCIES and col.mean() > 0:
                cov[j, q] = float(col.std(ddof=1) / col.mean())
            pos = col[col > 0]
            if pos.size:
                gm[j, q] = float(np.exp(np.mean(np.log(pos))))
    return ThresholdSpectra(
        speeds_kmh=np.asarray(speeds_kmh, dtype=np.float64),
        freqs_hz=freqs,
        measures=tuple(measures),
        units=dict(units),
        state=state.astype(np.int8),
        limit_pga_g=np.asarray(limit_pga_g, dtype=np.float64),
        values=vals,
        band_hz=(lo, hi),
        in_band=in_band,
        band_cov=cov,
        band_geomean=gm,
    )
