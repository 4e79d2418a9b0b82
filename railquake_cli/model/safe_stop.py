"""The safe-run stop (docs/config.md, ``search.safe_run_stop``): a run that is still safe may end
its coupled part once the shaking that remains cannot matter: past the record's Husid fraction
``husid`` (the running fraction of its Arias intensity) plus ``bridge_decay_times`` decay times
of the bridge's first lateral mode, 1/(ζω₁) = T1/(2πζ), and only after the criterion's every
quantity (Q/P, ΔP/P0, |H|) has stayed below ``margin`` × its limit for ``quiet_s``. The bridge
then runs alone to the record's end, as after a criterion window, so the limit state's track
record is still the whole record."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import ParameterError


@dataclass(frozen=True)
class SafeRunStop:
    husid: float = 0.99
    bridge_decay_times: float = 2.0
    quiet_s: float = 2.0
    margin: float = 0.5

    def __post_init__(self) -> None:
        if not (0.0 < self.husid <= 1.0):
            raise ParameterError(f"safe_run_stop.husid = {self.husid!r}: expected 0 < h <= 1")
        for name in ("bridge_decay_times", "quiet_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"safe_run_stop.{name} = {v!r}: expected a number >= 0")
        if not (0.0 < self.margin < 1.0):
            raise ParameterError(f"safe_run_stop.margin = {self.margin!r}: expected 0 < m < 1")


def husid_time_s(accel: NDArray[np.float64], dt_s: float, fraction: float) -> float:
    """The record time at which the Husid curve (∫a² dt over the whole, trapezoidal) first
    reaches ``fraction`` [s]."""
    a2 = np.asarray(accel, dtype=np.float64) ** 2
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (a2[1:] + a2[:-1]))])
    if cum[-1] <= 0:
        return 0.0
    i = int(np.searchsorted(cum / cum[-1], fraction, side="left"))
    return min(i, a2.size - 1) * dt_s


def earliest_stop_s(
    stop: SafeRunStop, accel: NDArray[np.float64], dt_s: float, period_s: float, zeta: float
) -> float:
    """The record time from which a safe run may stop: the Husid time plus the bridge's decay
    times (1/(ζω₁); none when ζ = 0: then never, inf)."""
    t_h = husid_time_s(accel, dt_s, stop.husid)
    if stop.bridge_decay_times == 0:
        return t_h
    if zeta <= 0:
        return math.inf
    return t_h + stop.bridge_decay_times * period_s / (2.0 * math.pi * zeta)
