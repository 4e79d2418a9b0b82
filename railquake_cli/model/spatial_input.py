"""Spatially varying ground motion along a viaduct: wave passage, loss of coherency and the
conditional simulation of the other supports' motions from the record at a reference support
(DESIGN §2.7).

Every support j at x_j along the bridge gets a motion a_j(t). With an apparent velocity V the
wave reaches support j later than the reference support r by τ_j = (x_j − x_r)/V (``with_train``:
the wave runs in the train's direction, +x) or (x_r − x_j)/V (``against_train``). With a
coherency model the supports' motions are jointly Gaussian, frequency by frequency, around that
delay: the cross-spectrum of supports i and j is

    S_ij(ω) = S(ω)·γ(ω, |x_i − x_j|)·exp(−iω(τ_i − τ_j)),

the same power spectral density S(ω) at every support (no differential site response), and a
real lagged coherency γ, 1 at zero distance.

**Conditional simulation** (Vanmarcke & Fenton 1991; Konakli & Der Kiureghian 2012, Earthquake
Eng. Struct. Dyn. 41:495–513). The record is the reference support's motion, kept exactly. For
each frequency of its discrete Fourier transform Z_r(ω) the others' Fourier coefficients are
drawn from their Gaussian distribution given Z_r: complex, circular, with mean g·Z_r and
covariance S·(Γ − g·gᴴ), where g_j = γ(ω, |x_j − x_r|)·e^(−iωτ_j) and Γ_jl = γ(ω, |x_j −
x_l|)·e^(−iω(τ_j − τ_l)). S(ω) is the reference's own periodogram |Z_r(ω)|², so that every
support has the reference's expected power at every frequency and the lagged coherency of the
simulations is the model's in expectation. The draws are seeded (``numpy.random.SeedSequence``
of the seed and the realization), so a realization is reproducible. With unit coherency the
simulation is pure wave passage (each support the reference record delayed, exactly); with an
infinite velocity and unit coherency every support's motion is the record's.

The record is zero-padded before its transform so that no delayed motion wraps around (the
output is longer than the record by the largest delay, rounded up to whole samples, and
padded to an even length). Below 0.1 Hz (``LOW_CUT_HZ``, tapered up to 0.2 Hz) the simulation
keeps the conditional mean alone: the records' content there is their processing's (PEER's
high-pass corners lie at 0.05–0.2 Hz), and a random part there would leave the supports with
end velocities that differ, so that their displacements drift apart without bound. A model
whose coherency stays below 1 at zero frequency (Harichandran–Vanmarcke's, 0.70 at 500 m)
still scales that band's mean by γ. The random part is stationary over the padded record but
for its ends: it is built as a periodic displacement (its transform divided by −ω²), tapered to
rest over 2.5-s cosine ramps (``RANDOM_RAMP_S``) at the padded record's start and end and
differentiated exactly, so that every support starts and ends at rest where it is. (An
acceleration that is only periodic, integrated from rest, drifts at its periodic velocity's start
value: on RSN953_a and 60 spans under Harichandran–Vanmarcke's model the supports ended 1.4 m
from where they started, and a baseline that brought them back left adjacent supports 0.1–0.3 m
apart; tapered, 3–5 cm, about what the wave's delay alone gives at 500 m/s.) The ramps would
take mean(w²) of the random part's power (7 % over a 34-s padded record); the taper is scaled
by 1/√mean(w²) to give it back, and the ramps smear that power over about ±0.4 Hz. What the
discrete integration leaves at the end is removed by a constant-plus-linear baseline.

Coherency models (|x_i − x_j| = ξ [m], ω [rad/s]):

- **Harichandran & Vanmarcke (1986)**, SMART-1 event 20:
  γ = A·exp(−2ξ(1 − A + αA)/(α·θ(ω))) + (1 − A)·exp(−2ξ(1 − A + αA)/θ(ω)),
  θ(ω) = k·(1 + (ω/ω0)^b)^(−1/2), A = 0.736, α = 0.147, k = 5210 m, ω0 = 6.85 rad/s, b = 2.78.
- **Luco & Wong (1986)**: γ = exp(−(α_LW·ω·ξ)²), α_LW = α/v_s [s/m] (the ratio of their
  incoherence parameter to the shear-wave velocity; assumed 2.5e-4 s/m, an intermediate
  coherency, to be replaced by a site's own value).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import ParameterError

Coherency = Callable[[NDArray[np.float64], float], NDArray[np.float64]]
"""γ(ω [rad/s], separation [m]) → lagged coherency, real, in [0, 1]."""

HV86 = {"A": 0.736, "alpha": 0.147, "k_m": 5210.0, "omega0_rps": 6.85, "b": 2.78}
"""Harichandran & Vanmarcke (1986): their fit to SMART-1 event 20."""
LUCO_WONG_ALPHA_SPM = 2.5e-4
"""Luco & Wong (1986)'s α/v_s [s/m]: assumed (an intermediate coherency)."""
COHERENCY_MODELS = ("none", "harichandran-vanmarcke", "luco-wong")
LOW_CUT_HZ = 0.1
"""Below this frequency the simulation keeps the conditional mean only (no random part), with
a cosine taper to the full random part at twice it (module docstring)."""
WAVE_DIRECTIONS = ("with_train", "against_train")


