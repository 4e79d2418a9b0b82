"""The bridge alone (no train) under a whole record: the track-surface motion at the observation
point computed exactly as a case's bridge-alone segments are (docs/model.md)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from railquake_cli import G_MPS2
from railquake_cli.errors import ParameterError
from railquake_cli.model import integrator, twin
from railquake_cli.model.params import ModelParams
from railquake_cli.model.run import (
    DEFAULT_TAIL_S,
    bridge_cached,
    check_positive,
    one_blas_thread,
    span_vertical_shape,
    vertical_samples,
)
from railquake_cli.model.track_record import (
    TrackRecord,
    box_average,
    ground_velocity_displacement,
    samples_and_steps,
)


@one_blas_thread
def bridge_alone_response(
    params: ModelParams,
    record_accel_g: NDArray[np.float64],
    record_dt_s: float,
    period_s: float,
    pga_g: float,
    n_spans: int,
    tail_s: float = DEFAULT_TAIL_S,
    vertical_accel_g: NDArray[np.float64] | None = None,
) -> TrackRecord:
    """The bridge alone (no train) under a whole record scaled to ``pga_g`` [g]: the track-surface
    absolute motion at the observation point (mid-span of the middle span, rail level, track
    centre-line), from the record's first sample plus ``tail_s`` of free vibration, computed
    exactly as a case's bridge-alone segments are (same modal Wilson-θ, step, box averaging).

    Used to validate those segments against an independent integration and to show what the
    bridge does without the train. With ``vertical_accel_g`` (the same recording's vertical
    component [g], scaled by the horizontal's factor) the record holds the vertical motion at
    the same point too."""
    params.validate()
    check_positive("record dt_s", record_dt_s)
    check_positive("period_s", period_s)
    acc = np.asarray(record_accel_g, dtype=np.float64)
    pga = float(np.max(np.abs(acc)))
    if acc.ndim != 1 or acc.size < 2 or pga <= 0 or not np.all(np.isfinite(acc)):
        raise ParameterError("record: the acceleration must be a finite, non-zero 1-D array")
    sol = params.solver
    r, m = samples_and_steps(record_dt_s, sol.dt_s)
    dt = record_dt_s / m
    every = m // r
    n_rec = (acc.size - 1) * m
    n_hi = n_rec + int(math.ceil(tail_s / record_dt_s - 1e-9)) * m
    ag = np.zeros(n_hi + 1)
    ag[: n_rec + 1] = np.interp(
        np.arange(n_rec + 1), np.arange(acc.size) * m, acc * (pga_g / pga) * G_MPS2
    )
    vg, dg = ground_velocity_displacement(ag, dt)
    b = bridge_cached(params.bridge, float(period_s), int(n_spans))
    p_b = params.bridge
    obs, _ = b.shape_at((b.n_spans // 2 + 0.5) * b.span_m, p_b.track_offset_m, p_b.rail_height_m)
    obs = np.ascontiguousarray(obs)
    n_track = n_hi // every + 1
    sums = np.zeros((4, n_track))
    state = np.zeros((3, b.n_modes))
    state[2] = -b.gamma * ag[0]
    kernel = (
        integrator.bridge_alone_kernel_numba
        if sol.kernel == "numba"
        else twin.bridge_alone_kernel_numpy
    )
    kernel(
        n_hi, dt, sol.theta, ag, vg, dg, b.omega_rps, b.zeta, b.gamma,
        np.ascontiguousarray(np.flatnonzero(obs), dtype=np.int64), state, obs, 0, 0, every,
        sums[0], sums[1], sums[2], sums[3], np.zeros((0, 1)),
    )  # fmt: skip
    out = sums[:3] / np.where(sums[3] > 0, sums[3], 1.0)
    ground = box_average(np.vstack([ag, vg, dg]), every, n_track)
    vertical: dict[str, NDArray[np.float64]] = {}
    if vertical_accel_g is not None:
        agv = np.zeros(n_hi + 1)
        agv[: n_rec + 1] = np.interp(
            np.arange(n_rec + 1),
            np.arange(acc.size) * m,
            vertical_samples(vertical_accel_g, acc.size) * (pga_g / pga) * G_MPS2,
        )
        vgv, dgv = ground_velocity_displacement(agv, dt)
        kv = slice(b.vert_offset, b.vert_offset + b.n_vert)
        hist = np.zeros((3, n_hi + 1, b.n_vert))
        (
            integrator.modal_ground_history_numba
            if sol.kernel == "numba"
            else twin.modal_ground_history_numpy
        )(dt, sol.theta, agv, b.omega_rps[kv], b.zeta[kv], b.vertical_participation(), hist)
        shape = span_vertical_shape(b, (b.n_spans // 2 + 0.5) * b.span_m)
        girder = np.stack([hist[r] @ shape for r in (2, 1, 0)])
        vb = box_average(np.vstack([girder, agv, vgv, dgv]), every, n_track)
        vertical = {
            "vertical_accel_mps2": np.ascontiguousarray(vb[0] + vb[3]),
            "vertical_velocity_mps": np.ascontiguousarray(vb[1] + vb[4]),
            "vertical_displacement_m": np.ascontiguousarray(vb[2] + vb[5]),
            "ground_vertical_accel_mps2": np.ascontiguousarray(vb[3]),
            "ground_vertical_velocity_mps": np.ascontiguousarray(vb[4]),
            "ground_vertical_displacement_m": np.ascontiguousarray(vb[5]),
        }
    return TrackRecord(
        accel_mps2=np.ascontiguousarray(out[0]),
        velocity_mps=np.ascontiguousarray(out[1]),
        displacement_m=np.ascontiguousarray(out[2]),
        dt_s=record_dt_s / r,
        window_s=(0.0, 0.0),
        coupled_s=(0.0, 0.0),
        tail_s=(n_hi - n_rec) * dt,
        ground_accel_mps2=np.ascontiguousarray(ground[0]),
        ground_velocity_mps=np.ascontiguousarray(ground[1]),
        ground_displacement_m=np.ascontiguousarray(ground[2]),
        **vertical,
    )
