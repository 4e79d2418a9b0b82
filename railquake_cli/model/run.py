"""One train–bridge–earthquake run (DESIGN.md §2.6): set a case up once, run it at many PGAs.

``prepare_case`` builds everything that does not depend on the earthquake amplitude (train
matrices and their factorisation, the bridge tuned to T1, the irregularity sample, the ground
acceleration resampled to the integration step); ``PreparedCase.run(pga_g)`` scales the record and
integrates. The limit search calls ``run`` about ten times per case, so the set-up is paid once.

Time line of a case (record time t, DESIGN §1 step 4):

* ``[0, t0 − preroll)``: the bridge alone (linear, modal) under the ground motion, from rest at
  the record's first sample. Linear in the amplitude, so it is computed once per case for a
  unit PGA and scaled by each run.
* ``[t0 − preroll, t1]``: the coupled train–bridge run. It starts from the bridge-alone state
  (the *hand-off*) with the train placed on the moving bridge following the rail laterally, and
  spends ``solver.preroll_s`` with the earthquake acting while the irregularity is faded in
  (cosine ramp over its first half) before the criterion window ``window_s = (t0, t1)``, where
  maxima and the criterion are evaluated. When t0 < preroll the run starts before the record,
  on a bridge at rest (zero ground motion before the first sample).
* ``(t1, t_end + tail]``: the bridge alone again, from the coupled run's final modal state,
  to the record's last sample plus a free-vibration tail of ``tail_s``.

The train's last axle starts ``bridge.end_spans`` spans into the bridge; the bridge is long
enough that the train stays on it to t1. The limit state's track-surface record
(:meth:`PreparedCase.track_record`) spans the whole record and the tail: absolute lateral
acceleration, velocity and displacement at the observation point, each the box average of the
integrator's values over its sample interval; velocity and displacement are the ground's own
(integrated from the record's first sample, exact for an acceleration linear between samples)
plus the bridge's relative response.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli import G_MPS2
from railquake_cli.errors import ParameterError, RunDiverged
from railquake_cli.model import integrator, twin
from railquake_cli.model.bridge import BridgeModel, build_bridge
from railquake_cli.model.contact import contact_vector
from railquake_cli.model.ground_input import (
    coupled_window,
    spans_for_window,
    spatial_ground,
    vertical_samples,
)
from railquake_cli.model.params import ModelParams
from railquake_cli.model.record_finish import TrackRecordFinish
from railquake_cli.model.run_result import RunResult, wheel_name
from railquake_cli.model.safe_stop import SafeRunStop, earliest_stop_s
from railquake_cli.model.spatial_input import SpatialInput, given_support_motions
from railquake_cli.model.track_record import (
    ground_velocity_displacement,
    samples_and_steps,
)

DEFAULT_TAIL_S = 8.0
"""Free-vibration tail after the record's last sample [s]: twice the longest default spectrum
period (4 s), so every oscillator of the spectra completes two cycles after the shaking."""


def one_blas_thread(fn):
    """Run ``fn`` with the BLAS libraries (numpy's and scipy's OpenBLAS/MKL) on one thread.

    A case's set-up does its linear algebra there (the bridge's eigen-solve, the car's K̂⁻¹, the
    Newton matrix), and a multi-threaded BLAS sums in another order: with two threads instead of
    one a run's max Q/P moves by ~1e-12 (tests/test_blas_threads.py). The numbers must not depend
    on the environment's OMP_NUM_THREADS / OPENBLAS_NUM_THREADS, the backend (a Dask worker sets
    no such variable) or whether the library is called through the CLI (which sets them to 1), so
    the set-up pins the thread count itself. Costs about 1 ms per call."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return wrapper


@functools.lru_cache(maxsize=16)
def bridge_cached(bridge_params, period_s: float, n_spans: int) -> BridgeModel:
    return build_bridge(bridge_params, period_s, n_spans)


@functools.lru_cache(maxsize=4)
def _vehicle_cached(train, contact, dt: float, theta: float):
    from railquake_cli.model.creep import static_creep_coefficients
    from railquake_cli.model.vehicle import build_car, static_equilibrium

    car = build_car(train)
    static = static_equilibrium(car, train, contact)
    wc = integrator.wilson_constants(dt, theta)
    Mdiag = np.ascontiguousarray(np.diag(car.M))
    khat = car.K + wc[0] * car.M + wc[1] * car.C
    khat_inv = np.ascontiguousarray(np.linalg.inv(khat))
    kc = static_creep_coefficients(train, contact)
    return car, static, Mdiag, khat_inv, kc


@functools.lru_cache(maxsize=4)
def _irregularity_cached(track, length_m: float):
    from railquake_cli.model.irregularity import sample_irregularity

    return sample_irregularity(track, length_m)


