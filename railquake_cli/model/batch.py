"""Many runs in one kernel call (issue 24): the lanes of :mod:`railquake_cli.model.batch_kernel`
filled with runs of prepared cases that share the train, the speed, the time step and the bridge.

:class:`BatchRunner` owns the lanes' state. :meth:`BatchRunner.submit` puts a run (a prepared
case at an amplitude) into a free lane; :meth:`BatchRunner.advance` runs the kernel until at
least one lane finishes and returns the finished runs' results (or their
:class:`~railquake_cli.errors.RunFailure`), each exactly what :meth:`PreparedCase.run` would
give with the batched kernel — a lane's result does not depend on the other lanes or on R.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import RunFailure
from railquake_cli.model import batch_kernel as bk
from railquake_cli.model.integrator import N_STATS

DEFAULT_LANES = 8
"""Lanes per batch: 8 doubles fill an AVX-512 register and two AVX2 ones (docs/performance.md
has the measured throughput per R)."""


def batch_key(case: Any) -> tuple[Any, ...]:
    """What two prepared cases must share to run in one batch: the kernel's shared arguments
    (the cached vehicle and bridge objects, the speed, the step, the criterion, the solver)."""
    sol = case.params.solver
    return (
        id(case._khat_inv),
        id(case.bridge),
        case.speed_mps,
        case.dt_s,
        case.preroll_steps,
        case.ramp_steps,
        case.sample_every,
        tuple(case._limits),
        case._min_dur_steps,
        case._qp_avg_steps,
        sol.theta,
        sol.tolerance_N,
        sol.max_iterations,
        sol.divergence_m,
        sol.iteration,
        case._cp.tobytes(),
        case._stop_par.tobytes(),
        case._stop_g.tobytes(),
        case._obs.tobytes(),
        case.params.train.cars,
    )


class BatchRunner:
    """R lanes of the batched kernel for cases of one :func:`batch_key`."""

    def __init__(self, proto: Any, lanes: int = DEFAULT_LANES) -> None:
        if lanes < 1:
            raise ValueError(f"lanes = {lanes}: must be >= 1")
        self.key = batch_key(proto)
        self.proto = proto
        # the kernel works through the lanes four at a time
        self.R = R = 4 * ((int(lanes) + 3) // 4)
        n_cars = proto.params.train.cars
        nd = proto._Mdiag.shape[0]
        nwd = proto._ws_dofs.shape[0]
        n_ws = n_cars * proto._ws_x.shape[0]
        nm = proto.bridge.n_modes
        self._n_ws = n_ws
        self.veh = np.zeros((5, n_cars, nd, R))
        self.veh_f = self.veh  # rows 3, 4: contact forces in the first nwd columns
        self._nwd = nwd
        self.brg = np.zeros((R, 4, nm))
        self.li = np.zeros((bk.N_LI, R), dtype=np.int64)
        self.stats = np.zeros((R, N_STATS))
        self.qp_buf = np.zeros((R, 2 * n_ws, max(proto._qp_avg_steps, 1)))
        self.qp_sum = np.zeros((R, 2 * n_ws))
        self.car_x0 = np.zeros((R, n_cars))
        self.U0 = np.zeros((n_cars, nd, R))
        self.irr_f = np.zeros((R, 3))
        self.ground = np.zeros((R, 3, 2))
        self.track = np.zeros((R, 4, 1))
        self.irr = np.zeros((R, 4, 2))
        self._lane: list[tuple[Any, float, Any, float] | None] = [None] * R
        self._busy_s = np.zeros(R)

    # -- lanes -------------------------------------------------------------------------------
    @property
    def free_lanes(self) -> int:
        return sum(1 for x in self._lane if x is None)

    @property
    def busy_lanes(self) -> int:
        return self.R - self.free_lanes

    def accepts(self, case: Any) -> bool:
        return batch_key(case) == self.key

    def _grow(self, name: str, size: int) -> None:
        arr = getattr(self, name)
        if arr.shape[-1] >= size:
            return
        new = np.zeros((*arr.shape[:-1], size))
        new[..., : arr.shape[-1]] = arr
        setattr(self, name, new)

    def submit(self, case: Any, pga_g: float, stop_on_exceed: bool, token: Any) -> int:
        """Put the run of ``case`` at ``pga_g`` into a free lane; ``token`` comes back with its
        result from :meth:`advance`."""
        if not self.accepts(case):
            raise ValueError("submit: the case does not share this batch's train and bridge")
        r = self._lane.index(None)
        ag, vg, dg, sums, hand, U0, V0 = case.run_inputs(pga_g)
        n = ag.shape[0]
        self._grow("ground", n)
        self._grow("track", sums.shape[1])
        self._grow("irr", case._irr.shape[1])
        self.ground[r] = 0.0
        self.ground[r, 0, :n] = ag
        self.ground[r, 1, :n] = vg
        self.ground[r, 2, :n] = dg
        self.track[r] = 0.0
        self.track[r, :, : sums.shape[1]] = sums
        self.irr[r] = 0.0
        self.irr[r, :, : case._irr.shape[1]] = case._irr
        self.irr_f[r] = (case._irr_x0, case._irr_dx, case._irr.shape[1])
        self.car_x0[r] = case._car_x0
        self.U0[:, :, r] = U0
        self.veh[:, :, :, r] = 0.0
        self.veh[0, :, :, r] = U0
        self.veh[1, :, :, r] = V0
        self.brg[r] = 0.0
        self.brg[r, 0] = hand[0]
        self.brg[r, 1] = hand[1]
        self.stats[r] = 0.0
        self.stats[r, 0] = -1e300
        self.qp_buf[r] = 0.0
        self.qp_sum[r] = 0.0
        li = self.li
        li[:, r] = 0
        li[bk.LI_STEP, r] = -2
        li[bk.LI_NSTEPS, r] = case.n_steps
        li[bk.LI_STOP_ON_EXCEED, r] = 1 if stop_on_exceed else 0
        li[bk.LI_TRACK_OFFSET, r] = case._n_c - case._n_lo
        li[bk.LI_TRACK_FROM, r] = case.track_from
        self._lane[r] = (case, float(pga_g), token, sums.shape[1])
        self._busy_s[r] = 0.0
        return r

    def advance(self) -> list[tuple[Any, Any]]:
        """Run until at least one lane finishes; the finished runs as (token, RunResult or
        RunFailure), their lanes freed."""
        if self.busy_lanes == 0:
            return []
        p = self.proto
        b = p.bridge
        sol = p.params.solver
        t0 = time.perf_counter()
        bk.advance_numba(
            p.dt_s, sol.theta, p.preroll_steps, p.ramp_steps, p.sample_every,
            p._Mdiag, p._C, p._khat_inv, p._ws_dofs, p._lat_mass, p._Fgrav, p._ws_x,
            p.speed_mps, p._cp, p._stop_g, p._stop_par,
            b.n_spans, p._bgeo, b.omega_rps, b.zeta, b.gamma, p._lat_phi, b.n_lat_modes,
            b.n_lat_local, b.vert_offset, b.n_vert, b.vert_scale, b.tors_offset, b.n_tors,
            b.tors_scale, p._obs,
            p._limits, p._min_dur_steps, p._qp_avg_steps, sol.tolerance_N, sol.max_iterations,
            sol.divergence_m, p._nws, sol.iteration == "newton",
            self.ground, self.car_x0, self.U0, self.irr, self.irr_f, self.track, self.veh,
            self.brg, self.li, self.stats, self.qp_buf, self.qp_sum,
        )  # fmt: skip
        share = (time.perf_counter() - t0) / max(self.busy_lanes, 1)
        out: list[tuple[Any, Any]] = []
        for r in range(self.R):
            lane = self._lane[r]
            if lane is None:
                continue
            self._busy_s[r] += share
            if self.li[bk.LI_FINISHED, r] == 0:
                continue
            case, pga, token, n_tr = lane
            stats = self.stats[r].copy()
            # copies: the lane's arrays take the next run
            sums = self.track[r, :, :n_tr].copy()
            state_end = self.brg[r, :3].copy()
            try:
                res: Any = case.run_result(pga, stats, sums, state_end, float(self._busy_s[r]))
            except RunFailure as exc:
                res = exc
            out.append((token, res))
            self._lane[r] = None
            self.li[bk.LI_NSTEPS, r] = 0
            self.li[bk.LI_FINISHED, r] = 0
        return out


def run_batch(
    runs: list[tuple[Any, float]], stop_on_exceed: bool = True, lanes: int = DEFAULT_LANES
) -> list[Any]:
    """Run ``(case, pga_g)`` pairs (cases of one :func:`batch_key`) through one batch, the next
    run taking the first lane freed; their RunResults (or RunFailures) in the input order."""
    if not runs:
        return []
    runner = BatchRunner(runs[0][0], lanes=lanes)
    results: list[Any] = [None] * len(runs)
    nxt = 0
    while nxt < len(runs) or runner.busy_lanes:
        while nxt < len(runs) and runner.free_lanes:
            case, pga = runs[nxt]
            runner.submit(case, pga, stop_on_exceed, nxt)
            nxt += 1
        for token, res in runner.advance():
            results[token] = res
    return results


def lane_arrays(runner: BatchRunner) -> dict[str, NDArray[np.float64]]:
    """The lanes' state arrays by name (for tests and the benchmark's memory figure)."""
    return {
        name: getattr(runner, name)
        for name in ("veh", "brg", "stats", "qp_buf", "qp_sum", "ground", "track", "irr")
    }
