"""Synthetic ground motions for threshold studies (``rq threshold``): a tapered sine and a
narrow-band random motion, each written as a real PEER AT2 file.

Both are defined by their ground *displacement* d(t) = w(t)·s(t), w a raised-cosine taper
(up over the ramp time, 1 for the steady time, down over the ramp time, :func:`ramp_steady_s`),
so the ground starts and ends at rest; the acceleration is the exact second derivative
a = w''·s + 2·w'·s' + w·s'', normalised to a peak of 1 g.

- sine: s(t) = sin 2πft (the records of research/harmonic/threshold.py, bit for bit);
- narrow band: s(t) = Σ_k cos(2π f_k t + φ_k), K = :data:`NARROWBAND_COMPONENTS` frequencies
  f_k evenly spaced over [f − bw/2, f + bw/2], equal amplitudes, phases φ_k uniform on [0, 2π)
  from ``numpy.random.default_rng(seed)`` (reproducible for a seed, another for another seed).

The AT2 files hold 8 significant digits (``%15.7E``, as research/harmonic/threshold.py wrote
the committed harmonic records), not :func:`~railquake_cli.records.at2.write_at2`'s shortest
round-trip decimals, so that the limits of docs/reproduction/sensitivity/harmonic/ are those of
these files. A record's ID names everything its samples depend on (kind, frequency, bandwidth,
seed), so a study's config hash changes whenever its inputs do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from railquake_cli.files import write_text_atomically

DT_S = 0.005
"""The sample interval of the synthetic records [s]."""
STEADY_S = 10.0
"""The least steady (full-amplitude) duration [s]; at least two cycles."""
RAMP_S = 2.0
"""The least ramp duration at each end [s]; at least two cycles."""
NARROWBAND_COMPONENTS = 16
"""Cosines summed in a narrow-band motion (part of its definition: changing it changes every
narrow-band record)."""
FREQ_BOUNDS_HZ = (0.02, 20.0)
"""Frequencies a synthetic record may have [Hz]: from a 150 s period (records of 500 s) to
ten samples a cycle at :data:`DT_S`."""

InputKind = Literal["sine", "narrowband"]
INPUT_KINDS: tuple[str, ...] = ("sine", "narrowband")


def ramp_steady_s(freq_hz: float) -> tuple[float, float]:
    """The ramp and steady durations [s]: :data:`RAMP_S` and :data:`STEADY_S`, at least two
    cycles of ``freq_hz`` each (so that at low frequencies the ramp's own acceleration stays
    small beside the motion's)."""
    return max(RAMP_S, 2.0 / freq_hz), max(STEADY_S, 2.0 / freq_hz)


def _taper(
    freq_hz: float, dt_s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(t, w, w', w'') of the raised-cosine taper of a motion at ``freq_hz`` [s, 1, 1/s, 1/s²]."""
    ramp, steady = ramp_steady_s(freq_hz)
    dur = steady + 2 * ramp
    t = np.arange(int(round(dur / dt_s)) + 1, dtype=np.float64) * dt_s
    w = np.ones_like(t)
    w1 = np.zeros_like(t)
    w2 = np.zeros_like(t)
    k = math.pi / ramp
    up = t < ramp
    down = t > dur - ramp
    for sel, tau in ((up, t), (down, dur - t)):
        w[sel] = 0.5 - 0.5 * np.cos(k * tau[sel])
        s = 1.0 if sel is up else -1.0  # d/dt of (dur - t) is -1: w' flips sign, w'' does not
        w1[sel] = s * 0.5 * k * np.sin(k * tau[sel])
        w2[sel] = 0.5 * k * k * np.cos(k * tau[sel])
    return t, w, w1, w2


def tapered_sine_accel_g(freq_hz: float, dt_s: float = DT_S) -> NDArray[np.float64]:
    """The acceleration [g] (peak 1) of d(t) = w(t)·sin 2πft: its exact second derivative.

    Parameters
    ----------
    freq_hz
        The sine's frequency f [Hz], > 0.
    dt_s
        Sample interval [s].
    """
    t, w, w1, w2 = _taper(freq_hz, dt_s)
    om = 2 * math.pi * freq_hz
    a = w2 * np.sin(om * t) + 2 * w1 * om * np.cos(om * t) - w * om * om * np.sin(om * t)
    return np.asarray(a / np.max(np.abs(a)), dtype=np.float64)


def narrowband_frequencies_hz(freq_hz: float, bandwidth_hz: float) -> NDArray[np.float64]:
    """The :data:`NARROWBAND_COMPONENTS` frequencies f_k [Hz], evenly spaced over
    [f − bw/2, f + bw/2] (both ends included)."""
    return np.linspace(
        freq_hz - bandwidth_hz / 2, freq_hz + bandwidth_hz / 2, NARROWBAND_COMPONENTS
    )


def narrowband_accel_g(
    freq_hz: float, bandwidth_hz: float, seed: int, dt_s: float = DT_S
) -> NDArray[np.float64]:
    """The acceleration [g] (peak 1) of d(t) = w(t)·Σ_k cos(2π f_k t + φ_k): its exact second
    derivative (the taper w of the sine at ``freq_hz``, :func:`ramp_steady_s`).

    Parameters
    ----------
    freq_hz
        The band's centre f [Hz].
    bandwidth_hz
        The band's width bw [Hz], 0 < bw < 2f (the lowest component above 0 Hz).
    seed
        Seed of ``numpy.random.default_rng`` drawing the phases φ_k uniform on [0, 2π).
    """
    if not (0 < bandwidth_hz < 2 * freq_hz):
        raise ValueError(f"bandwidth {bandwidth_hz!r} Hz: expected 0 < bandwidth < 2·{freq_hz:g}")
    t, w, w1, w2 = _taper(freq_hz, dt_s)
    om = 2 * math.pi * narrowband_frequencies_hz(freq_hz, bandwidth_hz)
    phi = np.random.default_rng(seed).uniform(0.0, 2 * math.pi, om.size)
    arg = np.outer(t, om) + phi  # (n, K)
    s = np.cos(arg).sum(axis=1)
    s1 = -(np.sin(arg) * om).sum(axis=1)
    s2 = -(np.cos(arg) * om * om).sum(axis=1)
    a = w2 * s + 2 * w1 * s1 + w * s2
    return np.asarray(a / np.max(np.abs(a)), dtype=np.float64)


def frequency_text(freq_hz: float) -> str:
    """A frequency as it appears in a record ID: two integer digits, ``p`` for the point, one
    decimal at least (``0.5`` → ``00p5``, ``0.35`` → ``00p35``, ``12`` → ``12p0``)."""
    text = f"{freq_hz:.1f}" if round(freq_hz, 1) == freq_hz else f"{freq_hz:.6f}".rstrip("0")
    whole, frac = text.split(".")
    return f"{int(whole):02d}p{frac}"


@dataclass(frozen=True)
class SyntheticInput:
    """One synthetic record: a tapered sine or a narrow-band motion at ``freq_hz``.

    ``bandwidth_hz`` and ``seed`` belong to the narrow-band kind only."""

    kind: InputKind
    freq_hz: float
    bandwidth_hz: float | None = None
    seed: int | None = None
    dt_s: float = DT_S

    @property
    def record_id(self) -> str:
        """``SINE_00p5Hz`` (research/harmonic/threshold.py's IDs) or
        ``NB_00p5Hz_bw00p1_s7`` (centre, bandwidth, seed)."""
        if self.kind == "sine":
            return f"SINE_{frequency_text(self.freq_hz)}Hz"
        assert self.bandwidth_hz is not None and self.seed is not None
        return f"NB_{frequency_text(self.freq_hz)}Hz_bw{frequency_text(self.bandwidth_hz)}_s{self.seed}"

    @property
    def title(self) -> str:
        """Header line 2 of its AT2 file."""
        if self.kind == "sine":
            return f"sine {self.freq_hz:g} Hz, synthetic harmonic motion (rq threshold), H1"
        return (
            f"narrow band {self.freq_hz:g} Hz, width {self.bandwidth_hz:g} Hz, seed "
            f"{self.seed}, synthetic motion (rq threshold), H1"
        )

    def accel_g(self) -> NDArray[np.float64]:
        """The acceleration [g], peak 1."""
        if self.kind == "sine":
            return tapered_sine_accel_g(self.freq_hz, self.dt_s)
        assert self.bandwidth_hz is not None and self.seed is not None
        return narrowband_accel_g(self.freq_hz, self.bandwidth_hz, self.seed, self.dt_s)


def synthetic_at2_text(accel_g: NDArray[np.float64], dt_s: float, title: str) -> str:
    """A PEER NGA-format AT2 file's text: 4 header lines (line 2 ``title``), 5 values a line
    at 8 significant digits (``%15.7E``), LF line ends."""
    lines = [
        "PEER NGA STRONG MOTION DATABASE RECORD",
        title.replace("\n", " "),
        "ACCELERATION TIME SERIES IN UNITS OF G",
        f"NPTS= {accel_g.size:7d}, DT= {dt_s:8.4f} SEC",
    ]
    vals = [f"{v:15.7E}" for v in accel_g]
    lines += ["".join(vals[i : i + 5]) for i in range(0, len(vals), 5)]
    return "\n".join(lines) + "\n"


def write_synthetic_at2(path: Path, accel_g: NDArray[np.float64], dt_s: float, title: str) -> bool:
    """Write :func:`synthetic_at2_text` to ``path`` unless the file already holds exactly that
    text (then it is left alone: rerunning a study does not touch its inputs). Returns whether
    the file was written.

    Raises
    ------
    InputError, RunFailure
        The file cannot be written (``railquake_cli.files.write_error``).
    """
    text = synthetic_at2_text(accel_g, dt_s, title)
    try:
        if path.is_file() and path.read_text(encoding="utf-8") == text:
            return False
    except (OSError, UnicodeDecodeError):
        pass
    write_text_atomically(path, text)  # beside the file, renamed into place
    return True
