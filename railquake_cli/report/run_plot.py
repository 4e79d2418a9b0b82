"""Figure of one train–bridge–earthquake run (``rq simulate --plot``); matplotlib imported lazily,
object API with the Agg canvas (no global pyplot state)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from railquake_cli import G_MPS2
from railquake_cli.files import save_figure


def plot_run(
    result: Any,
    path: str | os.PathLike[str],
    title: str,
    qp_limit: float | None,
    flange_clearance_m: float,
) -> None:
    """Four panels against time: Q/P (max over wheels) with the limit line, track-surface
    lateral absolute acceleration, the worst wheel's lateral wheel–rail displacement against the
    flange clearance, and car-body lateral absolute acceleration."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from railquake_cli.model.contact import derailment_coefficient

    h = result.histories
    t = h["time_s"]
    qp = derailment_coefficient(h["Q_N"], h["P_N"], 1.0)
    qp_max = qp.max(axis=1) if qp.size else qp
    worst = int(np.argmax(qp.max(axis=0))) if qp.size else 0
    ws = worst // 2
    fig = Figure(figsize=(9, 10), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(4, 1, sharex=True)
    ax = axes[0]
    ax.plot(t, qp_max, lw=0.8, label="max over wheels")
    if qp_limit is not None:
        ax.axhline(qp_limit, color="r", ls="--", lw=1, label=f"limit {qp_limit:g}")
    # the histories are sampled every output step; the maximum is taken at every solver step
    ax.plot(
        [result.time_of_max_s],
        [result.max_qp],
        "kv",
        ms=7,
        label=f"max {result.max_qp:.3f} ({result.wheel_of_max}, t = {result.time_of_max_s:.2f} s)",
    )
    ax.set_ylabel("Q/P [-]")
    ax.legend(loc="upper right")
    ax = axes[1]
    ta = result.track_accel_mps2[: t.size] / G_MPS2
    ax.plot(t[: ta.size], ta, lw=0.7, label="track surface (absolute)")
    ax.plot(t, h["ground_accel_mps2"] / G_MPS2, lw=0.6, alpha=0.6, label="ground")
    ax.set_ylabel("lateral accel. [g]")
    ax.legend(loc="upper right")
    ax = axes[2]
    ax.plot(t, 1000 * h["wheel_rail_dy_m"][:, ws], lw=0.8, label=f"wheelset {ws + 1} (worst wheel)")
    for sign in (1, -1):
        ax.axhline(sign * 1000 * flange_clearance_m, color="r", ls="--", lw=1)
    ax.set_ylabel("wheel–rail lateral\ndisplacement [mm]")
    ax.legend(loc="upper right")
    ax = axes[3]
    body = h["body_lateral_accel_mps2"]
    for c in range(body.shape[1]):
        ax.plot(
            t, body[:, c] / G_MPS2, lw=0.6, label=f"car {c + 1}" if body.shape[1] <= 8 else None
        )
    ax.set_ylabel("car-body lateral\naccel. [g]")
    ax.set_xlabel("record time [s]")
    if body.shape[1] <= 8:
        ax.legend(loc="upper right", ncol=4, fontsize="small")
    fig.suptitle(title)
    save_figure(fig, path, dpi=120)  # beside the file, renamed into place