def harichandran_vanmarcke(
    omega: NDArray[np.float64],
    separation_m: float,
    A: float = HV86["A"],
    alpha: float = HV86["alpha"],
    k_m: float = HV86["k_m"],
    omega0_rps: float = HV86["omega0_rps"],
    b: float = HV86["b"],
) -> NDArray[np.float64]:
    """Harichandran & Vanmarcke (1986)'s lagged coherency (module docstring)."""
    w = np.abs(np.asarray(omega, dtype=np.float64))
    theta = k_m * (1.0 + (w / omega0_rps) ** b) ** -0.5
    c = 2.0 * abs(separation_m) * (1.0 - A + alpha * A)
    return np.asarray(A * np.exp(-c / (alpha * theta)) + (1.0 - A) * np.exp(-c / theta))


def luco_wong(
    omega: NDArray[np.float64], separation_m: float, alpha_spm: float = LUCO_WONG_ALPHA_SPM
) -> NDArray[np.float64]:
    """Luco & Wong (1986)'s lagged coherency exp(−(α·ω·ξ)²) (module docstring)."""
    w = np.asarray(omega, dtype=np.float64)
    return np.asarray(np.exp(-((alpha_spm * w * abs(separation_m)) ** 2)))


def unit_coherency(omega: NDArray[np.float64], separation_m: float) -> NDArray[np.float64]:
    """Full coherency: the supports differ by the wave's delay alone."""
    return np.ones(np.shape(omega))


def coherency_model(name: str) -> Coherency:
    """The coherency function named in ``ground.spatial.coherency``."""
    if name == "none":
        return unit_coherency
    if name == "harichandran-vanmarcke":
        return harichandran_vanmarcke
    if name == "luco-wong":
        return luco_wong
    raise ParameterError(f"coherency {name!r}: expected one of {', '.join(COHERENCY_MODELS)}")


def wave_delays_s(
    x_m: Sequence[float] | NDArray[np.float64],
    reference: int,
    apparent_velocity_mps: float | None,
    direction: str = "with_train",
) -> NDArray[np.float64]:
    """Each support's delay behind the reference support [s] (negative: the wave reaches it
    first); all zero for an infinite velocity (None)."""
    x = np.asarray(x_m, dtype=np.float64)
    if direction not in WAVE_DIRECTIONS:
        raise ParameterError(
            f"wave_direction {direction!r}: expected one of {', '.join(WAVE_DIRECTIONS)}"
        )
    if apparent_velocity_mps is None:
        return np.zeros(x.size)
    if not (math.isfinite(apparent_velocity_mps) and apparent_velocity_mps > 0):
        raise ParameterError(
            f"apparent_velocity_mps = {apparent_velocity_mps!r}: expected a velocity > 0 m/s "
            "(or null: the same motion everywhere at once)"
        )
    sign = 1.0 if direction == "with_train" else -1.0
    return np.asarray(sign * (x - x[reference]) / apparent_velocity_mps)


WINDOW_PLACES = ("train", "reference")


