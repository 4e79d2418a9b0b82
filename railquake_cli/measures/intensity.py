"""The 15 intensity measures of the reference study (DESIGN.md §4, Table 2 of Liu et al. 2021).

Every measure is computed from one acceleration history a(t) [m/s²] sampled at ``dt`` and taken
as linear between samples; values are returned in the units of :data:`MEASURE_UNITS` (g for the
peak and spectral accelerations, g = :data:`railquake_cli.G_MPS2` = 9.81 m/s²).

=========  ===========================================================  =====
name       definition                                                   unit
=========  ===========================================================  =====
PA         max|a|                                                       g
PV         max|v|, v = ∫a dt (trapezoidal, v(0) = 0)                    m/s
PD         max|d|, d = ∫v dt (trapezoidal, d(0) = 0)                    m
Sa0.2      Sa(0.2 s)  (true absolute acceleration spectrum)             g
Sa1.0      Sa(1.0 s)                                                    g
SaT1       Sa(T1)                                                       g
SvT1       Sv(T1)     (true relative velocity spectrum)                 m/s
SdT1       Sd(T1)                                                       m
PSA        max Sa(T) over the spectrum range (default 0.02–4.0 s)       g
PSV        max Sv(T) over the spectrum range (peak of the TRUE Sv)      m/s
PSD        max Sd(T) over the spectrum range                            m
AI         π/(2g) ∫a² dt  (trapezoidal)                                 m/s
CAV        ∫|a| dt        (trapezoidal)                                 m/s
VSI        ∫ Sv(T) dT over 0.1–2.5 s (trapezoidal on a 0.02 s grid)     m
HI         ∫ PSV(T) dT over 0.1–2.5 s, PSV = ω·Sd (no 1/2.4 factor)     m
=========  ===========================================================  =====

Note the two meanings of "PSV": the measure ``PSV`` is the peak of the true velocity spectrum
(the reference study's "peak velocity of response spectrum"), while Housner's HI integrates the
pseudo-velocity spectrum ω·Sd (``Spectrum.psv_mps``).

No baseline correction by default: PV and PD are the plain integrals of the record as given (a
track-surface acceleration must be measured as it is). ``MeasureOptions(baseline="demean")``
subtracts the mean acceleration, ``"linear"`` a least-squares straight line, before every measure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from railquake_cli import G_MPS2
from railquake_cli.errors import ParameterError
from railquake_cli.measures.spectrum import (
    DEFAULT_DAMPING,
    DEFAULT_POINTS_PER_PERIOD,
    KERNELS,
    Kernel,
    Spectrum,
    check_accel,
    check_damping,
    check_points_per_period,
    check_positive,
    response_spectrum,
)

MEASURE_NAMES: tuple[str, ...] = (
    "PA",
    "PV",
    "PD",
    "Sa0.2",
    "Sa1.0",
    "SaT1",
    "SvT1",
    "SdT1",
    "PSA",
    "PSV",
    "PSD",
    "AI",
    "CAV",
    "VSI",
    "HI",
)
"""The 15 measure names, in the reference study's order (CLI.md spells them exactly so)."""

MEASURE_UNITS: dict[str, str] = {
    "PA": "g",
    "PV": "m/s",
    "PD": "m",
    "Sa0.2": "g",
    "Sa1.0": "g",
    "SaT1": "g",
    "SvT1": "m/s",
    "SdT1": "m",
    "PSA": "g",
    "PSV": "m/s",
    "PSD": "m",
    "AI": "m/s",
    "CAV": "m/s",
    "VSI": "m",
    "HI": "m",
}
"""Unit of each measure as returned by :func:`intensity_measures`."""

MEASURE_DESCRIPTIONS: dict[str, str] = {
    "PA": "peak acceleration",
    "PV": "peak velocity",
    "PD": "peak displacement",
    "Sa0.2": "spectral acceleration at 0.2 s",
    "Sa1.0": "spectral acceleration at 1.0 s",
    "SaT1": "spectral acceleration at T1",
    "SvT1": "spectral velocity at T1",
    "SdT1": "spectral displacement at T1",
    "PSA": "peak of the acceleration spectrum",
    "PSV": "peak of the velocity spectrum",
    "PSD": "peak of the displacement spectrum",
    "AI": "Arias intensity",
    "CAV": "cumulative absolute velocity",
    "VSI": "velocity spectrum intensity (0.1-2.5 s)",
    "HI": "Housner intensity (0.1-2.5 s)",
}
"""One-line description of each measure (for tables and help)."""

Baseline = Literal["none", "demean", "linear"]
BASELINES: tuple[str, ...] = ("none", "demean", "linear")


