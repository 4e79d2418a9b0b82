"""The ground motion as a case meets it (DESIGN §2.7): the criterion window and the bridge's
length it needs (also what the cost model counts), the vertical component on the record's
samples, and a spatially varying input's per-support grounds on the case's step grid."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import ParameterError
from railquake_cli.model.bridge import BridgeModel, spans_needed
from railquake_cli.model.params import ModelParams
from railquake_cli.model.spatial_input import SpatialInput, SupportMotions, window_met_by_train
from railquake_cli.model.track_record import ground_velocity_displacement, samples_and_steps


def vertical_samples(vertical_accel_g: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """The vertical component on the horizontal's ``n`` samples (the same recording, the same
    step): cut to them or padded with zeros after its end (PEER's components of one recording
    may differ by a few samples)."""
    av = np.asarray(vertical_accel_g, dtype=np.float64)
    if av.ndim != 1 or av.size < 2 or not np.all(np.isfinite(av)):
        raise ParameterError(
            "vertical record: the acceleration must be a finite 1-D array of >= 2 samples"
        )
    out = np.zeros(n)
    k = min(n, av.size)
    out[:k] = av[:k]
    return out


def span_vertical_shape(b: BridgeModel, x_m: float) -> NDArray[np.float64]:
    """The vertical sine modes' shapes sin(nπξ)·scale at x on its span: what the girders'
    ground-driven vertical modal response (the same on every span) gives there."""
    s = min(int(x_m // b.span_m), b.n_spans - 1)
    xi = x_m / b.span_m - s
    n = np.arange(1, b.n_vert + 1)
    return np.sin(n * math.pi * xi) * b.vert_scale


def spans_for_window(
    params: ModelParams,
    record_dt_s: float,
    window_s: tuple[float, float],
    speed_kmh: float,
    entry_offset_m: float = 0.0,
) -> int:
    """The spans a case needs: the train, the distance it travels over the pre-roll and the
    criterion window (both whole record samples), and ``bridge.end_spans`` spare spans at each
    end (what :class:`PreparedCase` builds unless ``bridge.n_spans`` is given)."""
    _, m = samples_and_steps(record_dt_s, params.solver.dt_s)
    n_pre = int(math.ceil(params.solver.preroll_s / record_dt_s - 1e-9))
    i0 = int(round(window_s[0] / record_dt_s))
    i1 = int(round(window_s[1] / record_dt_s))
    steps = (n_pre + i1 - i0) * m
    travel = speed_kmh / 3.6 * steps * (record_dt_s / m)  # as the case's steps × its step
    return spans_needed(params.bridge, params.train.train_length_m + travel + entry_offset_m)


def coupled_window(
    params: ModelParams,
    record_dt_s: float,
    duration_s: float,
    window_s: tuple[float, float],
    speed_kmh: float,
    entry_offset_m: float = 0.0,
    spatial: SpatialInput | None = None,
) -> tuple[float, float]:
    """The criterion window a case evaluates [s of record time]: the study's ``window_s``, or
    under a travelling wave whose window follows the train the times at which the train meets
    it (:func:`~railquake_cli.model.spatial_input.window_met_by_train`, clipped to the record;
    docs/model.md)."""
    t0, t1 = float(window_s[0]), float(window_s[1])
    if spatial is None or not spatial.follows_train:
        return (t0, t1)
    assert spatial.apparent_velocity_mps is not None
    p_b = params.bridge
    n_pre = int(math.ceil(params.solver.preroll_s / record_dt_s - 1e-9))

    def reference_x(a: float, b: float) -> float:
        n = p_b.n_spans
        if n is None:
            n = spans_for_window(params, record_dt_s, (a, b), speed_kmh, entry_offset_m)
        return SpatialInput.reference_support(n) * p_b.span_m

    a, b = window_met_by_train(
        (t0, t1),
        speed_mps=speed_kmh / 3.6,
        preroll_s=n_pre * record_dt_s,
        train_length_m=params.train.train_length_m,
        start_x_m=p_b.end_spans * p_b.span_m + entry_offset_m,
        reference_x_for=reference_x,
        apparent_velocity_mps=spatial.apparent_velocity_mps,
        direction=spatial.wave_direction,
    )
    return (max(a, 0.0), min(b, duration_s))


def support_grounds(
    motions: SupportMotions,
    steps_per_sample: int,
    n_grid: int,
    step_s: float,
    first_step: int = 0,
    scale: float = 1.0,
) -> NDArray[np.float64]:
    """Every support's ground acceleration, velocity and displacement on a step grid of
    ``n_grid`` steps of ``step_s``, ``steps_per_sample`` per sample of the motions, whose sample
    0 falls on grid step ``-first_step`` (a grid that starts ``first_step`` steps after it):
    ``scale`` times the motions, the acceleration linear between the samples and zero outside
    them, its velocity and displacement exact from rest (``ground_velocity_displacement``).
    Shape (3, n_supports, n_grid)."""
    steps = np.arange(motions.accel.shape[1]) * steps_per_sample - first_step
    out = np.empty((3, motions.accel.shape[0], n_grid))
    grid = np.arange(n_grid)
    for i, a in enumerate(motions.accel):
        a_i = np.interp(grid, steps, a * scale if scale != 1.0 else a, left=0.0, right=0.0)
        v_i, d_i = ground_velocity_displacement(a_i, step_s)
        out[0, i], out[1, i], out[2, i] = a_i, v_i, d_i
    return out


@dataclass(frozen=True)
class SpatialGround:
    """A spatially varying input on a case's step grid, for a unit PGA (``spatial_ground``)."""

    modal_load_all: NDArray[np.float64]
    """(n_grid, n_lat_modes) the lateral modes' load Σ_i Γ_ki·a_i(t) over the whole grid."""
    modal_load: NDArray[np.float64]
    """The same over the coupled run."""
    support_disp: NDArray[np.float64]
    """(n_coupled, n_supports) each support's ground displacement relative to the reference
    support's over the coupled run: the rails' pseudo-static part in the train's frame."""
    support_vel: NDArray[np.float64]
    """The same for the velocities."""
    obs_ground_all: NDArray[np.float64]
    """(3, n_grid) the ground under the observation point (its span's two supports, halved)."""
    ref_ground_all: NDArray[np.float64]
    """(3, n_grid) the reference support's ground: the train's frame."""
    frame: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]
    """The frame's acceleration, velocity and displacement over the coupled run."""