def window_met_by_train(
    window_s: tuple[float, float],
    *,
    speed_mps: float,
    preroll_s: float,
    train_length_m: float,
    start_x_m: float,
    reference_x_for: Callable[[float, float], float],
    apparent_velocity_mps: float,
    direction: str = "with_train",
) -> tuple[float, float]:
    """The criterion window ``(t0, t1)`` of the record at the reference support, moved to the
    times at which the train meets that part of the record.

    Under a wave of apparent velocity V the ground at x moves as the record at the reference
    support x_r delayed by τ(x) = ±(x − x_r)/V (+: the wave runs with the train). An axle at
    x(t) meets record time r(t) = t − τ(x(t)), which grows with t at the rate 1 ∓ v/V > 0. The
    window returned is the shortest interval in which some axle of the train meets every record
    time of [t0, t1]: it starts when the first axle to do so meets t0 and ends when the last one
    meets t1. The train's rear axle is at ``start_x_m`` when the coupled run starts, the
    pre-roll ``preroll_s`` before the window, and its axles span ``train_length_m`` ahead of it.
    ``reference_x_for(t0, t1)`` is the reference support's position on the bridge a window
    ``(t0, t1)`` needs (the bridge's length follows the window's); the two are solved together
    by fixed-point iteration, which ends when the bridge stops changing (taking the wider
    window if it alternates). An infinite velocity returns the window unchanged."""
    t0, t1 = float(window_s[0]), float(window_s[1])
    v, big_v = float(speed_mps), float(apparent_velocity_mps)
    sign = 1.0 if direction == "with_train" else -1.0
    if not v < big_v:
        raise ParameterError(
            f"apparent_velocity_mps = {big_v:g}: the criterion window can follow the train only "
            f"through a wave faster than the train ({v:g} m/s)"
        )
    offsets = (0.0, float(train_length_m))
    x_rear = start_x_m + v * preroll_s  # the rear axle's position when the window starts
    seen: list[tuple[float, float]] = []
    a, b = t0, t1
    for _ in range(16):
        x_r = float(reference_x_for(a, b))
        # start: an axle at x meets t0 at t0 + τ(x), the train standing where it is then
        a_new = min(t0 + sign * (x_rear + o - x_r) / big_v for o in offsets)
        # end: an axle at x(t) = x_rear + o + v·(t − a_new) meets t1 when t − τ(x(t)) = t1
        b_new = max(
            (t1 + sign * (x_rear + o - v * a_new - x_r) / big_v) / (1.0 - sign * v / big_v)
            for o in offsets
        )
        if (a_new, b_new) == (a, b):
            return (a, b)
        if (a_new, b_new) in seen:  # alternating between two bridge lengths: the wider window
            cycle = seen[seen.index((a_new, b_new)) :]
            return (min(w[0] for w in cycle), max(w[1] for w in cycle))
        seen.append((a_new, b_new))
        a, b = a_new, b_new
    return (a, b)


@dataclass(frozen=True)
class SupportMotions:
    """The simulated motions at the supports.

    Attributes
    ----------
    accel : (n_supports, n) accelerations in the record's units, sample i at time
        ``t0_s + i·dt_s`` of the reference's record time (t0_s ≤ 0: supports the wave reaches
        first move before the record's first sample)
    dt_s, t0_s : sample interval, time of the first sample [s]
    delays_s : (n_supports,) the wave's delay behind the reference
    reference : the reference support (its motion is the record, delayed by nothing)
    """

    accel: NDArray[np.float64]
    dt_s: float
    t0_s: float
    delays_s: NDArray[np.float64]
    reference: int