@dataclass(frozen=True)
class MeasureOptions:
    """How the measures are computed. Defaults are those of DESIGN.md §4 / docs/measures.md.

    Attributes
    ----------
    damping : damping ratio ξ of every spectrum [-] (0.05)
    period_min_s, period_max_s : range of the spectrum whose peaks give PSA, PSV, PSD [s]
        (0.02–4.0)
    n_periods : number of log-spaced periods on that range (100); 0.2 s, 1.0 s and T1 (when in
        range) and the VSI/HI grid points inside the range are added to it
    intensity_period_min_s, intensity_period_max_s : integration range of VSI and HI [s]
        (0.1–2.5)
    intensity_period_step_s : largest step of the uniform VSI/HI grid [s] (0.02); the grid has
        ``ceil((max − min)/step) + 1`` points including both ends
    points_per_period : minimum sub-step nodes per oscillator period (40)
    kernel : ``"numba"`` or ``"numpy"`` (same algorithm)
    baseline : ``"none"`` (default: plain integrals), ``"demean"`` or ``"linear"``
    """

    damping: float = DEFAULT_DAMPING
    period_min_s: float = 0.02
    period_max_s: float = 4.0
    n_periods: int = 100
    intensity_period_min_s: float = 0.1
    intensity_period_max_s: float = 2.5
    intensity_period_step_s: float = 0.02
    points_per_period: int = DEFAULT_POINTS_PER_PERIOD
    kernel: Kernel = "numba"
    baseline: Baseline = "none"

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise :class:`ParameterError` naming the first impossible option."""
        check_damping(self.damping)
        check_positive("MeasureOptions.period_min_s", self.period_min_s)
        check_positive("MeasureOptions.period_max_s", self.period_max_s)
        if not self.period_max_s > self.period_min_s:
            raise ParameterError(
                f"MeasureOptions.period_max_s = {self.period_max_s}: must exceed "
                f"period_min_s = {self.period_min_s}"
            )
        if isinstance(self.n_periods, bool) or not isinstance(self.n_periods, (int, np.integer)):
            raise ParameterError(
                f"MeasureOptions.n_periods = {self.n_periods!r}: must be an integer >= 2"
            )
        if self.n_periods < 2:
            raise ParameterError(f"MeasureOptions.n_periods = {self.n_periods}: must be >= 2")
        check_positive("MeasureOptions.intensity_period_min_s", self.intensity_period_min_s)
        check_positive("MeasureOptions.intensity_period_max_s", self.intensity_period_max_s)
        check_positive("MeasureOptions.intensity_period_step_s", self.intensity_period_step_s)
        if not self.intensity_period_max_s > self.intensity_period_min_s:
            raise ParameterError(
                f"MeasureOptions.intensity_period_max_s = {self.intensity_period_max_s}: must "
                f"exceed intensity_period_min_s = {self.intensity_period_min_s}"
            )
        check_points_per_period(self.points_per_period)
        if self.kernel not in KERNELS:
            raise ParameterError(
                f"MeasureOptions.kernel = {self.kernel!r}: expected one of {', '.join(KERNELS)}"
            )
        if self.baseline not in BASELINES:
            raise ParameterError(
                f"MeasureOptions.baseline = {self.baseline!r}: expected one of {', '.join(BASELINES)}"
            )


@dataclass(frozen=True)
class SignificantDuration:
    """Significant duration from the Husid (normalised Arias) curve.

    Attributes
    ----------
    t_start_s : time where the Husid curve reaches ``lo`` [s] (t = 0 at the first sample)
    t_end_s : time where it reaches ``hi`` [s]
    duration_s : ``t_end_s − t_start_s`` [s]
    """

    t_start_s: float
    t_end_s: float
    duration_s: float


@dataclass(frozen=True)
class PeriodGrids:
    """The periods one call of :func:`intensity_measures` evaluates [s].

    Attributes
    ----------
    all_s : sorted union of every period below (one spectrum is computed on it)
    spectrum_s : periods inside [period_min_s, period_max_s] (PSA, PSV, PSD peaks)
    intensity_s : uniform VSI/HI integration grid
    """

    all_s: NDArray[np.float64]
    spectrum_s: NDArray[np.float64]
    intensity_s: NDArray[np.float64]


def spectrum_periods(options: MeasureOptions = MeasureOptions()) -> NDArray[np.float64]:
    """The log-spaced default period grid [s] (``n_periods`` on period_min_s–period_max_s)."""
    return np.geomspace(options.period_min_s, options.period_max_s, options.n_periods)


def intensity_periods(options: MeasureOptions = MeasureOptions()) -> NDArray[np.float64]:
    """The uniform VSI/HI integration grid [s], both ends included, step ≤ the option's step."""
    lo = options.intensity_period_min_s
    hi = options.intensity_period_max_s
    n_steps = math.ceil((hi - lo) / options.intensity_period_step_s - 1e-9)
    return np.linspace(lo, hi, n_steps + 1)


