"""What one train–bridge run returns (:class:`RunResult`) and the names of its wheels."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli import G_MPS2


@dataclass(frozen=True)
class RunResult:
    """Outcome of one run (see docs/architecture.md).

    ``track_accel_mps2`` is the track-surface absolute acceleration over the criterion window
    (t0 … t1), sampled every ``track_dt_s`` (the record's dt, or the largest integer fraction of
    it that is <= 5 ms); each sample is the centred average over its sample interval of the
    integrator's steps (a box anti-aliasing filter before decimation). The whole record's
    track motion is :meth:`PreparedCase.track_record` of the run."""

    max_qp: float
    criterion_exceeded: bool
    time_of_max_s: float
    wheel_of_max: str
    max_unloading: float
    max_wheelset_lateral_N: float
    track_accel_mps2: NDArray[np.float64]
    track_dt_s: float
    steps: int
    nonconverged_steps: int
    stopped_early: bool
    wall_s: float
    max_iterations: int = 0
    iterations: int = 0  # force iterations summed over the steps
    histories: dict[str, NDArray[np.float64]] | None = field(default=None, repr=False)
    pga_g: float = 0.0
    # the whole record's box sums so far (pre-segment + coupled run) and the bridge's final modal
    # state (q, q̇, q̈): what PreparedCase.track_record needs to finish the record
    track_sums: NDArray[np.float64] | None = field(default=None, repr=False)
    bridge_state_end: NDArray[np.float64] | None = field(default=None, repr=False)
    track_sums_vertical: NDArray[np.float64] | None = field(default=None, repr=False)
    completed: bool = True
    safe_stopped: bool = False
    """The safe-run stop ended the coupled run (still safe) before the window's end; the track
    record goes on with the bridge alone from there (model/safe_stop.py)."""
    exceedance: dict[str, Any] | None = None
    """The first exceedance of the criterion (None when safe): ``mode`` (``wheel_lift``,
    ``flange_climb``, ``lateral_force`` for Q/P — the wheel had lifted / its wheelset was in
    flange contact / tread forces only —, ``unloading`` for ΔP/P0, ``wheelset_force`` for H),
    ``wheel`` (``car3/ws2/L``) and ``time_s`` (record time)."""

    @property
    def track_accel_peak_g(self) -> float:
        if self.track_accel_mps2.size == 0:
            return 0.0
        return float(np.max(np.abs(self.track_accel_mps2)) / G_MPS2)


def wheel_name(index: int, wheelsets_per_car: int = 4) -> str:
    """``car<k>/ws<j>/<L|R>`` (1-based car and wheelset numbers) of a kernel wheel index."""
    g, side = divmod(int(index), 2)
    car, ws = divmod(g, wheelsets_per_car)
    return f"car{car + 1}/ws{ws + 1}/{'LR'[side]}"