def simulate_support_motions(
    record: NDArray[np.float64],
    dt_s: float,
    x_m: Sequence[float] | NDArray[np.float64],
    reference: int,
    apparent_velocity_mps: float | None = None,
    direction: str = "with_train",
    coherency: Coherency = unit_coherency,
    seed: int = 0,
    realization: int = 0,
) -> SupportMotions:
    """The supports' motions given the record at support ``reference`` (module docstring).

    The output starts ``max(−delay)`` before the record (rounded up to whole samples) and ends
    ``max(delay)`` after it, zero where the wave has not arrived; the reference's samples are the
    record's exactly (to round-off of one FFT pair: ≤ 1e-15 of its peak)."""
    a = np.asarray(record, dtype=np.float64)
    x = np.asarray(x_m, dtype=np.float64)
    if a.ndim != 1 or a.size < 2 or not np.all(np.isfinite(a)):
        raise ParameterError("record: a finite 1-D array of at least 2 samples expected")
    if not 0 <= reference < x.size:
        raise ParameterError(f"reference support {reference}: expected 0 … {x.size - 1}")
    tau = wave_delays_s(x, reference, apparent_velocity_mps, direction)
    # whole samples (a delay within 1e-6 of a sample's is that sample: an all but infinite
    # velocity gives no padding)
    lead = int(math.ceil(max(0.0, -tau.min()) / dt_s - 1e-6))
    lag = int(math.ceil(max(0.0, tau.max()) / dt_s - 1e-6))
    n = a.size + lead + lag
    n += n % 2  # even: the Nyquist bin is real
    padded = np.zeros(n)
    padded[lead : lead + a.size] = a
    z_r = np.fft.rfft(padded)
    omega = 2.0 * math.pi * np.fft.rfftfreq(n, dt_s)
    others = [j for j in range(x.size) if j != reference]
    out = np.zeros((x.size, n))
    out[reference] = padded
    if others and coherency is unit_coherency:
        # pure wave passage: each support the record delayed
        for j in others:
            out[j] = np.fft.irfft(z_r * np.exp(-1j * omega * tau[j]), n)
    elif others:
        # the coherency of every pair, per frequency, times the wave's phase: Γ (n_f, n_s, n_s)
        # (per distinct separation: equally spaced supports have n_spans of them)
        sep = np.abs(x[:, None] - x[None, :])
        dist, inverse = np.unique(np.round(sep, 9), return_inverse=True)
        per_d = np.stack([np.clip(coherency(omega, float(dd)), 0.0, 1.0) for dd in dist], axis=1)
        per_d[:, dist == 0.0] = 1.0
        gam = per_d[:, inverse.reshape(sep.shape)]
        phase = np.exp(-1j * np.outer(omega, tau))  # (n_f, n_s)
        idx = np.asarray(others)
        # with the wave's phases p_j factored out (τ_r = 0), the conditional covariance is
        # D·C·Dᴴ, D = diag(p), C = γ_uu − γ_ur·γ_urᵀ real: its root is D times C's
        g_real = gam[:, idx, reference]  # (n_f, m)
        c = gam[:, idx][:, :, idx] - g_real[:, :, None] * g_real[:, None, :]
        vals, vecs = np.linalg.eigh(c)
        root = vecs * np.sqrt(np.clip(vals, 0.0, None))[:, None, :]
        g_r = g_real * phase[:, idx]
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(realization)]))
        m = idx.size
        # a complex standard normal per frequency and other support (E|w|² = 1)
        w = rng.standard_normal((omega.size, m)) + 1j * rng.standard_normal((omega.size, m))
        w /= math.sqrt(2.0)
        # the random part is left out below LOW_CUT_HZ (a cosine taper up to twice that):
        # the records' own content there is the processing's, and a random part would make the
        # supports' displacements drift apart without bound (their velocities would not end at
        # zero)
        f_hz = omega / (2.0 * math.pi)
        taper = np.clip((f_hz - LOW_CUT_HZ) / LOW_CUT_HZ, 0.0, 1.0)
        taper = 0.5 - 0.5 * np.cos(math.pi * taper)
        amp = np.abs(z_r) * taper
        mean = g_r * z_r[:, None]
        resid = amp[:, None] * phase[:, idx] * np.einsum("fjk,fk->fj", root, w)
        # the transform's DC and Nyquist bins of a real signal are real
        for part in (mean, resid):
            part[0] = part[0].real
            part[-1] = part[-1].real
        # the random part as a periodic displacement d_p (its transform resid/(−ω²)), tapered
        # to rest at both ends of the padded record and differentiated exactly:
        # a = w·a_p + 2·w'·v_p + w''·d_p. Integrated from rest, an acceleration that is only
        # periodic would leave each support drifting at its periodic velocity's start value
        # (metres over the record, adjacent supports apart by decimetres)
        win, win1, win2 = _rest_taper(n, dt_s)
        # the taper takes mean(w²) of the random part's power: given back, so that each
        # support keeps the conditional variance the coherency asks for, on average over the
        # record
        gain = 1.0 / math.sqrt(float(np.mean(win * win)))
        win, win1, win2 = win * gain, win1 * gain, win2 * gain
        inv_w = np.zeros_like(omega)
        inv_w[1:] = 1.0 / omega[1:]
        basis = _baseline_basis(n, dt_s)
        for q, j in enumerate(others):
            a_p = np.fft.irfft(resid[:, q], n)
            v_p = np.fft.irfft(resid[:, q] * (-1j * inv_w), n)
            d_p = np.fft.irfft(resid[:, q] * (-(inv_w**2)), n)
            r = win * a_p + 2.0 * win1 * v_p + win2 * d_p
            out[j] = (
                np.fft.irfft(mean[:, q], n) + r - basis @ _baseline_coefficients(r, dt_s, basis)
            )
    return SupportMotions(
        accel=out, dt_s=float(dt_s), t0_s=-lead * float(dt_s), delays_s=tau, reference=reference
    )