def measure_periods(period_T1_s: float, options: MeasureOptions = MeasureOptions()) -> PeriodGrids:
    """All periods [s] needed by :func:`intensity_measures` for a structure of period T1."""
    t1 = check_positive("period_T1_s", period_T1_s)
    grid = spectrum_periods(options)
    vsi = intensity_periods(options)
    all_s = np.unique(np.concatenate([grid, vsi, [0.2, 1.0, t1]]))
    inside = (all_s >= options.period_min_s) & (all_s <= options.period_max_s)
    return PeriodGrids(all_s=all_s, spectrum_s=all_s[inside], intensity_s=vsi)


def _trapezoid(y: NDArray[np.float64], dx: float | NDArray[np.float64]) -> float:
    """Trapezoidal integral of samples ``y`` with spacing ``dx`` (scalar or per interval)."""
    return float(np.sum((y[1:] + y[:-1]) * (0.5 * np.asarray(dx))))


def _cumulative_trapezoid(y: NDArray[np.float64], dx: float) -> NDArray[np.float64]:
    out = np.empty_like(y)
    out[0] = 0.0
    np.cumsum((y[1:] + y[:-1]) * (0.5 * dx), out=out[1:])
    return out


def _baseline(a: NDArray[np.float64], dt: float, baseline: str) -> NDArray[np.float64]:
    if baseline == "none":
        return a
    if baseline == "demean":
        return a - a.mean()
    t = np.arange(a.shape[0]) * dt
    slope, intercept = np.polyfit(t, a, 1)
    return a - (slope * t + intercept)


