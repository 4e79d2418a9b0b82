"""Many runs in one kernel (issue 24): the coupled Wilson-θ integration of
:func:`railquake_cli.model.integrator.run_kernel_numba` for R runs ("lanes") at once.

The lanes share the train (its matrices, the speed, the time step), the bridge (its modes) and
the criterion; each lane has its own ground motion (record and amplitude), irregularity sample,
entry position, bridge hand-off state, stopping time and track-surface sums, and its own step
counter: a lane that stops (an exceedance, a divergence, the end of its run) is handed back to
the caller by :func:`advance_numba`, which returns as soon as one lane has finished, and the
caller may put the next waiting run into the freed lane while the others go on.

Where the lanes share the structure of the arithmetic (the car's 31 × 31 products, the wheelset
states, the contact law, the lateral bridge modes) the innermost loop runs across the lanes, so
that it vectorises; where it depends on the train's position (the spans under the train, the
active lateral rows) each lane is handled on its own. A lane's arithmetic never depends on the
other lanes, on R or on the lane it sits in: the kernel is compiled without reassociation (every
sum is taken in the order the source writes it), so a run gives the same bits in any batch.
Its order of summation differs from the single-run kernel's (which lets LLVM reassociate its
dot products), so the two agree to rounding (docs/performance.md, tests/test_batch_kernel.py);
the numpy twin of the single-run kernel is the reference for both.

Lane state (owned by the caller, :class:`railquake_cli.model.batch.BatchRunner`):

* ``veh`` (5, n_cars, nd, R): U, U̇, Ü, then the contact forces F (rows 3, 4 hold F(t) and F(t−Δt)
  in their first nwd columns);
* ``brg`` (R, 4, nm): q, q̇, q̈ and the bridge loads of the last step;
* ``li`` (N_LI, R) integers (``LI_*``), ``stats`` (R, N_STATS), ``qp_buf`` (R, 2·n_ws, n_avg),
  ``qp_sum`` (R, 2·n_ws);
* inputs per lane: ``ground`` (R, 3, n_max) a_g, v_g, d_g; ``car_x0`` (R, n_cars); ``U0``
  (n_cars, nd, R); ``irr`` (R, 4, n_irr) with ``irr_f`` (R, 3) = (x0, dx, the lane's sample count); ``track`` (R, 4,
  n_track) the box sums.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from railquake_cli.model.contact import (
    CP_B0,
    CP_GAP,
    CP_LIFT,
    CP_P0,
    QP_LIFTED,
    wheelset_forces_batch,
)
from railquake_cli.model.integrator import (
    S_EXC_FLANGE,
    S_EXC_KIND,
    S_EXC_LIFTED,
    S_EXC_STEP,
    S_EXC_WHEEL,
    S_ITER_SUM,
    S_SAMPLES,
    csr_rows,
    modal_constants,
    nonzero_modes,
    ramp_factor,
    wheelset_block,
    wilson_constants,
)

LI_STEP, LI_NSTEPS, LI_IN_AVG, LI_POS_AVG, LI_NSAMPLE, LI_EXC_RUN = 0, 1, 2, 3, 4, 5
LI_FINISHED, LI_STOP_ON_EXCEED, LI_TRACK_OFFSET, LI_TRACK_FROM = 6, 7, 8, 9
N_LI = 10
"""Rows of the lanes' integer state: the last step done (−2: not started), the run's steps
(0: the lane is free), the moving average's fill and position, the samples written, the
exceedance's run length, finished (1 when the lane stopped and waits to be collected), stop on
exceedance, the track sums' offset and first step."""

_FM = {"contract"}  # no reassociation: a lane's sums in source order, whatever R


@numba.njit(cache=True, inline="always")
def _irr(irr, r, x0, dx, n, x, comp):  # noqa: PLR0913
    u = (x - x0) / dx
    i = int(math.floor(u))
    if i < 0:
        return irr[r, comp, 0]
    if i >= n - 1:
        return irr[r, comp, n - 1]
    f = u - i
    return irr[r, comp, i] * (1.0 - f) + irr[r, comp, i + 1] * f


