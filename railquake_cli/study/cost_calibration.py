"""The cost model's constants (:data:`CALIBRATION`, with where each comes from) and how they
are fitted to measured studies (:func:`fit_scale`); the model itself is
:mod:`railquake_cli.study.cost`. ``research/costmodel/`` refits them from the committed exports
(docs/performance.md, "The cost model")."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class CostCalibration:
    """The constants of the cost model, with where they come from (docs/performance.md).

    Attributes
    ----------
    us_per_car_step : kernel time per car and integration step [µs] (one car 4.0 µs per step,
        eight cars 21.1 µs: 2.44 µs per car; docs/performance.md, "What bounds it")
    us_per_mode_step : kernel time per lateral bridge mode and step [µs] (≈ 0.5 ms per mode
        and 42 000-step run; docs/performance.md, "Levers weighed")
    scale : the calibration machine's speed on that per-step model, for this rq's kernel [-]
        (fitted; :func:`fit_scale`)
    unsafe_fraction : an unsafe (stopped) run's mean share of its coupled segment [-] (measured
        in integration steps: :data:`MEASURED_UNSAFE_FRACTION`)
    case_overhead_s : per case besides the runs: set-up, the bridge-alone record, the measures,
        the write [s]
    p_censored, p_unsafe_at_zero : the share of cases safe at the search's bound and unsafe
        without earthquake [-] (the reference grid's outcome mix)
    p_safe_refinement : the share of a search's refinement runs found safe [-] (likewise)
    startup_s : what ``rq run`` spends before its first case and after its last [s]
    reference_standard_run_s : ``rq bench``'s standard run on the calibration machine with this
        kernel [s]: ``rq plan --calibrate`` times it here, the ratio is the machine factor
    machine, date, source : the calibration's machine, date and data
    """

    us_per_car_step: float
    us_per_mode_step: float
    scale: float
    unsafe_fraction: float
    case_overhead_s: float
    p_censored: float
    p_unsafe_at_zero: float
    p_safe_refinement: float
    startup_s: float
    reference_standard_run_s: float
    machine: str
    date: str
    source: str

    def as_dict(self) -> dict[str, Any]:
        return {
            "us_per_car_step": self.us_per_car_step,
            "us_per_mode_step": self.us_per_mode_step,
            "scale": self.scale,
            "unsafe_fraction": self.unsafe_fraction,
            "case_overhead_s": self.case_overhead_s,
            "p_censored": self.p_censored,
            "p_unsafe_at_zero": self.p_unsafe_at_zero,
            "p_safe_refinement": self.p_safe_refinement,
            "startup_s": self.startup_s,
            "reference_standard_run_s": self.reference_standard_run_s,
            "machine": self.machine,
            "date": self.date,
            "source": self.source,
        }


KERNEL_SPEEDUP = 2724.0 / 3368.0
"""Σ case wall of the reference grid's T1 = 0.3 s slice with this rq's kernel (2026-12-18,
2724 s) over the same slice's committed export (kernel of f43d54a, 2026-12-15, 3368 s): same
machine, same cases, limits bit-identical (docs/performance.md, "The kernel after the seventh
session"). The committed per-case wall times were measured with the older kernel."""

MEASURED_UNSAFE_FRACTION = 0.2582
"""An unsafe run's mean share of a whole run's coupled integration steps, counted run by run
(deterministic) over the 74 unsafe runs of ``rq bench study``'s 16 cases
(``python -m research.costmodel.runs``, docs/safe-run-stop/bench-runs.json; their kernel time
gives 0.2578). A free least-squares fit of both constants to the per-case wall times finds 0.371
at an rms error 0.256 against 0.263 with this share fixed: a case's safe and unsafe runs sum to
nine, so the wall times alone cannot tell the two constants apart, and the count decides."""

FITTED_SCALE_F43D54A = 1.1370
"""``scale`` fitted to the committed exports (kernel of f43d54a) with the unsafe-run share fixed
at :data:`MEASURED_UNSAFE_FRACTION`: research/costmodel."""

CALIBRATION = CostCalibration(
    us_per_car_step=2.44,
    us_per_mode_step=0.0119,
    scale=FITTED_SCALE_F43D54A * KERNEL_SPEEDUP,
    unsafe_fraction=MEASURED_UNSAFE_FRACTION,
    case_overhead_s=0.27,
    p_censored=200 / 3080,
    p_unsafe_at_zero=133 / 3080,
    p_safe_refinement=0.4605,
    startup_s=3.0,
    reference_standard_run_s=0.60,
    machine="the 2-vCPU development VM (x86_64, Linux 6.18, Python 3.11, numba 0.68), "
    "2 workers on 2 cores",
    date="2026-12-15 (per-case wall times), 2026-12-18 (this kernel's factor)",
    source="docs/reproduction/cases/T*/cases.csv: 2772 cases of the reference grid (T1 = 1.3 s "
    "left out: its cores were shared), refitted by `python -m research.costmodel calibrate`",
)
"""The cost model's constants (docs/performance.md, "The cost model")."""


# --------------------------------------------------------------------------------------------
# the fit


@dataclass(frozen=True)
class CalibrationSample:
    """One finished case for :func:`fit_scale`: its run's unit cost (:meth:`RunShape.unit_cost_s`),
    its safe and unsafe runs (from its search history) and its measured wall time [s]."""

    unit_cost_s: float
    safe: int
    unsafe: int
    wall_s: float


@dataclass(frozen=True)
class ScaleFit:
    """The fitted ``scale`` and ``unsafe_fraction`` (:func:`fit_scale`) and how well they fit."""

    scale: float
    unsafe_fraction: float
    cases: int
    measured_s: float
    predicted_s: float
    rms_relative: float
    """Root mean square of the per-case relative error (case-to-case noise of a shared
    machine included)."""


def fit_scale(
    samples: Iterable[CalibrationSample],
    case_overhead_s: float,
    unsafe_fraction: float | None = None,
) -> ScaleFit:
    """Least squares of wall − overhead = scale · u · (safe + unsafe_fraction · unsafe) over
    finished cases: linear in scale and scale · unsafe_fraction, or in scale alone with
    ``unsafe_fraction`` given."""
    rows = list(samples)
    if len(rows) < 2:
        raise ValueError("fit_scale: at least two cases needed")
    x = np.array([[s.unit_cost_s * s.safe, s.unit_cost_s * s.unsafe] for s in rows])
    y = np.array([s.wall_s - case_overhead_s for s in rows])
    if unsafe_fraction is None:
        (a, b), *_ = np.linalg.lstsq(x, y, rcond=None)
    else:
        z = x[:, 0] + unsafe_fraction * x[:, 1]
        a = float(z @ y / (z @ z))
        b = a * unsafe_fraction
    pred = x @ np.array([a, b]) + case_overhead_s
    wall = y + case_overhead_s
    return ScaleFit(
        scale=float(a),
        unsafe_fraction=float(b / a),
        cases=len(rows),
        measured_s=float(wall.sum()),
        predicted_s=float(pred.sum()),
        rms_relative=float(np.sqrt(np.mean(((pred - wall) / wall) ** 2))),
    )


def history_runs(history: NDArray[np.float64]) -> tuple[int, int]:
    """(safe, unsafe) runs of a stored search history ((n, 3): amplitude, max Q/P, unsafe)."""
    h = np.asarray(history, dtype=np.float64).reshape(-1, 3)
    unsafe = int(np.count_nonzero(h[:, 2] == 1.0))
    return h.shape[0] - unsafe, unsafe
