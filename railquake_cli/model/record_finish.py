"""The whole-record track record of a completed run (:meth:`TrackRecordFinish.track_record`):
after the coupled run the bridge rings on alone, from its final modal state, to the record's end
plus the tail; the ground's own motion, the observation point's offset from the reference
support (spatially varying input) and the vertical motion the train does not change are added.
A part of :class:`~railquake_cli.model.run.PreparedCase` (a base class of it): it reads the
case's prepared arrays and its bridge-alone integrator."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import ParameterError
from railquake_cli.model.ground_input import span_vertical_shape
from railquake_cli.model.track_record import TrackRecord, box_average, vertical_fields

if TYPE_CHECKING:
    from railquake_cli.model.run_result import RunResult


class TrackRecordFinish:
    """The track record's finishing, for :class:`~railquake_cli.model.run.PreparedCase`."""

    # set by PreparedCase.__init__
    bridge: Any
    spatial: Any
    vertical: bool
    observation_x_m: float
    sample_every: int
    track_dt_s: float
    window_s: tuple[float, float]
    coupled_s: tuple[float, float]
    tail_s: float
    _n_lo: int
    _n_c: int
    _n_hi: int
    _n_track_all: int
    _track_skip: int
    _obs_modes: NDArray[np.int64]
    _obs_v: NDArray[np.float64]
    _obs_v_modes: NDArray[np.int64]
    _girder_v_unit: NDArray[np.float64]
    _vground_unit: NDArray[np.float64]
    _ground_unit: NDArray[np.float64]
    _obs_ground_all: NDArray[np.float64]
    _ref_ground_all: NDArray[np.float64]
    _bridge_alone: Any

    def track_record(self, run: RunResult) -> TrackRecord:
        """The whole-record track-surface motion of a completed run (the bridge alone after the
        coupled run, from its final modal state, to the record's end plus the tail)."""
        if run.track_sums is None or run.bridge_state_end is None or not run.completed:
            raise ParameterError(
                "track_record: the run stopped early or diverged; only a completed run has a "
                "whole-record track record"
            )
        sums = run.track_sums.copy()
        state = run.bridge_state_end.copy()
        n_end = self._n_c + run.steps  # the coupled run's last step (the window's end unless the
        # safe-run stop ended it earlier)
        if self._n_hi > n_end:
            self._bridge_alone(
                n_end - self._n_lo,
                self._n_hi - self._n_lo,
                self._obs_modes,
                state,
                sums,
                1,
                scale=run.pga_g,
            )
        w = sums[3, self._track_skip :]
        out = sums[:3, self._track_skip :] / np.where(w > 0, w, 1.0)
        ground = self._ground_track_unit()[:, self._track_skip :] * run.pga_g
        if self.spatial is not None:
            # the kernels add the reference support's ground; the observation point's is its
            # span's two supports' (the bridge's motion relative to it is the dynamic part)
            shift = self._obs_ground_shift()[:, self._track_skip :] * run.pga_g
            out = out + shift
            ground = ground + shift
        vertical: dict[str, NDArray[np.float64]] = {}
        if self.vertical and run.track_sums_vertical is not None:
            sums_v = run.track_sums_vertical.copy()
            state_v = run.bridge_state_end.copy()
            if self._n_hi > n_end:
                # the train's part of the girders' vertical motion rings on unforced (the
                # ground's part is added below)
                n_grid = self._n_hi - self._n_lo + 1
                zero = np.zeros((3, n_grid))
                self._bridge_alone(
                    n_end - self._n_lo, self._n_hi - self._n_lo, self._obs_v_modes, state_v,
                    sums_v, 1, ground=zero, obs=self._obs_v, gamma=np.zeros_like(self.bridge.gamma),
                )  # fmt: skip
            train_v = sums_v[:3, self._track_skip :] / np.where(w > 0, w, 1.0)
            vunit = self._vertical_track_unit()[:, self._track_skip :] * run.pga_g
            vertical = vertical_fields(train_v + vunit[:3] + vunit[3:6], vunit[3:6])
        return TrackRecord(
            accel_mps2=np.ascontiguousarray(out[0]),
            velocity_mps=np.ascontiguousarray(out[1]),
            displacement_m=np.ascontiguousarray(out[2]),
            dt_s=self.track_dt_s,
            window_s=self.window_s,
            coupled_s=self.coupled_s,
            tail_s=self.tail_s,
            ground_accel_mps2=np.ascontiguousarray(ground[0]),
            ground_velocity_mps=np.ascontiguousarray(ground[1]),
            ground_displacement_m=np.ascontiguousarray(ground[2]),
            **vertical,
        )

    def _vertical_track_unit(self) -> NDArray[np.float64]:
        """The vertical motion at the observation point that the train does not change, for a
        unit PGA, averaged over each track sample as the kernels' box sums are: rows the girder's
        ground-driven vertical acceleration, velocity, displacement relative to the ground, then
        the vertical ground's own acceleration, velocity, displacement."""
        cached = getattr(self, "_vertical_track_cache", None)
        if cached is None:
            b = self.bridge
            shape = span_vertical_shape(b, self.observation_x_m)
            girder = np.stack([self._girder_v_unit[r] @ shape for r in (2, 1, 0)])
            cached = box_average(
                np.vstack([girder, self._vground_unit]), self.sample_every, self._n_track_all
            )
            self._vertical_track_cache = cached
        return cached

    def _obs_ground_shift(self) -> NDArray[np.float64]:
        """The ground under the observation point minus the reference support's, for a unit
        PGA, averaged over each track sample as the kernels' box sums are (rows acceleration,
        velocity, displacement)."""
        cached = getattr(self, "_obs_shift_cache", None)
        if cached is None:
            cached = box_average(
                self._obs_ground_all - self._ref_ground_all, self.sample_every, self._n_track_all
            )
            self._obs_shift_cache = cached
        return cached

    def _ground_track_unit(self) -> NDArray[np.float64]:
        """The unit ground motion (PGA = 1 g) averaged over each track sample as the kernels'
        box sums average the track's: rows acceleration, velocity, displacement, one column per
        track sample of the whole grid."""
        cached = getattr(self, "_ground_track_cache", None)
        if cached is None:
            cached = box_average(self._ground_unit, self.sample_every, self._n_track_all)
            self._ground_track_cache = cached
        return cached