def _end_velocity_displacement(a: NDArray[np.float64], dt_s: float) -> NDArray[np.float64]:
    """The velocity and displacement at the end of an acceleration linear between samples,
    from rest (as ``track_record.ground_velocity_displacement`` integrates it)."""
    v = np.concatenate([[0.0], np.cumsum(0.5 * dt_s * (a[1:] + a[:-1]))])
    d = float(np.sum(dt_s * v[:-1] + dt_s * dt_s / 6.0 * (2.0 * a[:-1] + a[1:])))
    return np.array([v[-1], d])


RANDOM_RAMP_S = 2.5
"""The cosine ramps [s] over which the random part's displacement rises from rest at the padded
record's start and returns to rest at its end (``_rest_taper``)."""


def _rest_taper(
    n: int, dt_s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """A window w(t) over n samples that is 1 but for cosine ramps of RANDOM_RAMP_S (at most a
    quarter of the length) at both ends, where it and its slope go to zero; with its first and
    second derivatives (exact)."""
    t = np.arange(n) * dt_s
    total = (n - 1) * dt_s
    ramp = min(RANDOM_RAMP_S, 0.25 * total)
    w = np.ones(n)
    w1 = np.zeros(n)
    w2 = np.zeros(n)
    k = math.pi / ramp
    for u, sign in ((t, 1.0), (total - t, -1.0)):
        on = u < ramp
        w[on] = 0.5 - 0.5 * np.cos(k * u[on])
        w1[on] = sign * 0.5 * k * np.sin(k * u[on])
        w2[on] = 0.5 * k * k * np.cos(k * u[on])
    return w, w1, w2


def _baseline_basis(n: int, dt_s: float) -> NDArray[np.float64]:
    """(n, 2): a constant and a linear acceleration, the baseline the random part loses."""
    t = np.arange(n) * dt_s
    return np.stack([np.ones(n), t / max(t[-1], dt_s)], axis=1)


def _baseline_coefficients(
    r: NDArray[np.float64], dt_s: float, basis: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The baseline (constant + linear acceleration) that brings the random part's velocity and
    displacement back to zero at the end: a random part with no end velocity and displacement
    leaves each support where the conditional mean puts it."""
    m = np.stack([_end_velocity_displacement(basis[:, c], dt_s) for c in range(2)], axis=1)
    return np.asarray(np.linalg.solve(m, _end_velocity_displacement(r, dt_s)))


def lagged_coherency_estimate(
    spectra_i: NDArray[np.complex128],
    spectra_j: NDArray[np.complex128],
    omega: NDArray[np.float64],
    delay_s: float,
    bands_hz: Sequence[tuple[float, float]],
) -> NDArray[np.float64]:
    """The lagged coherency of supports i and j estimated over realizations (rows of the
    spectra) and the frequencies of each band: with the wave's phase e^(−iω(τ_i − τ_j)) removed,
    Re Σ Z_i·Z_j*·e^(iω(τ_i − τ_j)) / √(Σ|Z_i|²·Σ|Z_j|²). The real part of the phase-aligned sum
    is unbiased where its magnitude would be biased upward by the noise (by about √(π/4N) for N
    terms): what the simulated motions are checked against."""
    f = omega / (2.0 * math.pi)
    aligned = spectra_i * np.conj(spectra_j) * np.exp(1j * omega * delay_s)[None, :]
    out = np.empty(len(bands_hz))
    for b, (lo, hi) in enumerate(bands_hz):
        sel = (f >= lo) & (f < hi)
        num = float(np.sum(aligned[:, sel]).real)
        den = math.sqrt(
            float(np.sum(np.abs(spectra_i[:, sel]) ** 2) * np.sum(np.abs(spectra_j[:, sel]) ** 2))
        )
        out[b] = num / den if den > 0 else math.nan
    return out


@dataclass(frozen=True)
class SpatialInput:
    """A study's spatially varying transverse input (``ground.spatial``), for one case: the
    apparent velocity (None: every support at once), the wave's direction, the coherency model
    and the simulation's seed and realization. The reference support is the left support of
    the span holding the track record's observation point (the middle span), so that the
    motion under the observation point is the record's own when the input is uniform."""

    apparent_velocity_mps: float | None = None
    wave_direction: str = "with_train"
    coherency: str = "none"
    seed: int = 0
    realization: int = 0
    window: str = "train"
    """Where the criterion window lies: ``train`` (the record's window as the train meets it,
    :func:`window_met_by_train`) or ``reference`` (the record's window at the reference
    support, as given)."""
    given: bool = False
    """The supports' motions are given (:func:`given_support_motions`), not generated."""

    def __post_init__(self) -> None:
        wave_delays_s([0.0, 1.0], 0, self.apparent_velocity_mps, self.wave_direction)
        coherency_model(self.coherency)
        if self.window not in WINDOW_PLACES:
            raise ParameterError(
                f"window {self.window!r}: expected one of {', '.join(WINDOW_PLACES)}"
            )

    @property
    def follows_train(self) -> bool:
        """Whether the criterion window moves with the motion the train meets (a travelling
        wave and ``window: train``)."""
        return self.window == "train" and self.apparent_velocity_mps is not None

    @staticmethod
    def reference_support(n_spans: int) -> int:
        return n_spans // 2

    def motions(self, accel: NDArray[np.float64], dt_s: float, bridge: Any) -> SupportMotions:
        """The supports' motions of ``bridge`` (a BridgeModel) given the record ``accel``
        (kept for the last few records and bridges: the cases of one record at other periods
        share them)."""
        if self.given:
            raise ParameterError("given support motions are not generated: pass them to the case")
        a = np.ascontiguousarray(accel, dtype=np.float64)
        return _cached_motions(
            self, a.tobytes(), float(dt_s), int(bridge.n_spans), float(bridge.span_m)
        )


def given_support_motions(accel: NDArray[np.float64], dt_s: float, n_spans: int) -> SupportMotions:
    """Given motions of every support (n_spans + 1 rows, from the entry abutment; a
    site-response analysis' output), as :class:`SupportMotions`: no delays, starting with the
    record, the reference support n_spans // 2 (whose row is the record)."""
    a = np.ascontiguousarray(accel, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != n_spans + 1 or a.shape[1] < 2:
        raise ParameterError(
            f"given support motions: shape {a.shape}, expected {n_spans + 1} supports "
            f"(the bridge's {n_spans} spans + 1) of at least 2 samples"
        )
    if not np.all(np.isfinite(a)):
        raise ParameterError("given support motions: expected finite samples")
    return SupportMotions(
        accel=a,
        dt_s=float(dt_s),
        t0_s=0.0,
        delays_s=np.zeros(n_spans + 1),
        reference=SpatialInput.reference_support(n_spans),
    )


@functools.lru_cache(maxsize=4)
def _cached_motions(
    spec: SpatialInput, accel: bytes, dt_s: float, n_spans: int, span_m: float
) -> SupportMotions:
    return simulate_support_motions(
        np.frombuffer(accel, dtype=np.float64),
        dt_s,
        np.arange(n_spans + 1, dtype=np.float64) * span_m,
        spec.reference_support(n_spans),
        spec.apparent_velocity_mps,
        spec.wave_direction,
        coherency_model(spec.coherency),
        spec.seed,
        spec.realization,
    )
