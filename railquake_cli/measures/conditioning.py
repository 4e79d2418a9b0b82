"""Conditioning of a track-surface record before it is measured: the ``measures:`` section's
zero-phase Butterworth high-pass / low-pass and resampling (docs/config.md, docs/measures.md).

Linear and time-invariant, so an acceleration, its velocity and its displacement conditioned
alike (:func:`condition_motion`) stay one motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import ParameterError


@dataclass(frozen=True)
class Conditioning:
    """What is done to the limit-state track-surface acceleration before measuring it.

    Attributes
    ----------
    lowpass_hz : corner of a zero-phase Butterworth low-pass [Hz]; None or >= Nyquist: none
    lowpass_order : its order (applied forward and backward, so the magnitude is squared)
    resample_dt_s : keep every n-th sample after the low-pass, n = resample_dt_s / dt [s]
    highpass_hz : corner of a zero-phase Butterworth high-pass [Hz] (baseline drift of the
        windowed record; PEER-style: zero pads of 1.5·order/f_c at both ends, removed after)
    highpass_order : its order
    """

    lowpass_hz: float | None = 25.0
    lowpass_order: int = 4
    resample_dt_s: float | None = None
    highpass_hz: float | None = None
    highpass_order: int = 4

    @classmethod
    def from_config(cls, m: Any) -> Conditioning:
        """From a study's ``measures:`` section (:class:`~railquake_cli.study.config.MeasuresConfig`)."""
        return cls(
            lowpass_hz=m.lowpass_hz,
            lowpass_order=m.lowpass_order,
            resample_dt_s=m.resample_dt_s,
            highpass_hz=m.highpass_hz,
            highpass_order=m.highpass_order,
        )

    def describe(self) -> str:
        parts = []
        if self.highpass_hz is not None:
            parts.append(
                f"zero-phase Butterworth high-pass {self.highpass_hz:g} Hz, order {self.highpass_order}"
            )
        if self.lowpass_hz is not None:
            parts.append(
                f"zero-phase Butterworth low-pass {self.lowpass_hz:g} Hz, order {self.lowpass_order}"
            )
        if self.resample_dt_s is not None:
            parts.append(f"resampled to dt = {self.resample_dt_s:g} s")
        return "; ".join(parts) if parts else "none"


def condition_track(
    accel_mps2: NDArray[np.float64], dt_s: float, cond: Conditioning
) -> tuple[NDArray[np.float64], float]:
    """Low-pass and resample a track-surface acceleration (see :class:`Conditioning`).

    Returns
    -------
    (accel_mps2, dt_s)
    """
    a = np.asarray(accel_mps2, dtype=np.float64)
    nyquist = 0.5 / dt_s
    if cond.highpass_hz is not None and cond.highpass_hz < nyquist and a.size > 3:
        from scipy.signal import butter, sosfiltfilt

        n_pad = int(math.ceil(1.5 * cond.highpass_order / cond.highpass_hz / dt_s))
        padded = np.concatenate([np.zeros(n_pad), a, np.zeros(n_pad)])
        sos = butter(
            cond.highpass_order, cond.highpass_hz, btype="high", fs=1.0 / dt_s, output="sos"
        )
        a = sosfiltfilt(sos, padded, padtype=None)[n_pad : n_pad + a.size]
    if cond.lowpass_hz is not None and cond.lowpass_hz < nyquist and a.size > 3:
        from scipy.signal import butter, sosfiltfilt

        sos = butter(cond.lowpass_order, cond.lowpass_hz, btype="low", fs=1.0 / dt_s, output="sos")
        padlen = min(3 * (2 * sos.shape[0] + 1), a.size - 1)
        a = sosfiltfilt(sos, a, padlen=padlen)
    if cond.resample_dt_s is not None:
        n = resample_factor(dt_s, cond.resample_dt_s)
        if n > 1:
            a = a[::n]
            dt_s = dt_s * n
    return np.ascontiguousarray(a), float(dt_s)


def condition_motion(
    track: tuple[NDArray[np.float64], ...], dt_s: float, cond: Conditioning
) -> tuple[tuple[NDArray[np.float64], ...], float]:
    """:func:`condition_track` applied alike to several histories of one motion (acceleration,
    velocity, displacement): the filters are linear and time-invariant, so the conditioned
    velocity and displacement stay those of the conditioned acceleration."""
    out = []
    dt = dt_s
    for x in track:
        y, dt = condition_track(x, dt_s, cond)
        out.append(y)
    return tuple(out), dt


def resample_factor(dt_s: float, resample_dt_s: float) -> int:
    """n with n·dt = resample_dt_s; ParameterError if it is not a whole number >= 1."""
    ratio = resample_dt_s / dt_s
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-6 * max(1.0, ratio):
        raise ParameterError(
            f"measures.resample_dt_s = {resample_dt_s}: must be a whole multiple of the track "
            f"acceleration's dt = {dt_s}"
        )
    return n