def _bumpstop_arguments(car, train) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The kernel's bump-stop arguments: the secondary lateral deflection rows (one per bogie,
    :func:`~railquake_cli.model.vehicle.secondary_lateral_vectors`) and [clearance, stiffness];
    clearance +inf when ``train.lateral_bumpstop_clearance_m`` is None (no stop: the kernel
    evaluates no force; the deflections are still recorded in the histories)."""
    from railquake_cli.model.vehicle import secondary_lateral_vectors

    gap = train.lateral_bumpstop_clearance_m
    par = np.array(
        [math.inf if gap is None else float(gap), float(train.lateral_bumpstop_stiffness_Npm)]
    )
    return secondary_lateral_vectors(car), par


def _maxwell_arguments(car) -> tuple[Any, Any, Any, Any, Any, Any, Any]:
    """The kernel's Maxwell-element arguments (``integrator.maxwell_csr`` of the stroke rows,
    then ``damper.law_arrays``); empty arrays when the car has none."""
    from railquake_cli.model.damper import law_arrays

    nd = car.n_dof
    rows = np.array([el.g for el in car.maxwell]).reshape(len(car.maxwell), nd)
    return (*integrator.maxwell_csr(rows), *law_arrays([el.damper for el in car.maxwell]))


def check_positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
        raise ParameterError(f"{name} = {value!r}: must be a finite number > 0")


class PreparedCase(TrackRecordFinish):
    """A case (record, speed, T1, window) ready to run at any PGA."""

    @one_blas_thread
    def __init__(
        self,
        params: ModelParams,
        record_accel_g: NDArray[np.float64],
        record_dt_s: float,
        speed_kmh: float,
        period_s: float,
        window_s: tuple[float, float] | None = None,
        tail_s: float = DEFAULT_TAIL_S,
        entry_offset_m: float = 0.0,
        geometry_table_max_bytes: int | None = None,
        safe_stop: SafeRunStop | None = None,
        vertical_accel_g: NDArray[np.float64] | None = None,
        spatial: SpatialInput | None = None,
        support_accel_g: NDArray[np.float64] | None = None,
    ) -> None:
        params.validate()
        if not (math.isfinite(entry_offset_m) and entry_offset_m >= 0):
            raise ParameterError(
                f"entry_offset_m = {entry_offset_m!r}: must be a finite number >= 0"
            )
        check_positive("speed_kmh", speed_kmh)
        check_positive("period_s", period_s)
        check_positive("record dt_s", record_dt_s)
        acc = np.asarray(record_accel_g, dtype=np.float64)
        if acc.ndim != 1 or acc.size < 2 or not np.all(np.isfinite(acc)):
            raise ParameterError(
                "record: the acceleration must be a finite 1-D array of >= 2 samples"
            )
        if geometry_table_max_bytes is None:
            geometry_table_max_bytes = integrator.GEOMETRY_CACHE_MAX_BYTES
        if not (isinstance(geometry_table_max_bytes, int) and geometry_table_max_bytes >= 0):
            raise ParameterError(
                f"geometry_table_max_bytes = {geometry_table_max_bytes!r}: must be an integer >= 0"
            )
        self.geometry_table_max_bytes = geometry_table_max_bytes
        self.params = params
        self.speed_kmh = float(speed_kmh)
        self.period_s = float(period_s)
        self.speed_mps = speed_kmh / 3.6
        duration = (acc.size - 1) * record_dt_s
        t0, t1 = (0.0, duration) if window_s is None else (float(window_s[0]), float(window_s[1]))
        if not (0.0 <= t0 < t1 <= duration + 1e-9):
            raise ParameterError(
                f"window_s = ({t0}, {t1}): must satisfy 0 <= start < end <= record duration {duration:.3f} s"
            )
        if not (math.isfinite(tail_s) and tail_s >= 0):
            raise ParameterError(f"tail_s = {tail_s!r}: must be a finite number >= 0")
        sol = params.solver
        # track-surface output: r samples per record sample so that its step is <= 5 ms;
        # integration: m steps per record sample, a multiple of r
        r, m = samples_and_steps(record_dt_s, sol.dt_s)
        self.dt_s = record_dt_s / m
        self.sample_every = m // r
        self.track_dt_s = record_dt_s / r
        # the pre-roll is a whole number of record samples, so the hand-off falls on a sample
        n_pre = int(math.ceil(sol.preroll_s / record_dt_s - 1e-9))
        self.preroll_steps = n_pre * m
        self.ramp_steps = max(1, self.preroll_steps // 2)
        train = params.train
        p_b = params.bridge
        t0, t1 = coupled_window(
            params, record_dt_s, duration, (t0, t1), self.speed_kmh, entry_offset_m, spatial
        )
        self.window_s = (t0, t1)
        i0 = int(round(t0 / record_dt_s))
        i1 = int(round(t1 / record_dt_s))
        self.record_index = (i0, i1)
        window_steps = (i1 - i0) * m
        self.n_steps = self.preroll_steps + window_steps
        self.n_samples = (i1 - i0) * r + 1
        pga = float(np.max(np.abs(acc)))
        if pga <= 0:
            raise ParameterError("record: all samples are zero, it cannot be scaled to a PGA")
        self.record_pga_g = pga
        n_needed = spans_for_window(params, record_dt_s, (t0, t1), self.speed_kmh, entry_offset_m)
        n_spans = p_b.n_spans if p_b.n_spans is not None else n_needed
        if n_spans < n_needed:
            raise ParameterError(
                f"bridge.n_spans = {n_spans}: the train and the analysed window need {n_needed} spans"
            )
        self.bridge = bridge_cached(p_b, self.period_s, n_spans)
        b = self.bridge
        # a spatially varying input: every support's motion, the record at the reference support
        # (model/spatial_input.py); the supports the wave reaches first move before the record
        self.spatial = spatial
        lead = lag = 0
        motions = None
        if support_accel_g is not None and (spatial is None or not spatial.given):
            raise ParameterError(
                "support_accel_g: given support motions need SpatialInput(given=True)"
            )
        if spatial is not None:
            motions = (
                given_support_motions(
                    np.asarray(support_accel_g, dtype=np.float64) / pga * G_MPS2,
                    record_dt_s,
                    b.n_spans,
                )
                if spatial.given and support_accel_g is not None
                else spatial.motions(acc / pga * G_MPS2, record_dt_s, b)
            )
            lead = int(round(-motions.t0_s / record_dt_s))
            lag = motions.accel.shape[1] - acc.size - lead
        # the whole record's step grid: step n at record time n·dt, from n_lo = min(0, start of
        # the coupled run) to the record's end plus the tail; zero ground motion outside the record
        n_rec = (acc.size - 1) * m
        self.tail_steps = int(math.ceil(tail_s / record_dt_s - 1e-9)) * m
        self.tail_s = self.tail_steps * self.dt_s
        n_c = i0 * m - self.preroll_steps
        n_lo = min(0, n_c, -lead * m)
        n_hi = n_rec + self.tail_steps + lag * m
        self._n_lo, self._n_c, self._n_e, self._n_hi = n_lo, n_c, n_c + self.n_steps, n_hi
        self.coupled_s = (n_c * self.dt_s, self._n_e * self.dt_s)
        ag_all = np.zeros(n_hi - n_lo + 1)
        ag_all[-n_lo : -n_lo + n_rec + 1] = np.interp(
            np.arange(n_rec + 1), np.arange(acc.size) * m, acc / pga * G_MPS2
        )
        vg_all, dg_all = ground_velocity_displacement(ag_all, self.dt_s)
        # unit ground motion (PGA = 1 g) at every integration step [m/s², m/s, m]
        self._ground_unit = np.ascontiguousarray(np.vstack([ag_all, vg_all, dg_all]))
        sl = slice(n_c - n_lo, n_c - n_lo + self.n_steps + 1)
        self._ag_unit = np.ascontiguousarray(ag_all[sl])
        self._vg_unit = np.ascontiguousarray(vg_all[sl])
        self._dg_unit = np.ascontiguousarray(dg_all[sl])
        self._n_track_all = (n_hi - n_lo) // self.sample_every + 1
        self._track_skip = (-n_lo) // self.sample_every  # samples before the record's start
        # the vertical ground motion, on the same grid, scaled by the horizontal's factor
        self.vertical = vertical_accel_g is not None
        if vertical_accel_g is not None:
            agv_all = np.zeros_like(ag_all)
            agv_all[-n_lo : -n_lo + n_rec + 1] = np.interp(
                np.arange(n_rec + 1),
                np.arange(acc.size) * m,
                vertical_samples(vertical_accel_g, acc.size) / pga * G_MPS2,
            )
            vgv_all, dgv_all = ground_velocity_displacement(agv_all, self.dt_s)
            self._vground_unit = np.ascontiguousarray(np.vstack([agv_all, vgv_all, dgv_all]))
            self._agv_unit = np.ascontiguousarray(agv_all[sl])

        # train
        car, static, Mdiag, khat_inv, kc = _vehicle_cached(
            train, params.contact, self.dt_s, sol.theta
        )
        self.car = car
        self.static = static
        self.support_motions = None
        if motions is not None:
            self._spatial_setup(motions, n_lo, n_hi, n_c, m, lead)
        else:
            self._gload_all = np.zeros((0, max(b.n_lat_modes, 1)))
            self._gload_unit = self._gload_all
            self._sdisp_unit = np.zeros((0, 1))
            self._svel_unit = np.zeros((0, 1))
        if self.vertical:
            # the girders' vertical modes under the vertical ground alone (every span alike),
            # over the whole grid for a unit PGA: rows η, η̇, η̈ × steps × modes
            kv = slice(b.vert_offset, b.vert_offset + b.n_vert)
            hist = np.zeros((3, ag_all.size, b.n_vert))
            (
                integrator.modal_ground_history_numba
                if sol.kernel == "numba"
                else twin.modal_ground_history_numpy
            )(
                self.dt_s, sol.theta, self._vground_unit[0], b.omega_rps[kv], b.zeta[kv],
                b.vertical_participation(), hist,
            )  # fmt: skip
            self._girder_v_unit = hist
            self._qgv_unit = np.ascontiguousarray(hist[0, sl])
            self._vsm = np.ascontiguousarray(b.rail_vertical_shapes())
        else:
            self._agv_unit = np.zeros(0)
            self._qgv_unit = np.zeros((0, max(b.n_vert, 1)))
            self._vsm = np.zeros((max(b.n_vert, 1), 2))
        x_tail0 = p_b.end_spans * p_b.span_m + entry_offset_m
        ws_x = np.ascontiguousarray(car.wheelset_x_m, dtype=np.float64)
        n_cars = train.cars
        car_x = x_tail0 - ws_x.min() + (n_cars - 1 - np.arange(n_cars)) * train.car_spacing_m
        self._car_x0 = np.ascontiguousarray(car_x, dtype=np.float64)
        self._ws_x = ws_x
        self._U0 = np.ascontiguousarray(np.tile(static.q0, (n_cars, 1)))
        self._Mdiag = Mdiag
        self._C = np.ascontiguousarray(car.C)
        self._khat_inv = khat_inv
        self._ws_dofs = np.ascontiguousarray(car.wheelset_dofs.reshape(-1), dtype=np.int64)
        lat_mass = np.zeros(car.M.shape[0])
        for i, name in enumerate(car.dof_names):
            if name.endswith(".y"):
                lat_mass[i] = car.M[i, i]
        self._lat_mass = lat_mass
        self._Fgrav = np.ascontiguousarray(car.gravity_N, dtype=np.float64)
        vert_mass = np.zeros(car.M.shape[0])
        for i, name in enumerate(car.dof_names):
            if name.endswith(".z"):
                vert_mass[i] = car.M[i, i]
        self._vert_mass = vert_mass
        kg = car.K_gravity if car.K_gravity is not None else np.zeros_like(car.M)
        self._Kgrav = np.ascontiguousarray(kg, dtype=np.float64)
        self._body_y = list(car.dof_names).index("body.y")
        self._stop_g, self._stop_par = _bumpstop_arguments(car, train)
        self._maxwell = _maxwell_arguments(car)
        cp = contact_vector(train, params.contact, kc)
        self._cp = cp
        self._nws = integrator.contact_newton_matrix(
            khat_inv, self._ws_dofs, cp, self.speed_mps, self.dt_s, sol.theta
        )
        # track
        # the sample's values at x do not depend on its length: round the length up to whole
        # kilometres so that cases with different bridge lengths share one cached sample
        irr = _irregularity_cached(
            params.track, 1000.0 * math.ceil((self.bridge.length_m + 10.0) / 1000.0)
        )
        self.irregularity = irr
        self._irr = np.ascontiguousarray(
            np.vstack(
                [irr.left_lateral_m, irr.right_lateral_m, irr.left_vertical_m, irr.right_vertical_m]
            ),
            dtype=np.float64,
        )
        self._irr_x0 = float(irr.x0_m)
        self._irr_dx = float(irr.dx_m)
        # observation point: mid-span of the middle span, rail level, track centre-line
        b = self.bridge
        self.observation_x_m = (b.n_spans // 2 + 0.5) * b.span_m
        obs, obs_v = b.shape_at(self.observation_x_m, p_b.track_offset_m, p_b.rail_height_m)
        self._obs = np.ascontiguousarray(obs)
        self._obs_v = np.ascontiguousarray(obs_v if self.vertical else np.zeros_like(obs_v))
        self._obs_v_modes = np.ascontiguousarray(np.flatnonzero(self._obs_v), dtype=np.int64)
        self._bgeo = np.array([b.span_m, p_b.track_offset_m, p_b.rail_height_m])
        self._lat_phi = np.ascontiguousarray(b.lat_phi)
        self._obs_modes = np.ascontiguousarray(np.flatnonzero(self._obs), dtype=np.int64)
        self._lat_modes = np.arange(b.n_lat_modes, dtype=np.int64)
        # the bridge alone before the coupled run, for a unit PGA (scaled by each run)
        self._pre_sums = np.zeros((4, self._n_track_all))
        self._pre_state = np.zeros((3, b.n_modes))
        self._geo: tuple[Any, Any, Any] | None = None  # the geometry table, made at the first run
        if n_c > n_lo:
            self._pre_state[2] = -b.gamma * self._ground_unit[0, 0]
            if self.spatial is not None:
                self._pre_state[2, : b.n_lat_modes] = -self._gload_all[0]
            self._bridge_alone(0, n_c - n_lo, self._lat_modes, self._pre_state, self._pre_sums, 0)
        cr = params.criterion
        inf = math.inf
        self._limits = np.array(
            [
                cr.derailment_coefficient if cr.derailment_coefficient is not None else inf,
                cr.unloading_rate if cr.unloading_rate is not None else inf,
                cr.wheelset_lateral_force_N if cr.wheelset_lateral_force_N is not None else inf,
            ]
        )
        self._min_dur_steps = max(1, int(math.ceil(cr.min_duration_s / self.dt_s - 1e-9)))
        self._qp_avg_steps = 1
        eval_s = cr.evaluation_window_time_s(self.speed_mps)
        if cr.evaluation == "min_duration" and eval_s is not None:
            self._min_dur_steps = max(
                self._min_dur_steps, int(math.ceil(eval_s / self.dt_s - 1e-9))
            )
        elif cr.evaluation == "moving_average" and eval_s is not None:
            self._qp_avg_steps = max(1, int(round(eval_s / self.dt_s)))
        # the safe-run stop (model/safe_stop.py): [earliest step, margin, quiet steps]; off: an
        # earliest step the run never reaches
        self.safe_stop = safe_stop
        self._safe_stop = np.array([self.n_steps + 1.0, 0.5, 0.0])
        self.earliest_stop_s = math.inf
        if safe_stop is not None:
            t_stop = earliest_stop_s(safe_stop, acc, record_dt_s, self.period_s, p_b.damping_ratio)
            self.earliest_stop_s = t_stop
            if math.isfinite(t_stop):
                s_from = self.preroll_steps + int(math.ceil((t_stop - t0) / self.dt_s - 1e-9))
                self._safe_stop = np.array(
                    [
                        float(max(s_from, self.preroll_steps)),
                        safe_stop.margin,
                        float(int(math.ceil(safe_stop.quiet_s / self.dt_s - 1e-9))),
                    ]
                )

    def _spatial_setup(
        self, motions: Any, n_lo: int, n_hi: int, n_c: int, m: int, lead: int
    ) -> None:
        """The per-support input on the whole grid for a unit PGA: the lateral modes' load
        Σ_i Γ_ki·a_i(t) (``_gload_all``), the supports' displacements and velocities relative to
        the reference support's over the coupled run (``_sdisp_unit``, ``_svel_unit``: the rails'
        pseudo-static part in the train's frame, which moves with the reference ground), and the
        ground under the observation point (``_obs_ground_all``: its span's two supports,
        interpolated)."""
        g = spatial_ground(
            motions, self.bridge, m, n_hi - n_lo + 1, self.dt_s, lead * m + n_lo,
            slice(n_c - n_lo, n_c - n_lo + self.n_steps + 1),
        )  # fmt: skip
        self._sdisp_unit, self._svel_unit = g.support_disp, g.support_vel
        self._gload_all, self._gload_unit = g.modal_load_all, g.modal_load
        self._obs_ground_all, self._ref_ground_all = g.obs_ground_all, g.ref_ground_all
        # the train's frame is the reference support's ground as the supports' motions give it
        # (the record's grid ends its last sample as they do, so that the frame, the
        # observation point's ground and the modal loads agree after the record too)
        self._ground_unit = g.ref_ground_all
        self._ag_unit, self._vg_unit, self._dg_unit = g.frame
        self.support_motions = motions

    def ground_accel_mps2(self, pga_g: float) -> NDArray[np.float64]:
        """The ground acceleration at every integration step of the coupled run for this PGA
        [m/s²]."""
        return self._ag_unit * pga_g

    def _bridge_alone(
        self,
        i_from: int,
        i_to: int,
        modes: NDArray[np.int64],
        state: NDArray[np.float64],
        sums: NDArray[np.float64],
        track_from: int,
        scale: float = 1.0,
        ground: NDArray[np.float64] | None = None,
        obs: NDArray[np.float64] | None = None,
        gamma: NDArray[np.float64] | None = None,
    ) -> None:
        """Integrate the bridge alone from whole-grid step ``i_from`` to ``i_to`` (indices from
        n_lo) under ``scale`` × the unit ground motion, adding to the box sums ``sums`` (the
        ground motion rows, observation vector and participations may be given: by default the
        transverse ones)."""
        sol = self.params.solver
        b = self.bridge
        spatial_load = ground is None and self.spatial is not None
        ground = self._ground_unit if ground is None else ground
        g = ground[:, i_from : i_to + 1] * scale
        gload = (
            np.ascontiguousarray(self._gload_all[i_from : i_to + 1] * scale)
            if spatial_load
            else np.zeros((0, 1))
        )
        kernel = (
            integrator.bridge_alone_kernel_numba
            if sol.kernel == "numba"
            else twin.bridge_alone_kernel_numpy
        )
        kernel(
            i_to - i_from, self.dt_s, sol.theta, np.ascontiguousarray(g[0]),
            np.ascontiguousarray(g[1]), np.ascontiguousarray(g[2]), b.omega_rps, b.zeta,
            b.gamma if gamma is None else gamma, modes, state,
            self._obs if obs is None else obs, i_from, track_from, self.sample_every,
            sums[0], sums[1], sums[2], sums[3], gload,
        )  # fmt: skip

    def handoff_state(self, pga_g: float) -> NDArray[np.float64]:
        """The bridge's modal state (rows q, q̇, q̈) where the coupled run starts, for this PGA."""
        return self._pre_state * pga_g

    def _train_on_moving_bridge(
        self, q: NDArray[np.float64], qd: NDArray[np.float64], pga_g: float = 0.0
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The train's initial state relative to the ground: the static state shifted laterally
        so that every body's centre follows the rail's lateral position (and velocity, with the
        convective term V·∂y/∂x) below it at the hand-off. No yaw or roll is imposed."""
        U0 = self._U0.copy()
        V0 = np.zeros_like(U0)
        spatial = self.spatial is not None and pga_g != 0.0
        if not (np.any(q) or np.any(qd) or spatial):
            return U0, V0
        b = self.bridge
        p_b = self.params.bridge
        names = list(self.car.dof_names)
        ws_x = self._ws_x
        body_x = {"body": 0.0}
        body_x["bogie0"] = 0.5 * (ws_x[0] + ws_x[1])
        body_x["bogie1"] = 0.5 * (ws_x[2] + ws_x[3])
        for w in range(ws_x.size):
            body_x[f"ws{w}"] = float(ws_x[w])
        h = 0.01
        for c, xc in enumerate(self._car_x0):
            for body, xb in body_x.items():
                x = float(xc + xb)
                lat, _ = b.shape_at(x, p_b.track_offset_m, p_b.rail_height_m)
                lat_f, _ = b.shape_at(x + h, p_b.track_offset_m, p_b.rail_height_m)
                i = names.index(f"{body}.y")
                U0[c, i] += float(lat @ q)
                V0[c, i] = float(lat @ qd) + self.speed_mps * float((lat_f - lat) @ q) / h
                if spatial:
                    # the rail's pseudo-static part: its span's supports' grounds relative to the
                    # reference support's (the train's frame)
                    d0 = self._sdisp_unit[0] * pga_g
                    v0 = self._svel_unit[0] * pga_g
                    xs = np.array([x, x + h])
                    u = b.pseudo_static_lateral(d0, xs)
                    U0[c, i] += float(u[0])
                    V0[c, i] += float(b.pseudo_static_lateral(v0, xs[:1])[0])
                    V0[c, i] += self.speed_mps * float(u[1] - u[0]) / h
        return U0, V0

    def run(self, pga_g: float, stop_on_exceed: bool = True, histories: bool = False) -> RunResult:
        """Integrate the case with the record scaled to ``pga_g`` [g]."""
        if not (math.isfinite(pga_g) and pga_g >= 0):
            raise ParameterError(f"pga_g = {pga_g!r}: must be a finite number >= 0")
        sol = self.params.solver
        b = self.bridge
        n_ws = self.params.train.cars * self._ws_x.size
        ns = self.n_samples
        if histories:
            hq = np.zeros((ns, 2 * n_ws))
            hp = np.zeros((ns, 2 * n_ws))
            hdy = np.zeros((ns, n_ws))
            hbody = np.zeros((ns, self.params.train.cars))
            hstop = np.zeros((ns, self.params.train.cars * self._stop_g.shape[0]))
        else:
            hq = hp = np.zeros((1, 2 * n_ws))
            hdy = np.zeros((1, n_ws))
            hbody = np.zeros((1, self.params.train.cars))
            hstop = np.zeros((1, self.params.train.cars * self._stop_g.shape[0]))
        kernel = integrator.run_kernel_numba if sol.kernel == "numba" else twin.run_kernel_numpy
        ag, vg, dg, sums, hand, U0, V0 = self.run_inputs(pga_g)
        state_end = np.zeros((3, b.n_modes))
        track_from = self.track_from
        # the vertical track motion's box sums (the train's part; before the coupled run zero)
        sums_v = np.zeros((4, self._n_track_all if self.vertical else 1))
        t_start = time.perf_counter()
        stats = kernel(
            self.n_steps, self.dt_s, sol.theta, self.preroll_steps, self.ramp_steps,
            self.sample_every, ag, vg, dg,
            self._Mdiag, self._C, self._khat_inv, self._ws_dofs, self._lat_mass, self._Fgrav,
            self._car_x0, self._ws_x, self.speed_mps, U0, V0, self._body_y, self._cp,
            self._stop_g, self._stop_par, *self._maxwell,
            b.n_spans, self._bgeo, b.omega_rps, b.zeta, b.gamma, self._lat_phi,
            b.n_lat_modes, b.n_lat_local, b.vert_offset, b.n_vert, b.vert_scale, b.tors_offset,
            b.n_tors, b.tors_scale, self._obs, np.ascontiguousarray(hand[0]),
            np.ascontiguousarray(hand[1]), self._irr, self._irr_x0, self._irr_dx,
            self._limits, self._min_dur_steps, self._qp_avg_steps, bool(stop_on_exceed),
            sol.tolerance_N,
            sol.max_iterations, sol.divergence_m, self._nws, sol.iteration == "newton",
            self._n_c - self._n_lo, track_from, sums[0], sums[1], sums[2], sums[3], state_end,
            ns, bool(histories), hq, hp, hdy, hbody, hstop, *self._geometry_table(),
            self._safe_stop, self._agv_unit * pga_g, self._vert_mass, self._Kgrav,
            self._qgv_unit * pga_g, self._vsm, self._obs_v, sums_v, self._gload_unit * pga_g,
            self._sdisp_unit * pga_g, self._svel_unit * pga_g,
        )  # fmt: skip
        wall = time.perf_counter() - t_start
        hist = (hq, hp, hdy, hbody, hstop) if histories else None
        result = self.run_result(pga_g, stats, sums, state_end, wall, hist, ag)
        if self.vertical:
            result = dataclasses.replace(result, track_sums_vertical=sums_v)
        return result

    def _geometry_table(self) -> tuple[Any, Any, Any]:
        """The case's geometry table (``integrator.geometry_table``), made at the first run and
        filled by it; the same for every run of the case."""
        table = self._geo
        if table is None:
            b = self.bridge
            nsin = max(b.n_lat_local, b.n_vert, b.n_tors)
            n_ws = self.params.train.cars * self._ws_x.size
            table = integrator.geometry_table(
                self.n_steps, n_ws, nsin, self.geometry_table_max_bytes
            )
            self._geo = table
        return table

    @property
    def track_from(self) -> int:
        """The first coupled step whose track values enter the box sums (0 when the coupled run
        starts the record, 1 when the bridge-alone part has added step 0 already)."""
        return 1 if self._n_c > self._n_lo else 0

    def run_inputs(self, pga_g: float) -> tuple[NDArray[np.float64], ...]:
        """What one run at ``pga_g`` starts from: the ground acceleration, velocity and
        displacement of the coupled steps, the track box sums so far (the bridge alone before the
        coupled run), the bridge's hand-off state (q, q̇, q̈) and the train's initial state U0,
        V0 (:meth:`run`)."""
        ag = self.ground_accel_mps2(pga_g)
        vg = self._vg_unit * pga_g
        dg = self._dg_unit * pga_g
        sums = self._pre_sums.copy()
        sums[:3] *= pga_g  # the weights (row 3) do not scale
        hand = self.handoff_state(pga_g)
        U0, V0 = self._train_on_moving_bridge(hand[0], hand[1], pga_g)
        return ag, vg, dg, sums, hand, U0, V0

    def run_result(
        self,
        pga_g: float,
        stats: NDArray[np.float64],
        sums: NDArray[np.float64],
        state_end: NDArray[np.float64],
        wall: float,
        hist_arrays: tuple[NDArray[np.float64], ...] | None = None,
        ag: NDArray[np.float64] | None = None,
    ) -> RunResult:
        """The :class:`RunResult` of a run from the kernel's stats, the track sums and the
        bridge's final state (either kernel); raises :class:`RunFailure` when it diverged. With
        histories (the kernel's history arrays), ``ag`` is the run's ground acceleration."""
        sol = self.params.solver
        if stats[integrator.S_DIVERGED] > 0:
            t_fail = self.window_s[0] + (stats[integrator.S_STEPS] - self.preroll_steps) * self.dt_s
            raise RunDiverged(
                f"run diverged at record time {t_fail:.3f} s "
                f"(a displacement exceeded {sol.divergence_m} m or became NaN) at pga {pga_g} g",
                time_s=float(t_fail),
                pga_g=float(pga_g),
            )
        n_done = int(stats[integrator.S_SAMPLES])
        safe_stopped = stats[integrator.S_SAFE_STOP] > 0
        completed = (
            int(stats[integrator.S_STEPS]) == self.n_steps and not stats[integrator.S_STOPPED] > 0
        ) or bool(safe_stopped)
        # the window's track acceleration (t0 .. t0 + (n_done − 1)·track_dt)
        k0 = (self._n_c - self._n_lo + self.preroll_steps) // self.sample_every
        w_win = sums[3, k0 : k0 + n_done]
        window_accel = sums[0, k0 : k0 + n_done] / np.where(w_win > 0, w_win, 1.0)
        if self.spatial is not None:
            window_accel = window_accel + self._obs_ground_shift()[0, k0 : k0 + n_done] * pga_g
        step_max = int(stats[integrator.S_STEP_MAX])
        t_max = self.window_s[0] + (step_max - self.preroll_steps) * self.dt_s
        hist: dict[str, NDArray[np.float64]] | None = None
        if hist_arrays is not None:
            hq, hp, hdy, hbody, hstop = hist_arrays
            hist = {
                "time_s": self.window_s[0]
                + np.arange(n_done, dtype=np.float64) * (self.dt_s * self.sample_every),
                "Q_N": hq[:n_done],
                "P_N": hp[:n_done],
                "wheel_rail_dy_m": hdy[:n_done],
                "body_lateral_accel_mps2": hbody[:n_done],
                "secondary_lateral_deflection_m": hstop[:n_done],
                "ground_accel_mps2": (ag if ag is not None else self.ground_accel_mps2(pga_g))[
                    self.preroll_steps :: self.sample_every
                ][:n_done],
            }
        max_qp = float(stats[integrator.S_MAX_QP])
        exceedance = None
        if stats[integrator.S_EXCEEDED] > 0:
            kind = int(stats[integrator.S_EXC_KIND])
            if kind == 1:
                mode = (
                    "wheel_lift"
                    if stats[integrator.S_EXC_LIFTED] > 0
                    else "flange_climb"
                    if stats[integrator.S_EXC_FLANGE] > 0
                    else "lateral_force"
                )
            else:
                mode = "unloading" if kind == 2 else "wheelset_force"
            exceedance = {
                "mode": mode,
                "wheel": wheel_name(int(stats[integrator.S_EXC_WHEEL]), self._ws_x.size),
                "time_s": float(
                    self.window_s[0]
                    + (stats[integrator.S_EXC_STEP] - self.preroll_steps) * self.dt_s
                ),
            }
        return RunResult(
            max_qp=max_qp if max_qp > -1e299 else 0.0,
            criterion_exceeded=bool(stats[integrator.S_EXCEEDED] > 0),
            time_of_max_s=float(t_max),
            wheel_of_max=wheel_name(int(stats[integrator.S_WHEEL_MAX]), self._ws_x.size),
            max_unloading=float(stats[integrator.S_MAX_UNL]),
            max_wheelset_lateral_N=float(stats[integrator.S_MAX_H]),
            track_accel_mps2=np.ascontiguousarray(window_accel),
            track_dt_s=self.track_dt_s,
            steps=int(stats[integrator.S_STEPS]),
            nonconverged_steps=int(stats[integrator.S_NONCONV]),
            stopped_early=bool(stats[integrator.S_STOPPED] > 0),
            wall_s=wall,
            max_iterations=int(stats[integrator.S_MAX_ITER]),
            iterations=int(stats[integrator.S_ITER_SUM]),
            histories=hist,
            pga_g=float(pga_g),
            track_sums=sums,
            bridge_state_end=state_end,
            completed=completed,
            safe_stopped=bool(safe_stopped),
            exceedance=exceedance,
        )


def prepare_case(
    params: ModelParams,
    record_accel_g: NDArray[np.float64],
    record_dt_s: float,
    speed_kmh: float,
    period_s: float,
    window_s: tuple[float, float] | None = None,
    tail_s: float = DEFAULT_TAIL_S,
    entry_offset_m: float = 0.0,
    geometry_table_max_bytes: int | None = None,
    safe_stop: SafeRunStop | None = None,
    vertical_accel_g: NDArray[np.float64] | None = None,
    spatial: SpatialInput | None = None,
    support_accel_g: NDArray[np.float64] | None = None,
) -> PreparedCase:
    """Set up one case (record, speed, T1, window, tail); see :class:`PreparedCase`.
    ``entry_offset_m`` moves the train's starting position forward along the bridge [m] (the
    entry phase of a realization); ``geometry_table_max_bytes`` caps the case's geometry table
    (``integrator.geometry_table``; None: ``integrator.GEOMETRY_CACHE_MAX_BYTES``, 0: no table),
    which changes no result; ``safe_stop``: the safe-run stop (None: off);
    ``vertical_accel_g``: the vertical component of the same recording [g] at the record's step
    (None: none), scaled by the horizontal's factor; ``spatial``: a spatially varying transverse
    input (None: the record at every support); ``support_accel_g``: with
    ``SpatialInput(given=True)``, every support's given motion [g] (n_spans + 1 rows, the
    reference support's the record), scaled by the record's factor."""
    return PreparedCase(
        params,
        record_accel_g,
        record_dt_s,
        speed_kmh,
        period_s,
        window_s,
        tail_s,
        entry_offset_m,
        geometry_table_max_bytes,
        safe_stop,
        vertical_accel_g,
        spatial,
        support_accel_g,
    )
