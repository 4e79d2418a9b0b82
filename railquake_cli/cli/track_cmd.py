"""``rq track``: one case's limit-state track-surface record out of a results file, as PEER
AT2 (and VT2, DT2) files (:mod:`railquake_cli.results.track`)."""

from __future__ import annotations

from typing import Any

import click

from railquake_cli.cli.options import load_results
from railquake_cli.cli.outpath import force_option, guard_outputs
from railquake_cli.cli.output import info, json_option, print_json
from railquake_cli.results.track import export_track_record

TRACK_EXAMPLE = "\b\nExample:\n  rq track results.h5 --record RSN953_a --speed 300 --period 0.7 -o track.AT2 --velocity track.VT2 --displacement track.DT2\n  rq check track.AT2 --velocity track.VT2 --displacement track.DT2 --period 0.7 --speed 300 --results results.h5"


@click.command("track", epilog=TRACK_EXAMPLE)
@click.argument("results", metavar="RESULTS")
@click.option("--record", "record_id", required=True, metavar="ID", help="Record ID of the case.")
@click.option(
    "--speed", "speed_kmh", type=float, required=True, metavar="V", help="Studied speed [km/h]."
)
@click.option(
    "--period", "period_s", type=float, required=True, metavar="T", help="Studied period T1 [s]."
)
@click.option(
    "-o",
    "--output",
    "output",
    required=True,
    metavar="FILE.AT2",
    help="The AT2 file to write (in g).",
)
@click.option(
    "--velocity",
    "velocity_out",
    default=None,
    metavar="FILE.VT2",
    help="Also write the velocity (PEER VT2, cm/s).",
)
@click.option(
    "--displacement",
    "displacement_out",
    default=None,
    metavar="FILE.DT2",
    help="Also write the displacement (PEER DT2, cm).",
)
@click.option(
    "--motion",
    type=click.Choice(["absolute", "relative"]),
    default="absolute",
    show_default=True,
    help="The track's absolute motion, or its motion relative to the ground (the bridge's own "
    "deformation, what a designer's seismic analysis of the bridge gives).",
)
@click.option(
    "--support",
    type=click.IntRange(min=0),
    default=None,
    metavar="I",
    help="Instead of the track, write support I's ground motion (0: the abutment where the "
    "train enters) at the case's limit amplitude, for a study with ground.spatial.",
)
@force_option
@json_option
def track_command(
    results: str,
    record_id: str,
    speed_kmh: float,
    period_s: float,
    output: str,
    velocity_out: str | None,
    displacement_out: str | None,
    motion: str,
    support: int | None,
    force: bool,
    as_json: bool,
) -> None:
    """Export one case's limit-state track-surface lateral motion as PEER AT2 (and VT2, DT2).

    The absolute lateral motion of the track surface at the observation point at the case's
    limit amplitude (the largest found safe), over the whole ground motion from its first sample
    plus the free-vibration tail, as the study measured it (conditioned). The acceleration goes
    to the AT2 file in g; --velocity and --displacement write the velocity (cm/s) and
    displacement (cm), which are the ground's own plus the bridge's relative response. With
    --motion relative the files hold the motion relative to the ground (the bridge's own). `rq
    check` (with the same --motion) on the three files reproduces the case's stored measures of
    that motion; on the AT2 alone PV and PD come from integrating it from rest and agree closely
    but not exactly.

    With --support I (a study with a spatially varying input) the files hold support I's ground
    motion instead, at the case's limit amplitude, rebuilt from the stored study, its seed and
    the record (whose content must be the one the study ran); its first sample is at the record
    time the title states (before the record for the supports the wave reaches first).
    """
    guard_outputs(
        (("-o", output), ("--velocity", velocity_out), ("--displacement", displacement_out)),
        force=force,
    )
    res = load_results(results)
    if support is not None:
        _support_motion(
            res, record_id, speed_kmh, period_s, support, output, velocity_out,
            displacement_out, as_json,
        )  # fmt: skip
        return
    out = export_track_record(
        res, record_id, speed_kmh, period_s, output, velocity_out, displacement_out, motion
    )
    _, j, k = out.index
    if as_json:
        print_json(
            {
                "path": str(out.path),
                "files": out.files,
                "record": record_id,
                "speed_kmh": float(res.speeds_kmh[j]),
                "period_s": float(res.periods_s[k]),
                "npts": out.npts,
                "dt_s": out.dt_s,
                "limit_pga_g": out.limit_pga_g,
                "max_qp_at_limit": out.max_qp_at_limit,
                "measures": out.measures,
                "units": {m: res.units.get(m, "") for m in res.measures},
            }
        )
        return
    info(
        f"wrote {out.path}: {out.npts} samples at dt = {out.dt_s:g} s, peak "
        f"{out.peak_g:.4g} g (limit PGA {out.limit_pga_g:.4g} g, "
        f"max Q/P {out.max_qp_at_limit:.3f})"
    )
    written = out.files
    for kind in ("velocity", "displacement"):
        if kind in written:
            info(f"wrote {written[kind]}: the track {kind}")
    vd = (
        f" --velocity {written['velocity']} --displacement {written['displacement']}"
        if "velocity" in written and "displacement" in written
        else ""
    )
    info(
        f"check it with: rq check {out.path}{vd} --period {period_s:g} --speed {speed_kmh:g} "
        f"--results {res.path}" + (" --motion relative" if motion == "relative" else "")
    )


def _support_motion(
    res: Any,
    record_id: str,
    speed_kmh: float,
    period_s: float,
    support: int,
    output: str,
    velocity_out: str | None,
    displacement_out: str | None,
    as_json: bool,
) -> None:
    from railquake_cli import G_MPS2
    from railquake_cli.study.support_motion import case_support_motion, write_support_motion

    m = case_support_motion(res, record_id, speed_kmh, period_s, support)
    files = write_support_motion(
        m, res.name, record_id, speed_kmh, period_s, output, velocity_out, displacement_out
    )
    if as_json:
        print_json(
            {
                "path": output,
                "files": files,
                "record": record_id,
                "speed_kmh": speed_kmh,
                "period_s": period_s,
                "support": m.support,
                "supports": m.n_supports,
                "reference_support": m.reference,
                "x_m": m.x_m,
                "delay_s": m.delay_s,
                "t0_s": m.t0_s,
                "npts": int(m.accel_mps2.size),
                "dt_s": m.dt_s,
                "limit_pga_g": m.limit_pga_g,
            }
        )
        return
    info(
        f"wrote {output}: support {m.support} of {m.n_supports} (x = {m.x_m:g} m, the wave "
        f"{m.delay_s:+.3f} s behind support {m.reference}), {m.accel_mps2.size} samples at dt = "
        f"{m.dt_s:g} s from record time {m.t0_s:+.3f} s, peak "
        f"{abs(m.accel_mps2).max() / G_MPS2:.4g} g (limit PGA {m.limit_pga_g:.4g} g)"
    )
    for kind in ("velocity", "displacement"):
        if kind in files:
            info(f"wrote {files[kind]}: the support's ground {kind}")


def register(group: click.Group) -> None:
    """Add ``track`` to the ``rq`` group."""
    group.add_command(track_command)