def spatial_ground(
    motions: SupportMotions,
    bridge: BridgeModel,
    steps_per_sample: int,
    n_grid: int,
    step_s: float,
    first_step: int,
    coupled: slice,
) -> SpatialGround:
    """The per-support input of a case (:class:`SpatialGround`) on its grid
    (:func:`support_grounds`), the coupled run the steps ``coupled`` of it."""
    gam = bridge.support_gamma
    assert gam is not None  # build_bridge sets it
    g = support_grounds(motions, steps_per_sample, n_grid, step_s, first_step)
    ref = motions.reference
    gload = np.ascontiguousarray(g[0].T) @ gam.T
    s_obs = bridge.n_spans // 2
    ref_all = np.ascontiguousarray(g[:, ref])
    return SpatialGround(
        modal_load_all=np.ascontiguousarray(gload),
        modal_load=np.ascontiguousarray(gload[coupled]),
        support_disp=np.ascontiguousarray((g[2, :, coupled] - g[2, ref, coupled]).T),
        support_vel=np.ascontiguousarray((g[1, :, coupled] - g[1, ref, coupled]).T),
        obs_ground_all=np.ascontiguousarray(0.5 * (g[:, s_obs] + g[:, s_obs + 1])),
        ref_ground_all=ref_all,
        frame=tuple(np.ascontiguousarray(ref_all[r, coupled]) for r in range(3)),  # type: ignore[arg-type]
    )
