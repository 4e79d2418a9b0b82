"""A run's track-surface record: its type (:class:`TrackRecord`, the whole-record lateral absolute
motion at the observation point, with the ground's own motion beside it), the box average that
turns the integrator's steps into its samples, and the ground's exact velocity and displacement
(DESIGN.md §1 step 4: never integrated from rest over a window)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

TRACK_DT_MAX_S = 0.005
"""Largest sample interval of the returned track-surface acceleration [s] (Nyquist >= 100 Hz)."""


def samples_and_steps(record_dt_s: float, solver_dt_s: float) -> tuple[int, int]:
    """(r, m) for a record sampled at ``record_dt_s``: r track-surface samples per record sample,
    so that the track's step is at most :data:`TRACK_DT_MAX_S`, and m integration steps per record
    sample, a multiple of r, so that the step is at most ``solver_dt_s``."""
    r = max(1, int(math.ceil(record_dt_s / TRACK_DT_MAX_S - 1e-9)))
    m = r * max(1, int(math.ceil(record_dt_s / (r * solver_dt_s) - 1e-9)))
    return r, m


@dataclass(frozen=True)
class TrackRecord:
    """A limit state's whole-record track-surface lateral absolute motion at the observation point.

    Sample i is at record time ``i·dt_s`` (i = 0 is the record's first sample); the last
    ``round(tail_s / dt_s)`` samples are the free-vibration tail after the record.

    Attributes
    ----------
    accel_mps2, velocity_mps, displacement_m : (n,) absolute acceleration [m/s²], velocity [m/s]
        and displacement [m] (ground + bridge relative)
    dt_s : sample interval [s]
    window_s : the criterion window (t0, t1) [s]
    coupled_s : the coupled train–bridge segment (start, end) [s] (start < 0: before the record)
    tail_s : the free-vibration tail [s]
    ground_accel_mps2, ground_velocity_mps, ground_displacement_m : (n,) the ground's own motion
        at the same samples, averaged over each sample interval as the track's is (so the
        track's motion minus these is the bridge's relative motion, its own deformation)
    vertical_accel_mps2, vertical_velocity_mps, vertical_displacement_m : (n,) the track's
        absolute vertical motion at the same point (rail level, track centre-line: ground +
        girder bending + torsion), with a vertical ground motion; empty without one
    ground_vertical_accel_mps2, ground_vertical_velocity_mps, ground_vertical_displacement_m :
        (n,) the vertical ground's own motion, averaged as the track's; empty without one
    """

    accel_mps2: NDArray[np.float64]
    velocity_mps: NDArray[np.float64]
    displacement_m: NDArray[np.float64]
    dt_s: float
    window_s: tuple[float, float]
    coupled_s: tuple[float, float]
    tail_s: float
    ground_accel_mps2: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    ground_velocity_mps: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    ground_displacement_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    vertical_accel_mps2: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    vertical_velocity_mps: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    vertical_displacement_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    ground_vertical_accel_mps2: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    ground_vertical_velocity_mps: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    ground_vertical_displacement_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    @property
    def has_vertical(self) -> bool:
        """Whether the record holds the vertical motion (a study with a vertical component)."""
        return bool(self.vertical_accel_mps2.size)

    @property
    def relative_vertical(
        self,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The bridge's vertical motion at the observation point relative to the ground."""
        return (
            self.vertical_accel_mps2 - self.ground_vertical_accel_mps2,
            self.vertical_velocity_mps - self.ground_vertical_velocity_mps,
            self.vertical_displacement_m - self.ground_vertical_displacement_m,
        )

    @property
    def relative(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The bridge's relative motion at the observation point (track minus ground):
        acceleration [m/s²], velocity [m/s], displacement [m]."""
        return (
            self.accel_mps2 - self.ground_accel_mps2,
            self.velocity_mps - self.ground_velocity_mps,
            self.displacement_m - self.ground_displacement_m,
        )


def box_average(values: NDArray[np.float64], every: int, n_track: int) -> NDArray[np.float64]:
    """Rows of per-step ``values`` (step s at column s of the whole grid) averaged over each
    track sample exactly as the kernels' box sums do (``integrator._box_add``: step s goes to
    sample (s + every//2) // every, split half-half between two samples on a boundary when
    ``every`` is even): (rows, n_track)."""
    u = np.arange(values.shape[1]) + every // 2
    k = u // every
    wt = np.ones(u.size)
    split = (u % every == 0) if every % 2 == 0 else np.zeros(u.size, dtype=bool)
    wt[split] = 0.5
    ks = np.concatenate([k, k[split] - 1])
    ws = np.concatenate([wt, wt[split]])
    vals = np.concatenate([values, values[:, split]], axis=1)
    keep = (ks >= 0) & (ks < n_track)
    ks, ws, vals = ks[keep], ws[keep], vals[:, keep]
    wsum = np.bincount(ks, weights=ws, minlength=n_track)
    out = np.vstack([np.bincount(ks, weights=ws * row, minlength=n_track) for row in vals])
    return out / np.where(wsum > 0, wsum, 1.0)


def ground_velocity_displacement(
    accel: NDArray[np.float64], dt_s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Velocity and displacement from rest of an acceleration linear between samples (exact):
    v₁ = v₀ + Δt(a₀ + a₁)/2, d₁ = d₀ + Δt·v₀ + Δt²(2a₀ + a₁)/6 (the Wilson-θ/linear-acceleration
    update relations)."""
    a = np.asarray(accel, dtype=np.float64)
    v = np.zeros(a.size)
    d = np.zeros(a.size)
    if a.size > 1:
        v[1:] = np.cumsum(0.5 * dt_s * (a[1:] + a[:-1]))
        d[1:] = np.cumsum(dt_s * v[:-1] + dt_s * dt_s / 6.0 * (2.0 * a[:-1] + a[1:]))
    return v, d


def vertical_fields(
    total: NDArray[np.float64], ground: NDArray[np.float64]
) -> dict[str, NDArray[np.float64]]:
    """A :class:`TrackRecord`'s vertical fields from the track's absolute vertical motion and
    the ground's (rows acceleration, velocity, displacement)."""
    names = ("accel_mps2", "velocity_mps", "displacement_m")
    out = {f"vertical_{n}": np.ascontiguousarray(total[r]) for r, n in enumerate(names)}
    out.update(
        {f"ground_vertical_{n}": np.ascontiguousarray(ground[r]) for r, n in enumerate(names)}
    )
    return out