@numba.njit(cache=True, error_model="numpy", fastmath=_FM)
def advance_numba(  # noqa: PLR0912, PLR0913, PLR0915
    dt: float,
    theta: float,
    preroll_steps: int,
    ramp_steps: int,
    sample_every: int,
    # vehicle
    Mdiag: NDArray[np.float64],
    C: NDArray[np.float64],
    Khat_inv: NDArray[np.float64],
    ws_dofs: NDArray[np.int64],
    lat_mass: NDArray[np.float64],
    Fgrav: NDArray[np.float64],
    ws_x: NDArray[np.float64],
    speed: float,
    cp: NDArray[np.float64],
    stop_g: NDArray[np.float64],
    stop_par: NDArray[np.float64],
    # bridge
    n_spans: int,
    bgeo: NDArray[np.float64],
    omega: NDArray[np.float64],
    zeta: NDArray[np.float64],
    gamma: NDArray[np.float64],
    lat_phi: NDArray[np.float64],
    n_lat_modes: int,
    n_lat_local: int,
    vert_offset: int,
    n_vert: int,
    vert_scale: NDArray[np.float64],
    tors_offset: int,
    n_tors: int,
    tors_scale: NDArray[np.float64],
    obs: NDArray[np.float64],
    # criterion and iteration
    limits: NDArray[np.float64],
    min_dur_steps: int,
    qp_avg_steps: int,
    tol: float,
    max_iter: int,
    div_lim: float,
    Nws: NDArray[np.float64],
    newton: bool,
    # lanes
    ground: NDArray[np.float64],
    car_x0: NDArray[np.float64],
    U0: NDArray[np.float64],
    irr: NDArray[np.float64],
    irr_f: NDArray[np.float64],
    track: NDArray[np.float64],
    veh: NDArray[np.float64],
    brg: NDArray[np.float64],
    li: NDArray[np.int64],
    stats: NDArray[np.float64],
    qp_buf: NDArray[np.float64],
    qp_sum: NDArray[np.float64],
) -> int:
    """Advance every busy lane step by step until at least one finishes; returns how many did
    (their ``li[LI_FINISHED]`` is 1). A lane with ``li[LI_STEP] == -2`` starts its run (step −1,
    the static equilibrium), a lane with ``li[LI_NSTEPS] == 0`` is free and left alone."""
    wc = wilson_constants(dt, theta)
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = (
        wc[0], wc[1], wc[2], wc[3], wc[4], wc[5], wc[6], wc[7], wc[8],
    )  # fmt: skip
    R = li.shape[1]
    n_cars = car_x0.shape[1]
    nd = Mdiag.shape[0]
    n_ws_car = ws_x.shape[0]
    n_ws = n_cars * n_ws_car
    nwd = ws_dofs.shape[0]
    L = bgeo[0]
    e_t = bgeo[1]
    h_r = bgeo[2]
    r0 = cp[0]
    b0 = cp[CP_B0]
    P0 = cp[CP_P0]
    lift = cp[CP_LIFT]
    gap = cp[CP_GAP]
    qp_lim = limits[0]
    unl_lim = limits[1]
    H_lim = limits[2]
    nm = omega.shape[0]
    nll = n_lat_local
    n_avg = max(qp_avg_steps, 1)
    n_track = track.shape[2]
    half_m = sample_every // 2
    even_m = sample_every % 2 == 0
    td = theta * dt

    thGws = wheelset_block(theta, Khat_inv, ws_dofs)
    c_ptr, c_idx, c_val = csr_rows(C)
    czw, inv_khat, cq, cv = modal_constants(omega, zeta, theta, a0, a1, a4, a7, a8)
    obs_modes, n_obs_modes = nonzero_modes(obs, n_lat_modes)
    obs_nz, n_obs_nz = nonzero_modes(obs, 0)
    n_stop = stop_g.shape[0]
    stop_clear = stop_par[0]
    stop_k = stop_par[1]
    stops_on = n_stop > 0 and stop_clear < math.inf

    # the train covers at most this many spans at once (every lane's train is the same)
    span_cover = int((car_x0[0, 0] + ws_x[0] - car_x0[0, n_cars - 1] - ws_x[n_ws_car - 1]) // L) + 2
    max_ar = (span_cover + 1) + span_cover * nll
    nsin = max(nll, max(n_vert, n_tors))
    nvm = max(n_vert, 1)
    ntm = max(n_tors, 1)

    # per-lane work arrays (lane last where lanes share the structure, first where they do not)
    U = veh[0]
    Vv = veh[1]
    A = veh[2]
    Fc = veh[3]
    Fc_prev = veh[4]
    Fc_new = np.zeros((n_cars, nwd, R))
    Fcalc = np.zeros((n_cars, nwd, R))
    base = np.zeros((n_cars, nd, R))
    Rh_all = np.zeros((n_cars, nd, R))
    Rh = np.zeros((nd, R))
    tmp = np.zeros((nd, R))
    wsu = np.zeros((n_cars, nwd, R))
    wsv = np.zeros((n_cars, nwd, R))
    ws_st = np.zeros((7, n_ws * R))
    ws_rail = np.zeros((5, n_ws * R))
    ws_out = np.zeros((8, n_ws * R))
    Qw = np.zeros((R, 2 * n_ws))
    Pw = np.zeros((R, 2 * n_ws))
    Hw = np.zeros((R, n_ws))
    dyw = np.zeros((R, n_ws))
    dstop = np.zeros(R)
    fstop = np.zeros(R)
    baseb = np.zeros((R, nm))
    q1b = np.zeros((R, nm))
    qd1b = np.zeros((R, nm))
    Fb_new = np.zeros((R, nm))
    arow = np.zeros((R, max_ar), dtype=np.int64)
    n_ar = np.zeros(R, dtype=np.int64)
    Hd = np.zeros((R, max_ar, max_ar))
    Hv = np.zeros((R, max_ar, max_ar))
    rw_b = np.zeros((R, max_ar))
    rwd_b = np.zeros((R, max_ar))
    rw = np.zeros((R, max_ar))
    rwd = np.zeros((R, max_ar))
    rowf = np.zeros((R, max_ar))
    fv = np.zeros((R, span_cover, nvm))
    ft = np.zeros((R, span_cover, ntm))
    span_v = np.zeros((R, span_cover, nvm))
    span_t = np.zeros((R, span_cover, ntm))
    span_td = np.zeros((R, span_cover, ntm))
    g_span = np.zeros((R, n_ws), dtype=np.int64)
    g_xi = np.zeros((R, n_ws))
    g_sl = np.zeros((R, n_ws, nsin))
    g_sv = np.zeros((R, n_ws, nsin))
    g_st = np.zeros((R, n_ws, nsin))
    g_irr = np.zeros((R, n_ws, 4))
    sin_n = np.zeros(nsin)
    s_lo_l = np.zeros(R, dtype=np.int64)
    s_hi_l = np.zeros(R, dtype=np.int64)
    s_lo_prev = np.full(R, -1, dtype=np.int64)
    s_hi_prev = np.full(R, -1, dtype=np.int64)
    rng_lo = np.zeros((R, 3), dtype=np.int64)
    rng_hi = np.zeros((R, 3), dtype=np.int64)
    live = np.zeros((R, nm), dtype=np.int64)
    n_live = np.zeros(R, dtype=np.int64)
    qp_now = np.zeros((R, 2 * n_ws))
    unl_now = np.zeros((R, 2 * n_ws))
    busy = np.zeros(R, dtype=np.bool_)
    ini = np.zeros(R, dtype=np.bool_)
    act = np.zeros(R, dtype=np.bool_)
    conv = np.zeros(R, dtype=np.bool_)
    upd = np.zeros(R, dtype=np.float64)  # 1.0 for lanes past their first step (selects)
    newt = np.zeros(R)  # 1.0: the lane takes a Newton update this iteration
    cpy = np.zeros(R)  # 1.0: the lane takes the iteration's new estimate
    n_it = np.zeros(R, dtype=np.int64)
    dF = np.zeros(R)
    ag0_l = np.zeros(R)
    ag1_l = np.zeros(R)
    agth = np.zeros(R)
    n_irr_l = np.zeros(R, dtype=np.int64)
    for r in range(R):
        n_irr_l[r] = int(irr_f[r, 2])
    n_done = 0

    while True:
        if n_done > 0:
            return n_done
        # which lanes run this step
        n_busy = 0
        for r in range(R):
            busy[r] = li[LI_NSTEPS, r] > 0 and li[LI_FINISHED, r] == 0
            if busy[r]:
                n_busy += 1
                if li[LI_STEP, r] == -2:
                    li[LI_STEP, r] = -1
                    ini[r] = True
                else:
                    li[LI_STEP, r] += 1
                    ini[r] = False
            else:
                ini[r] = False
            upd[r] = 1.0 if (busy[r] and not ini[r]) else 0.0
        if n_busy == 0:
            return n_done

        # ---- per lane: wheelset positions, shape functions, irregularities, rows under it --
        for r in range(R):
            if not busy[r]:
                continue
            step = li[LI_STEP, r]
            s1 = step + 1
            t_ramp = ramp_factor(s1, ramp_steps)
            ag1_l[r] = ground[r, 0, s1]
            ag0_l[r] = ground[r, 0, step] if step >= 0 else 0.0
            agth[r] = ag0_l[r] + theta * (ag1_l[r] - ag0_l[r])
            s_lo = n_spans
            s_hi = 0
            for c in range(n_cars):
                for w_i in range(n_ws_car):
                    g = c * n_ws_car + w_i
                    x = car_x0[r, c] + ws_x[w_i] + speed * dt * s1
                    s = int(x // L)
                    if s < 0:
                        s = 0
                    if s > n_spans - 1:
                        s = n_spans - 1
                    xi = x / L - s
                    g_span[r, g] = s
                    g_xi[r, g] = xi
                    if s < s_lo:
                        s_lo = s
                    if s > s_hi:
                        s_hi = s
                    s_prev = 0.0
                    s_cur = math.sin(math.pi * xi)
                    two_c = 2.0 * math.cos(math.pi * xi)
                    for n in range(nsin):
                        sin_n[n] = s_cur
                        s_next = two_c * s_cur - s_prev
                        s_prev = s_cur
                        s_cur = s_next
                    for n in range(nll):
                        g_sl[r, g, n] = sin_n[n]
                    for n in range(n_vert):
                        g_sv[r, g, n] = sin_n[n] * vert_scale[n]
                    for n in range(n_tors):
                        g_st[r, g, n] = sin_n[n] * tors_scale[n]
                    for comp in range(4):
                        g_irr[r, g, comp] = t_ramp * _irr(
                            irr, r, irr_f[r, 0], irr_f[r, 1], n_irr_l[r], x, comp
                        )
            s_lo_l[r] = s_lo
            s_hi_l[r] = s_hi
            if s_lo != s_lo_prev[r] or s_hi != s_hi_prev[r]:
                na = 0
                for s in range(s_lo, s_hi + 2):
                    arow[r, na] = s
                    na += 1
                for s in range(s_lo, s_hi + 1):
                    for n in range(nll):
                        arow[r, na] = n_spans + 1 + s * nll + n
                        na += 1
                n_ar[r] = na
                for a in range(na):
                    for b in range(a, na):
                        hd = 0.0
                        hv = 0.0
                        for k in range(n_lat_modes):
                            pp = lat_phi[arow[r, a], k] * lat_phi[arow[r, b], k]
                            hd += pp * cq[k]
                            hv += pp * cv[k]
                        Hd[r, a, b] = hd
                        Hd[r, b, a] = hd
                        Hv[r, a, b] = hv
                        Hv[r, b, a] = hv
                s_lo_prev[r] = s_lo
                s_hi_prev[r] = s_hi
            s_from = s_lo - 1 if s_lo > 0 else 0
            rng_lo[r, 0] = 0
            rng_hi[r, 0] = n_lat_modes
            rng_lo[r, 1] = vert_offset + s_from * n_vert
            rng_hi[r, 1] = vert_offset + (s_hi + 1) * n_vert
            rng_lo[r, 2] = tors_offset + s_from * n_tors
            rng_hi[r, 2] = tors_offset + (s_hi + 1) * n_tors
            nl = 0
            for i in range(n_obs_modes):
                k = obs_modes[i]
                if k < tors_offset:
                    s = (k - vert_offset) // n_vert
                else:
                    s = (k - tors_offset) // n_tors
                if s < s_from or s > s_hi:
                    live[r, nl] = k
                    nl += 1
            n_live[r] = nl

        # ---- vehicle: base solution at t+θΔt without the new contact forces (all lanes) ----
        for c in range(n_cars):
            for i in range(nd):
                fg = Fgrav[i]
                lm = lat_mass[i]
                for r in range(R):
                    Rh[i, r] = fg - lm * agth[r]
                    tmp[i, r] = a1 * U[c, i, r] + 2.0 * Vv[c, i, r] + a3 * A[c, i, r]
            for j in range(nwd):
                d = ws_dofs[j]
                for r in range(R):
                    Rh[d, r] += (1.0 - theta) * Fc[c, j, r]
            for i in range(nd):
                mi = Mdiag[i]
                for r4 in range(0, R, 4):
                    x0 = 0.0
                    x1 = 0.0
                    x2 = 0.0
                    x3 = 0.0
                    for p in range(c_ptr[i], c_ptr[i + 1]):
                        cvp = c_val[p]
                        ci = c_idx[p]
                        x0 += cvp * tmp[ci, r4]
                        x1 += cvp * tmp[ci, r4 + 1]
                        x2 += cvp * tmp[ci, r4 + 2]
                        x3 += cvp * tmp[ci, r4 + 3]
                    dstop[r4] = x0
                    dstop[r4 + 1] = x1
                    dstop[r4 + 2] = x2
                    dstop[r4 + 3] = x3
                for r in range(R):
                    Rh[i, r] += dstop[r] + mi * (
                        a0 * U[c, i, r] + a2 * Vv[c, i, r] + 2.0 * A[c, i, r]
                    )
            if stops_on:
                for s in range(n_stop):
                    for r4 in range(0, R, 4):
                        x0 = 0.0
                        x1 = 0.0
                        x2 = 0.0
                        x3 = 0.0
                        for i in range(nd):
                            sg = stop_g[s, i]
                            x0 += sg * (U[c, i, r4] + td * Vv[c, i, r4])
                            x1 += sg * (U[c, i, r4 + 1] + td * Vv[c, i, r4 + 1])
                            x2 += sg * (U[c, i, r4 + 2] + td * Vv[c, i, r4 + 2])
                            x3 += sg * (U[c, i, r4 + 3] + td * Vv[c, i, r4 + 3])
                        dstop[r4] = x0
                        dstop[r4 + 1] = x1
                        dstop[r4 + 2] = x2
                        dstop[r4 + 3] = x3
                    for r in range(R):
                        ad = abs(dstop[r])
                        f = stop_k * (ad - stop_clear) if ad > stop_clear else 0.0
                        fstop[r] = -f if dstop[r] < 0.0 else f
                    for i in range(nd):
                        sg = stop_g[s, i]
                        if sg != 0.0:
                            for r in range(R):
                                if fstop[r] != 0.0:
                                    Rh[i, r] -= fstop[r] * sg
            for i in range(nd):
                for r in range(R):
                    Rh_all[c, i, r] = Rh[i, r]
            for jj in range(nwd):
                i = ws_dofs[jj]
                for r in range(R):
                    dstop[r] = 0.0
                _row_lanes(Khat_inv, i, Rh, nd, dstop)
                for r in range(R):
                    base[c, i, r] = dstop[r]

        # ---- bridge: base solution and the state it implies (per lane) -----------------------
        for r in range(R):
            if not busy[r]:
                continue
            s_lo = s_lo_l[r]
            s_hi = s_hi_l[r]
            if not ini[r]:
                for i_r in range(3):
                    for k in range(rng_lo[r, i_r], rng_hi[r, i_r]):
                        _lane_bridge_base(
                            r, k, theta, agth[r], a0, a1, a2, a3, gamma, czw, inv_khat, brg, baseb
                        )
                for i_l in range(n_live[r]):
                    k = live[r, i_l]
                    _lane_bridge_base(
                        r, k, theta, agth[r], a0, a1, a2, a3, gamma, czw, inv_khat, brg, baseb
                    )
                for k in range(n_lat_modes):
                    acc1 = a4 * (baseb[r, k] - brg[r, 0, k]) + a5 * brg[r, 1, k] + a6 * brg[r, 2, k]
                    qd1b[r, k] = brg[r, 1, k] + a7 * (acc1 + brg[r, 2, k])
                    q1b[r, k] = brg[r, 0, k] + dt * brg[r, 1, k] + a8 * (acc1 + 2.0 * brg[r, 2, k])
                for s in range(s_lo, s_hi + 1):
                    for n in range(n_vert + n_tors):
                        if n < n_vert:
                            k = vert_offset + s * n_vert + n
                        else:
                            k = tors_offset + s * n_tors + (n - n_vert)
                        acc1 = (
                            a4 * (baseb[r, k] - brg[r, 0, k])
                            + a5 * brg[r, 1, k]
                            + a6 * brg[r, 2, k]
                        )
                        qd1b[r, k] = brg[r, 1, k] + a7 * (acc1 + brg[r, 2, k])
                        q1b[r, k] = (
                            brg[r, 0, k] + dt * brg[r, 1, k] + a8 * (acc1 + 2.0 * brg[r, 2, k])
                        )
                for c in range(n_cars):
                    for j in range(nwd):
                        Fc_new[c, j, r] = 2.0 * Fc[c, j, r] - Fc_prev[c, j, r]
            else:
                for k in range(nm):
                    q1b[r, k] = brg[r, 0, k]
                    qd1b[r, k] = brg[r, 1, k]
                for c in range(n_cars):
                    for j in range(nwd):
                        Fc_new[c, j, r] = 0.0
            for a in range(n_ar[r]):
                ra = arow[r, a]
                rw_b[r, a] = _dot(lat_phi[ra], q1b[r], n_lat_modes)
                rwd_b[r, a] = _dot(lat_phi[ra], qd1b[r], n_lat_modes)
            act[r] = True
            conv[r] = False
            n_it[r] = 0

        # ---- the force iteration, every lane until it converges -----------------------------
        while True:
            n_act = 0
            for r in range(R):
                if busy[r] and act[r]:
                    n_act += 1
            if n_act == 0:
                break
            for r in range(R):
                if not (busy[r] and act[r]):
                    continue
                s_lo = s_lo_l[r]
                ns = s_hi_l[r] - s_lo + 1
                na = n_ar[r]
                if not ini[r]:
                    _lane_loads(
                        Fc_new, r, n_ws, n_ws_car, s_lo, ns, na, nll, n_vert, n_tors, g_span,
                        g_xi, g_sl, g_sv, g_st, r0, b0, e_t, h_r, rowf, fv, ft,
                    )  # fmt: skip
                    for a in range(na):
                        rw[r, a] = rw_b[r, a] + _dot(Hd[r, a], rowf[r], na)
                        rwd[r, a] = rwd_b[r, a] + _dot(Hv[r, a], rowf[r], na)
                else:
                    for a in range(na):
                        rw[r, a] = rw_b[r, a]
                        rwd[r, a] = rwd_b[r, a]
                for sl in range(ns):
                    s = s_lo + sl
                    for n in range(n_vert):
                        k = vert_offset + s * n_vert + n
                        qk = q1b[r, k]
                        if not ini[r]:
                            qk += cq[k] * fv[r, sl, n]
                        span_v[r, sl, n] = qk
                    for n in range(n_tors):
                        k = tors_offset + s * n_tors + n
                        qk = q1b[r, k]
                        qdk = qd1b[r, k]
                        if not ini[r]:
                            qk += cq[k] * ft[r, sl, n]
                            qdk += cv[k] * ft[r, sl, n]
                        span_t[r, sl, n] = qk
                        span_td[r, sl, n] = qdk
            # wheelset states at t+Δt (all lanes; the first step takes the state as it is)
            for c in range(n_cars):
                for j in range(nwd):
                    d = ws_dofs[j]
                    for r in range(R):
                        dstop[r] = base[c, d, r]
                    _row_lanes(thGws, j, Fc_new[c], nwd, dstop)
                    for r in range(R):
                        ut = dstop[r]
                        acc1 = a4 * (ut - U[c, d, r]) + a5 * Vv[c, d, r] + a6 * A[c, d, r]
                        v1 = Vv[c, d, r] + a7 * (acc1 + A[c, d, r])
                        u1 = U[c, d, r] + dt * Vv[c, d, r] + a8 * (acc1 + 2.0 * A[c, d, r])
                        wsv[c, j, r] = v1 if not ini[r] else Vv[c, d, r]
                        wsu[c, j, r] = u1 if not ini[r] else U[c, d, r]
            for r in range(R):
                if not (busy[r] and act[r]):
                    continue
                s_lo = s_lo_l[r]
                ns = s_hi_l[r] - s_lo + 1
                for c in range(n_cars):
                    for w_i in range(n_ws_car):
                        g = c * n_ws_car + w_i
                        s = g_span[r, g]
                        sl = s - s_lo
                        xi = g_xi[r, g]
                        w = (1.0 - xi) * rw[r, sl] + xi * rw[r, sl + 1]
                        wd = (1.0 - xi) * rwd[r, sl] + xi * rwd[r, sl + 1]
                        for n in range(nll):
                            w += g_sl[r, g, n] * rw[r, ns + 1 + sl * nll + n]
                            wd += g_sl[r, g, n] * rwd[r, ns + 1 + sl * nll + n]
                        v = 0.0
                        for n in range(n_vert):
                            v += g_sv[r, g, n] * span_v[r, sl, n]
                        th = 0.0
                        thd = 0.0
                        for n in range(n_tors):
                            th += g_st[r, g, n] * span_t[r, sl, n]
                            thd += g_st[r, g, n] * span_td[r, sl, n]
                        y_rail = w - h_r * th
                        j0 = 4 * w_i
                        col = g * R + r
                        ws_st[0, col] = wsu[c, j0, r]
                        ws_st[1, col] = wsu[c, j0 + 1, r]
                        ws_st[2, col] = wsu[c, j0 + 2, r]
                        ws_st[3, col] = wsu[c, j0 + 3, r]
                        ws_st[4, col] = wsv[c, j0, r]
                        ws_st[5, col] = wsv[c, j0 + 2, r]
                        ws_st[6, col] = wsv[c, j0 + 3, r]
                        ws_rail[0, col] = y_rail + g_irr[r, g, 0]
                        ws_rail[1, col] = y_rail + g_irr[r, g, 1]
                        ws_rail[2, col] = v + (e_t + b0) * th + g_irr[r, g, 2]
                        ws_rail[3, col] = v + (e_t - b0) * th + g_irr[r, g, 3]
                        ws_rail[4, col] = wd - h_r * thd
            wheelset_forces_batch(n_ws * R, ws_st, ws_rail, speed, cp, ws_out)
            for r in range(R):
                dF[r] = 0.0
            for g in range(n_ws):
                c = g // n_ws_car
                j0 = 4 * (g - c * n_ws_car)
                for r in range(R):
                    col = g * R + r
                    Fy = ws_out[0, col]
                    Fz = ws_out[1, col]
                    Mphi = ws_out[2, col]
                    Mpsi = ws_out[3, col]
                    dd = max(
                        max(abs(Fy - Fc_new[c, j0, r]), abs(Fz - Fc_new[c, j0 + 1, r])),
                        max(abs(Mphi - Fc_new[c, j0 + 2, r]), abs(Mpsi - Fc_new[c, j0 + 3, r])),
                    )
                    if dd > dF[r]:
                        dF[r] = dd
                    Fcalc[c, j0, r] = Fy
                    Fcalc[c, j0 + 1, r] = Fz
                    Fcalc[c, j0 + 2, r] = Mphi
                    Fcalc[c, j0 + 3, r] = Mpsi
            for r in range(R):
                newt[r] = 0.0
                cpy[r] = 0.0
                if not (busy[r] and act[r]):
                    continue
                for g in range(n_ws):
                    col = g * R + r
                    Qw[r, 2 * g] = ws_out[4, col]
                    Qw[r, 2 * g + 1] = ws_out[5, col]
                    Pw[r, 2 * g] = ws_out[6, col]
                    Pw[r, 2 * g + 1] = ws_out[7, col]
                    Hw[r, g] = ws_out[0, col]
                    dyw[r, g] = ws_st[0, col] - 0.5 * (ws_rail[0, col] + ws_rail[1, col])
                n_it[r] += 1
                done = ini[r] or dF[r] < tol or n_it[r] >= max_iter
                cpy[r] = 1.0
                if newton and not done:
                    newt[r] = 1.0
            # the new estimate: modified Newton, F += N·(f(F) − F) (lanes not done), else f(F)
            for c in range(n_cars):
                if newton:
                    for j in range(nwd):
                        for r in range(R):
                            tmp[j, r] = Fcalc[c, j, r] - Fc_new[c, j, r]
                    for j in range(nwd):
                        for r in range(R):
                            dstop[r] = Fc_new[c, j, r]
                        _row_lanes(Nws, j, tmp, nwd, dstop)
                        for r in range(R):
                            if newt[r] > 0.0:
                                Fcalc[c, j, r] = dstop[r]
                for j in range(nwd):
                    for r in range(R):
                        if cpy[r] > 0.0:
                            Fc_new[c, j, r] = Fcalc[c, j, r]
            for r in range(R):
                if cpy[r] == 0.0:
                    continue
                if ini[r] or dF[r] < tol:
                    conv[r] = True
                    act[r] = False
                elif n_it[r] >= max_iter:
                    act[r] = False

        # ---- the step's end, per lane ------------------------------------------------------
        for r in range(R):
            if not busy[r]:
                continue
            if n_it[r] > stats[r, 10]:
                stats[r, 10] = n_it[r]
            if not ini[r]:
                stats[r, S_ITER_SUM] += n_it[r]
            s_lo = s_lo_l[r]
            s_hi = s_hi_l[r]
            ns = s_hi - s_lo + 1
            na = n_ar[r]
            _lane_loads(
                Fc_new, r, n_ws, n_ws_car, s_lo, ns, na, nll, n_vert, n_tors, g_span, g_xi,
                g_sl, g_sv, g_st, r0, b0, e_t, h_r, rowf, fv, ft,
            )  # fmt: skip
            for k in range(nm):
                Fb_new[r, k] = 0.0
            for a in range(na):
                ra = arow[r, a]
                fa = rowf[r, a]
                for k in range(n_lat_modes):
                    Fb_new[r, k] += lat_phi[ra, k] * fa
            for sl in range(ns):
                s = s_lo + sl
                for n in range(n_vert):
                    Fb_new[r, vert_offset + s * n_vert + n] = fv[r, sl, n]
                for n in range(n_tors):
                    Fb_new[r, tors_offset + s * n_tors + n] = ft[r, sl, n]
            if ini[r]:
                for c in range(n_cars):
                    for j in range(nwd):
                        Fc[c, j, r] = Fc_new[c, j, r]
                        Fc_prev[c, j, r] = Fc_new[c, j, r]
                ag1 = ag1_l[r]
                for k in range(nm):
                    brg[r, 3, k] = Fb_new[r, k]
                    brg[r, 2, k] = (
                        brg[r, 3, k] - gamma[k] * ag1 - omega[k] ** 2 * brg[r, 0, k]
                        - 2.0 * zeta[k] * omega[k] * brg[r, 1, k]
                    )  # fmt: skip
            elif not conv[r]:
                stats[r, 6] += 1
        # the vehicle's state at t+Δt (lanes past their first step)
        for c in range(n_cars):
            for i in range(nd):
                for r in range(R):
                    tmp[i, r] = Rh_all[c, i, r]
            for j in range(nwd):
                d = ws_dofs[j]
                for r in range(R):
                    tmp[d, r] += theta * Fc_new[c, j, r]
            for i in range(nd):
                for r in range(R):
                    dstop[r] = 0.0
                _row_lanes(Khat_inv, i, tmp, nd, dstop)
                for r in range(R):
                    ut = dstop[r]
                    acc1 = a4 * (ut - U[c, i, r]) + a5 * Vv[c, i, r] + a6 * A[c, i, r]
                    unew = U[c, i, r] + dt * Vv[c, i, r] + a8 * (acc1 + 2.0 * A[c, i, r])
                    vnew = Vv[c, i, r] + a7 * (acc1 + A[c, i, r])
                    if upd[r] > 0.0:
                        Vv[c, i, r] = vnew
                        U[c, i, r] = unew
                        A[c, i, r] = acc1
            for j in range(nwd):
                for r in range(R):
                    if upd[r] > 0.0:
                        Fc_prev[c, j, r] = Fc[c, j, r]
                        Fc[c, j, r] = Fc_new[c, j, r]

        for r in range(R):
            if not busy[r]:
                continue
            step = li[LI_STEP, r]
            s1 = step + 1
            if not ini[r]:
                for i_r in range(3):
                    for k in range(rng_lo[r, i_r], rng_hi[r, i_r]):
                        _lane_bridge_update(
                            r, k, theta, dt, a4, a5, a6, a7, a8, baseb, Fb_new, inv_khat, brg
                        )
                for i_l in range(n_live[r]):
                    k = live[r, i_l]
                    _lane_bridge_update(
                        r, k, theta, dt, a4, a5, a6, a7, a8, baseb, Fb_new, inv_khat, brg
                    )
                stats[r, 5] = s1
                bad = False
                for c in range(n_cars):
                    for i in range(nd):
                        if not (abs(U[c, i, r] - U0[c, i, r]) < div_lim):
                            bad = True
                if bad:
                    stats[r, 9] = 1.0
                    stats[r, S_SAMPLES] = li[LI_NSAMPLE, r]
                    li[LI_FINISHED, r] = 1
                    n_done += 1
                    continue

            # track-surface motion: centred box average over each sample interval
            if s1 >= li[LI_TRACK_FROM, r]:
                va = ag1_l[r]
                vv = ground[r, 1, s1]
                vd = ground[r, 2, s1]
                for i_o in range(n_obs_nz):
                    ko = obs_nz[i_o]
                    va += obs[ko] * brg[r, 2, ko]
                    vv += obs[ko] * brg[r, 1, ko]
                    vd += obs[ko] * brg[r, 0, ko]
                u = li[LI_TRACK_OFFSET, r] + s1 + half_m
                k_s = u // sample_every
                if even_m and u % sample_every == 0:
                    if k_s > 0 and k_s - 1 < n_track:
                        track[r, 0, k_s - 1] += 0.5 * va
                        track[r, 1, k_s - 1] += 0.5 * vv
                        track[r, 2, k_s - 1] += 0.5 * vd
                        track[r, 3, k_s - 1] += 0.5
                    if k_s < n_track:
                        track[r, 0, k_s] += 0.5 * va
                        track[r, 1, k_s] += 0.5 * vv
                        track[r, 2, k_s] += 0.5 * vd
                        track[r, 3, k_s] += 0.5
                elif k_s < n_track:
                    track[r, 0, k_s] += va
                    track[r, 1, k_s] += vv
                    track[r, 2, k_s] += vd
                    track[r, 3, k_s] += 1.0

            # criterion, only in the earthquake window
            if s1 >= preroll_steps:
                exceed_now = False
                if li[LI_IN_AVG, r] < n_avg:
                    li[LI_IN_AVG, r] += 1
                n_in_avg = li[LI_IN_AVG, r]
                pos_avg = li[LI_POS_AVG, r]
                for g in range(n_ws):
                    if abs(Hw[r, g]) > stats[r, 4]:
                        stats[r, 4] = abs(Hw[r, g])
                    if abs(Hw[r, g]) > H_lim:
                        exceed_now = True
                    for side in range(2):
                        wi = 2 * g + side
                        P = Pw[r, wi]
                        Q = Qw[r, wi]
                        if P >= lift:
                            qp = Q / P
                            if qp > QP_LIFTED:
                                qp = QP_LIFTED
                        elif Q > 0.0:
                            qp = QP_LIFTED
                        else:
                            qp = 0.0
                        if n_avg > 1:
                            qp_sum[r, wi] += qp - qp_buf[r, wi, pos_avg]
                            qp_buf[r, wi, pos_avg] = qp
                            qp = qp_sum[r, wi] / n_in_avg
                        qp_now[r, wi] = qp
                        if qp > stats[r, 0]:
                            stats[r, 0] = qp
                            stats[r, 1] = s1
                            stats[r, 2] = wi
                        unl = (P0 - P) / P0
                        unl_now[r, wi] = unl
                        if unl > stats[r, 3]:
                            stats[r, 3] = unl
                        if qp > qp_lim or unl > unl_lim:
                            exceed_now = True
                li[LI_POS_AVG, r] = (pos_avg + 1) % n_avg
                if exceed_now:
                    li[LI_EXC_RUN, r] += 1
                else:
                    li[LI_EXC_RUN, r] = 0
                if exceed_now and li[LI_EXC_RUN, r] >= min_dur_steps:
                    if stats[r, 8] == 0.0:
                        kind = 3
                        w_e = 0
                        best = -1e300
                        for wi in range(2 * n_ws):
                            if qp_now[r, wi] > qp_lim and qp_now[r, wi] > best:
                                best = qp_now[r, wi]
                                w_e = wi
                                kind = 1
                        if kind == 3:
                            for wi in range(2 * n_ws):
                                if unl_now[r, wi] > unl_lim and unl_now[r, wi] > best:
                                    best = unl_now[r, wi]
                                    w_e = wi
                                    kind = 2
                        if kind == 3:
                            for g in range(n_ws):
                                if abs(Hw[r, g]) > best:
                                    best = abs(Hw[r, g])
                                    w_e = 2 * g
                        stats[r, S_EXC_KIND] = kind
                        stats[r, S_EXC_STEP] = s1
                        stats[r, S_EXC_WHEEL] = w_e
                        stats[r, S_EXC_LIFTED] = 1.0 if Pw[r, w_e] < lift else 0.0
                        stats[r, S_EXC_FLANGE] = 1.0 if abs(dyw[r, w_e // 2]) > gap else 0.0
                    stats[r, 8] = 1.0
                if (s1 - preroll_steps) % sample_every == 0:
                    li[LI_NSAMPLE, r] += 1
                if stats[r, 8] > 0 and li[LI_STOP_ON_EXCEED, r] != 0:
                    stats[r, 7] = 1.0
                    stats[r, S_SAMPLES] = li[LI_NSAMPLE, r]
                    li[LI_FINISHED, r] = 1
                    n_done += 1
                    continue
            if s1 >= li[LI_NSTEPS, r]:
                stats[r, S_SAMPLES] = li[LI_NSAMPLE, r]
                li[LI_FINISHED, r] = 1
                n_done += 1


@numba.njit(cache=True, inline="always", fastmath=_FM)
def _row_lanes(M, i, X, n, acc):
    """acc[r] += Σ_j M[i, j]·X[j, r] for every lane r, j in order, four lanes at a time in
    registers (R is a multiple of 4): a row of a shared matrix times the lanes' vectors."""
    for r4 in range(0, acc.shape[0], 4):
        x0 = acc[r4]
        x1 = acc[r4 + 1]
        x2 = acc[r4 + 2]
        x3 = acc[r4 + 3]
        for j in range(n):
            m = M[i, j]
            x0 += m * X[j, r4]
            x1 += m * X[j, r4 + 1]
            x2 += m * X[j, r4 + 2]
            x3 += m * X[j, r4 + 3]
        acc[r4] = x0
        acc[r4 + 1] = x1
        acc[r4 + 2] = x2
        acc[r4 + 3] = x3


@numba.njit(cache=True, inline="always", fastmath=_FM)
def _dot(x, y, n):
    """x[:n]·y[:n] in a fixed order (four interleaved partial sums, then the remainder), so
    that it vectorises without reassociation and gives the same bits wherever it runs."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    n4 = n - n % 4
    for k in range(0, n4, 4):
        s0 += x[k] * y[k]
        s1 += x[k + 1] * y[k + 1]
        s2 += x[k + 2] * y[k + 2]
        s3 += x[k + 3] * y[k + 3]
    acc = (s0 + s1) + (s2 + s3)
    for k in range(n4, n):
        acc += x[k] * y[k]
    return acc


@numba.njit(cache=True, inline="always", fastmath=_FM)
def _lane_loads(
    Fc, r, n_ws, n_ws_car, s_lo, ns, n_ar, nll, n_vert, n_tors, g_span, g_xi, g_sl, g_sv, g_st,
    r0, b0, e_t, h_r, rowf, fv, ft,
):  # fmt: skip
    """Lane ``r``'s :func:`railquake_cli.model.integrator._bridge_loads`."""
    for a in range(n_ar):
        rowf[r, a] = 0.0
    for sl in range(ns):
        for n in range(n_vert):
            fv[r, sl, n] = 0.0
        for n in range(n_tors):
            ft[r, sl, n] = 0.0
    for g in range(n_ws):
        c = g // n_ws_car
        j0 = 4 * (g % n_ws_car)
        Fy = Fc[c, j0, r]
        Fz = Fc[c, j0 + 1, r]
        dP = (Fc[c, j0 + 2, r] - r0 * Fy) / b0
        sl = g_span[r, g] - s_lo
        xi = g_xi[r, g]
        rowf[r, sl] += -(1.0 - xi) * Fy
        rowf[r, sl + 1] += -xi * Fy
        for n in range(nll):
            rowf[r, ns + 1 + sl * nll + n] += -g_sl[r, g, n] * Fy
        torque = -e_t * Fz - b0 * dP + h_r * Fy
        for n in range(n_vert):
            fv[r, sl, n] += -g_sv[r, g, n] * Fz
        for n in range(n_tors):
            ft[r, sl, n] += g_st[r, g, n] * torque


@numba.njit(cache=True, inline="always", fastmath=_FM)
def _lane_bridge_base(r, k, theta, ag_th, a0, a1, a2, a3, gamma, czw, inv_khat, brg, baseb):  # noqa: PLR0913
    """Lane ``r``'s :func:`railquake_cli.model.integrator._bridge_base` of mode ``k``."""
    rr = (1.0 - theta) * brg[r, 3, k] - gamma[k] * ag_th
    rr += a0 * brg[r, 0, k] + a2 * brg[r, 1, k] + 2.0 * brg[r, 2, k]
    rr += czw[k] * (a1 * brg[r, 0, k] + 2.0 * brg[r, 1, k] + a3 * brg[r, 2, k])
    baseb[r, k] = rr * inv_khat[k]


@numba.njit(cache=True, inline="always", fastmath=_FM)
def _lane_bridge_update(r, k, theta, dt, a4, a5, a6, a7, a8, baseb, Fb_new, inv_khat, brg):  # noqa: PLR0913
    ut = baseb[r, k] + theta * Fb_new[r, k] * inv_khat[k]
    q = brg[r, 0, k]
    qd = brg[r, 1, k]
    qdd = brg[r, 2, k]
    acc1 = a4 * (ut - q) + a5 * qd + a6 * qdd
    brg[r, 0, k] = q + dt * qd + a8 * (acc1 + 2.0 * qdd)
    brg[r, 1, k] = qd + a7 * (acc1 + qdd)
    brg[r, 2, k] = acc1
    brg[r, 3, k] = Fb_new[r, k]
