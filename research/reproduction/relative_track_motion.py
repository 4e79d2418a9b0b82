"""Is the paper's PD the bridge's own displacement? A sensitivity of the reproduction
(docs/reproduction.md, "Which PD?"): from a slice's results file, every limit state's stored
track-surface absolute velocity and displacement minus the record's own ground velocity and
displacement (the record scaled to the case's limit PGA, integrated exactly as the engine does:
linear acceleration between samples, from rest, zero after the record) gives the track's motion
*relative to the ground* — the bridge's deformation under the train. Its peaks PV_rel and PD_rel
are ranked by COV over records beside the 15 measures, exactly as `rq rank` ranks them (mean
over speeds of the COV over the records whose search ended in a limit).

    python -m research.reproduction.relative_track_motion out/reproduce/T1.9.h5 [OUT.json]

Check built in: the absolute peaks recomputed from the stored histories equal the stored PV and
PD measures (up to the 25 Hz low-pass the measures apply, reported as the largest relative
difference).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np


def ground_motion_at(
    accel_g: np.ndarray, rec_dt: float, dt: float, n: int, scale: float, solver_dt: float = 5e-4
):
    """The record's ground velocity and displacement [m/s, m] at t = i·dt, i < n, for the
    record scaled by ``scale``, integrated as the engine does (railquake_cli.model.run): on its
    integration grid (record dt / m, m the engine's sub-step count for ``solver_dt``), the
    acceleration linear between grid points, zero before the record's first sample (one step
    before t = 0) and after its last, exact integration from rest; ``dt`` must be the track
    record's step (record dt / r)."""
    import math

    from railquake_cli import G_MPS2
    from railquake_cli.model.track_record import TRACK_DT_MAX_S, ground_velocity_displacement

    r = max(1, int(math.ceil(rec_dt / TRACK_DT_MAX_S - 1e-9)))
    m = r * max(1, int(math.ceil(rec_dt / (r * solver_dt) - 1e-9)))
    if not math.isclose(dt, rec_dt / r, rel_tol=1e-9):
        raise ValueError(f"dt {dt} is not the track step {rec_dt / r} of record dt {rec_dt}")
    every = m // r
    n_fine = (n - 1) * every + 1
    a = np.zeros(n_fine + 1)  # index 0: one integration step before the record
    n_rec = (accel_g.size - 1) * m
    k = min(n_fine, n_rec + 1)
    a[1 : 1 + k] = np.interp(np.arange(k), np.arange(accel_g.size) * m, accel_g * G_MPS2 * scale)
    v, d = ground_velocity_displacement(a, rec_dt / m)
    return v[1::every][:n], d[1::every][:n]


def relative_peaks(path: str) -> dict[str, Any]:
    from railquake_cli.records import load_record
    from railquake_cli.results import CASE_DONE, read_results

    res = read_results(path)
    n_rec, n_v, n_t = res.shape
    pv_i, pd_i = res.measures.index("PV"), res.measures.index("PD")
    rel = np.full((n_rec, n_v, n_t, 2), np.nan)
    check = 0.0
    for i, meta in enumerate(res.records):
        # a bundled record by its name; a PEER file by the path the study read it from
        file = getattr(meta, "path", None)
        rec = load_record(file if file and Path(file).is_file() else f"{meta.source}/{meta.id}")
        acc = np.asarray(rec.accel_g, dtype=float)
        pga = float(np.max(np.abs(acc)))
        for j in range(n_v):
            for k in range(n_t):
                if res.state[i, j, k] != CASE_DONE:
                    continue
                _, v_abs, d_abs, dt = res.track_motion(i, j, k)
                scale = float(res.limit_pga_g[i, j, k]) / pga
                vg, dg = ground_motion_at(acc, rec.meta.dt_s, dt, v_abs.size, scale)
                rel[i, j, k] = [np.max(np.abs(v_abs - vg)), np.max(np.abs(d_abs - dg))]
                for x, m in ((v_abs, pv_i), (d_abs, pd_i)):
                    stored = float(res.measure_values[i, j, k, m])
                    check = max(check, abs(float(np.max(np.abs(x))) - stored) / stored)
    return {"res": res, "rel": rel, "abs_peak_vs_stored_max_rel_diff": check}


def cov_ranking(res: Any, rel: np.ndarray) -> dict[str, Any]:
    from railquake_cli.results import CASE_DONE

    names = [*res.measures, "PV_rel", "PD_rel"]
    v = np.concatenate([np.asarray(res.measure_values, dtype=float), rel], axis=-1)
    v[res.state != CASE_DONE] = np.nan
    with np.errstate(invalid="ignore", divide="ignore"):
        cov = np.nanstd(v, axis=0, ddof=1) / np.nanmean(v, axis=0)  # (n_v, n_t, n_m)
    from railquake_cli.reduce import reduce_study

    units = {**res.units, "PV_rel": res.units["PV"], "PD_rel": res.units["PD"]}
    vals = np.concatenate([np.asarray(res.measure_values, dtype=float), rel], axis=-1)
    red = reduce_study(vals, res.state, res.speeds_kmh, res.periods_s, names, units,
                       n_bootstrap=1000, seed=0)  # fmt: skip
    out = {}
    for k, t in enumerate(res.periods_s):
        mean = np.nanmean(cov[:, k, :], axis=0)
        below = np.asarray(res.speeds_kmh) < 400
        mean_b = np.nanmean(cov[below, k, :], axis=0)
        order = np.argsort(mean)
        pb = red.bootstrap.p_best_period[k] if red.bootstrap is not None else None
        out[f"{t:g}"] = {
            "order": [names[o] for o in order],
            "p_best": {}
            if pb is None
            else {names[o]: round(float(pb[o]), 3) for o in order if pb[o] > 0},  # fmt: skip
            "mean_cov": {names[o]: round(float(mean[o]), 4) for o in order},
            "mean_cov_below_400": {
                names[o]: round(float(mean_b[o]), 4) for o in np.argsort(mean_b)
            },  # fmt: skip
            "cov_by_speed": {
                name: {
                    f"{s:g}": round(float(cov[j, k, m]), 4) for j, s in enumerate(res.speeds_kmh)
                }
                for m, name in enumerate(names)
                if name in ("PD", "PD_rel", "PV", "PV_rel", "HI")
            },  # fmt: skip
        }
    return out


def main(argv: list[str]) -> None:
    got = relative_peaks(argv[0])
    res = got["res"]
    doc = {
        "results": f"{res.name} ({int(np.sum(np.isfinite(got['rel'][..., 0])))} limit states)",
        "abs_peak_vs_stored_max_rel_diff": got["abs_peak_vs_stored_max_rel_diff"],
        "periods": cov_ranking(res, got["rel"]),
    }
    text = json.dumps(doc, indent=1)
    print(text)
    if len(argv) > 1:
        with open(argv[1], "w") as fh:
            fh.write(text + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