def ground_motion_histories(
    accel_mps2: ArrayLike, dt_s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Velocity [m/s] and displacement [m] by trapezoidal integration from rest (no correction)."""
    a = check_accel(accel_mps2)
    dt = check_positive("dt_s", dt_s)
    v = _cumulative_trapezoid(a, dt)
    return v, _cumulative_trapezoid(v, dt)


def arias_intensity(accel_mps2: ArrayLike, dt_s: float) -> float:
    """Arias intensity AI = π/(2g) ∫a² dt [m/s] (trapezoidal, g = 9.81 m/s²)."""
    a = check_accel(accel_mps2)
    dt = check_positive("dt_s", dt_s)
    return math.pi / (2.0 * G_MPS2) * _trapezoid(a * a, dt)


def cumulative_absolute_velocity(accel_mps2: ArrayLike, dt_s: float) -> float:
    """Cumulative absolute velocity CAV = ∫|a| dt [m/s] (trapezoidal on |a|, no threshold)."""
    a = check_accel(accel_mps2)
    dt = check_positive("dt_s", dt_s)
    return _trapezoid(np.abs(a), dt)


def significant_duration(
    accel_mps2: ArrayLike, dt_s: float, lo: float = 0.05, hi: float = 0.95
) -> SignificantDuration:
    """Significant duration between the ``lo`` and ``hi`` points of the Husid curve.

    The Husid curve H(t) = ∫₀ᵗ a² dτ / ∫₀ᵀ a² dτ is built by the trapezoidal rule at the samples
    and the crossing times are linearly interpolated between samples (t = 0 at sample 0).

    Parameters
    ----------
    accel_mps2 : acceleration [m/s²] (any unit works: H is normalised)
    dt_s : sample interval [s]
    lo, hi : fractions with 0 ≤ lo < hi ≤ 1 (default 5 %–95 %, Trifunac & Brady 1975)

    Raises
    ------
    ParameterError
        Bad record or fractions, or a record with no energy (all zeros).
    """
    a = check_accel(accel_mps2)
    dt = check_positive("dt_s", dt_s)
    lo_f = float(lo)
    hi_f = float(hi)
    if not (math.isfinite(lo_f) and math.isfinite(hi_f) and 0.0 <= lo_f < hi_f <= 1.0):
        raise ParameterError(
            f"significant duration fractions lo={lo!r}, hi={hi!r}: need 0 <= lo < hi <= 1"
        )
    peak = float(np.max(np.abs(a)))
    if peak == 0.0:
        raise ParameterError(
            "accel_mps2: record is all zeros; its significant duration is undefined"
        )
    an = a / peak  # H is scale-free; normalising keeps a² from underflowing
    cum = _cumulative_trapezoid(an * an, dt)
    husid = cum / cum[-1]
    t_lo = _crossing_time(husid, lo_f, dt)
    t_hi = _crossing_time(husid, hi_f, dt)
    return SignificantDuration(t_start_s=t_lo, t_end_s=t_hi, duration_s=t_hi - t_lo)


def _crossing_time(husid: NDArray[np.float64], level: float, dt: float) -> float:
    """First time where the non-decreasing curve ``husid`` reaches ``level`` (linear interp.)."""
    i = int(np.searchsorted(husid, level, side="left"))
    if i == 0:
        return 0.0
    if i >= husid.shape[0]:  # only possible through round-off at level = 1
        i = husid.shape[0] - 1
    h0 = husid[i - 1]
    h1 = husid[i]
    frac = (level - h0) / (h1 - h0) if h1 > h0 else 1.0
    return float((i - 1 + frac) * dt)


def intensity_measures(
    accel_mps2: ArrayLike,
    dt_s: float,
    period_T1_s: float,
    options: MeasureOptions = MeasureOptions(),
    velocity_mps: ArrayLike | None = None,
    displacement_m: ArrayLike | None = None,
) -> dict[str, float]:
    """The 15 intensity measures of one acceleration history.

    PV and PD are the peaks of ``velocity_mps`` and ``displacement_m`` when they are given (a
    whole-record track motion whose velocity and displacement are known, e.g. the study's limit
    states), else of the acceleration's integrals from rest (trapezoidal). With a baseline
    correction (``options.baseline``) they are always the corrected acceleration's integrals.

    Parameters
    ----------
    accel_mps2 : acceleration a(i·dt) [m/s²] (ground or track surface), linear between samples
    dt_s : sample interval [s]
    period_T1_s : the structure's fundamental period T1 [s] (for SaT1, SvT1, SdT1)
    options : damping, period grids, sub-stepping, kernel, baseline (see :class:`MeasureOptions`)
    velocity_mps, displacement_m : optional velocity [m/s] and displacement [m] at the same
        samples (both or neither)

    Returns
    -------
    dict
        ``{name: value}`` for every name of :data:`MEASURE_NAMES`, in the units of
        :data:`MEASURE_UNITS`.

    Raises
    ------
    ParameterError
        Empty / non-finite acceleration, dt ≤ 0, T1 ≤ 0.
    """
    a = check_accel(accel_mps2)
    dt = check_positive("dt_s", dt_s)
    grids = measure_periods(period_T1_s, options)
    t1 = float(period_T1_s)
    a = _baseline(a, dt, options.baseline)

    if (velocity_mps is None) != (displacement_m is None):
        raise ParameterError("give both velocity_mps and displacement_m, or neither")
    if velocity_mps is not None and displacement_m is not None and options.baseline == "none":
        v = check_accel(velocity_mps)
        d = check_accel(displacement_m)
        if v.shape != a.shape or d.shape != a.shape:
            raise ParameterError(
                f"velocity ({v.size}) and displacement ({d.size}) must have as many samples as "
                f"the acceleration ({a.size})"
            )
    else:
        v, d = ground_motion_histories(a, dt)
    spec = response_spectrum(
        a,
        dt,
        grids.all_s,
        damping=options.damping,
        kernel=options.kernel,
        points_per_period=options.points_per_period,
    )
    return _assemble(a, dt, t1, v, d, spec, grids)


def _assemble(
    a: NDArray[np.float64],
    dt: float,
    t1: float,
    v: NDArray[np.float64],
    d: NDArray[np.float64],
    spec: Spectrum,
    grids: PeriodGrids,
) -> dict[str, float]:
    p = spec.periods_s

    def at(period: float) -> int:
        i = int(np.searchsorted(p, period))
        if i >= p.shape[0] or p[i] != period:  # pragma: no cover - grids always contain it
            raise AssertionError(f"period {period} missing from the grid")
        return i

    i02, i10, it1 = at(0.2), at(1.0), at(t1)
    inside = (p >= grids.spectrum_s[0]) & (p <= grids.spectrum_s[-1])
    j = np.searchsorted(p, grids.intensity_s)
    tv = p[j]
    out = {
        "PA": float(np.max(np.abs(a))) / G_MPS2,
        "PV": float(np.max(np.abs(v))),
        "PD": float(np.max(np.abs(d))),
        "Sa0.2": float(spec.sa_mps2[i02]) / G_MPS2,
        "Sa1.0": float(spec.sa_mps2[i10]) / G_MPS2,
        "SaT1": float(spec.sa_mps2[it1]) / G_MPS2,
        "SvT1": float(spec.sv_mps[it1]),
        "SdT1": float(spec.sd_m[it1]),
        "PSA": float(np.max(spec.sa_mps2[inside])) / G_MPS2,
        "PSV": float(np.max(spec.sv_mps[inside])),
        "PSD": float(np.max(spec.sd_m[inside])),
        "AI": math.pi / (2.0 * G_MPS2) * _trapezoid(a * a, dt),
        "CAV": _trapezoid(np.abs(a), dt),
        "VSI": _trapezoid(spec.sv_mps[j], np.diff(tv)),
        "HI": _trapezoid(spec.psv_mps[j], np.diff(tv)),
    }
    return out
