"""The bridge alone (no train) under a whole record: the track-surface motion at the observation
point computed exactly as a case's bridge-alone segments are (docs/model.md), under a uniform or
a spatially varying transverse input."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from railquake_cli import G_MPS2
from railquake_cli.errors import ParameterError
from railquake_cli.model import integrator, twin
from railquake_cli.model.ground_input import (
    span_vertical_shape,
    support_grounds,
    vertical_samples,
)
from railquake_cli.model.params import ModelParams
from railquake_cli.model.run import DEFAULT_TAIL_S, bridge_cached, check_positive, one_blas_thread
from railquake_cli.model.spatial_input import SpatialInput
from railquake_cli.model.track_record import (
    TrackRecord,
    box_average,
    ground_velocity_displacement,
    samples_and_steps,
    vertical_fields,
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
    spatial: SpatialInput | None = None,
) -> TrackRecord:
    """The bridge alone (no train) under a whole record scaled to ``pga_g`` [g]: the track-surface
    absolute motion at the observation point (mid-span of the middle span, rail level, track
    centre-line), from the record's first sample plus ``tail_s`` of free vibration, computed
    exactly as a case's bridge-alone segments are (same modal Wilson-θ, step, box averaging).

    Used to validate those segments against an independent integration and to show what the
    bridge does without the train. With ``vertical_accel_g`` (the same recording's vertical
    component [g], scaled by the horizontal's factor) the record holds the vertical motion at
    the same point too.

    With ``spatial`` every support moves as ``spatial.motions`` makes it, the record at the
    reference support n_spans // 2, as in a case (docs/model.md, "Spatially varying input"): the
    lateral modes are loaded by Σ_i Γ_ki·a_i(t) (``support_gamma``); the track record holds the
    observation point's absolute motion, the dynamic part plus the pseudo-static part (its
    span's two supports' grounds interpolated), and as its ground the ground under the point.
    The supports the wave reaches first move before the record's first sample, so the
    integration starts there; sample 0 is still the record's first, and the track record runs
    on past the record's end by the last support's delay, then the tail. The vertical component
    stays uniform."""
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
    b = bridge_cached(params.bridge, float(period_s), int(n_spans))
    motions = None
    lead = lag = 0  # record samples of the supports' motions before and after the record's
    if spatial is not None:
        motions = spatial.motions(acc / pga * G_MPS2, record_dt_s, b)
        lead = int(round(-motions.t0_s / record_dt_s))
        lag = motions.accel.shape[1] - acc.size - lead
    # the step grid: step n_lo at the record's first sample, zero ground motion outside it
    n_lo = lead * m
    n_rec = (acc.size - 1) * m
    n_tail = int(math.ceil(tail_s / record_dt_s - 1e-9)) * m
    n_hi = n_lo + n_rec + lag * m + n_tail
    ag = np.zeros(n_hi + 1)
    ag[n_lo : n_lo + n_rec + 1] = np.interp(
        np.arange(n_rec + 1), np.arange(acc.size) * m, acc * (pga_g / pga) * G_MPS2
    )
    vg, dg = ground_velocity_displacement(ag, dt)
    p_b = params.bridge
    x_obs = (b.n_spans // 2 + 0.5) * b.span_m
    obs, _ = b.shape_at(x_obs, p_b.track_offset_m, p_b.rail_height_m)
    obs = np.ascontiguousarray(obs)
    n_track = n_hi // every + 1
    sums = np.zeros((4, n_track))
    state = np.zeros((3, b.n_modes))
    state[2] = -b.gamma * ag[0]
    gload = np.zeros((0, 1))
    if motions is not None:
        # the lateral modes' load from every support, and the kernel's ground the ground under
        # the observation point (so that it adds the pseudo-static part there)
        ground = support_grounds(motions, m, n_hi + 1, dt, scale=pga_g)
        assert b.support_gamma is not None  # build_bridge sets it
        gload = np.ascontiguousarray(ground[0].T @ b.support_gamma.T)
        ag, vg, dg = (
            np.ascontiguousarray(b.pseudo_static_lateral(ground[k], np.asarray(x_obs)))
            for k in range(3)
        )
        state[2, : b.n_lat_modes] = -gload[0]
    kernel = (
        integrator.bridge_alone_kernel_numba
        if sol.kernel == "numba"
        else twin.bridge_alone_kernel_numpy
    )
    kernel(
        n_hi, dt, sol.theta, ag, vg, dg, b.omega_rps, b.zeta, b.gamma,
        np.ascontiguousarray(np.flatnonzero(obs), dtype=np.int64), state, obs, 0, 0, every,
        sums[0], sums[1], sums[2], sums[3], gload,
    )  # fmt: skip
    skip = n_lo // every  # track samples before the record's first
    out = (sums[:3] / np.where(sums[3] > 0, sums[3], 1.0))[:, skip:]
    ground_track = box_average(np.vstack([ag, vg, dg]), every, n_track)[:, skip:]
    vertical: dict[str, NDArray[np.float64]] = {}
    if vertical_accel_g is not None:
        agv = np.zeros(n_hi + 1)
        agv[n_lo : n_lo + n_rec + 1] = np.interp(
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
        shape = span_vertical_shape(b, x_obs)
        girder = np.stack([hist[r] @ shape for r in (2, 1, 0)])
        vb = box_average(np.vstack([girder, agv, vgv, dgv]), every, n_track)[:, skip:]
        vertical = vertical_fields(vb[:3] + vb[3:6], vb[3:6])
    return TrackRecord(
        accel_mps2=np.ascontiguousarray(out[0]),
        velocity_mps=np.ascontiguousarray(out[1]),
        displacement_m=np.ascontiguousarray(out[2]),
        dt_s=record_dt_s / r,
        window_s=(0.0, 0.0),
        coupled_s=(0.0, 0.0),
        tail_s=n_tail * dt,
        ground_accel_mps2=np.ascontiguousarray(ground_track[0]),
        ground_velocity_mps=np.ascontiguousarray(ground_track[1]),
        ground_displacement_m=np.ascontiguousarray(ground_track[2]),
        **vertical,
    )
