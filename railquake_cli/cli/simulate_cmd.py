"""``rq simulate``: one train–bridge–earthquake run."""

from __future__ import annotations

from pathlib import Path

import click

from railquake_cli.cli.outpath import force_option, guard_outputs
from railquake_cli.cli.output import info, json_option, print_json, print_table
from railquake_cli.errors import InputError


@click.command("simulate")
@click.argument("study", required=False, type=click.Path(dir_okay=False))
@click.option(
    "--record",
    "record_name",
    required=True,
    help="SOURCE/ID, the path of an .AT2 file, or (with STUDY.yaml) the ID of one of its records.",
)
@click.option(
    "--vertical",
    "vertical_name",
    default=None,
    help="The vertical component of the same recording (SOURCE/ID or an .AT2 path), scaled by "
    "the record's factor; a study with ground.vertical: record pairs its own.",
)
@click.option("--speed", "speed_kmh", required=True, type=float, help="Train speed [km/h].")
@click.option("--period", "period_s", required=True, type=float, help="Bridge T1 [s].")
@click.option("--pga", "pga_g", required=True, type=float, help="Record scaled to this PGA [g].")
@click.option(
    "--cars", type=int, default=None, help="Cars in the train (default 8 or the study's)."
)
@click.option("--window-start", type=float, default=None, help="Window start in the record [s].")
@click.option("--duration", type=float, default=None, help="Window length [s].")
@click.option(
    "--kernel",
    type=click.Choice(["numba", "numpy"]),
    default=None,
    help="Integration kernel (numpy twin is slow; for checking).",
)
@click.option("--stop-on-exceed", is_flag=True, help="Stop once the criterion is exceeded.")
@click.option(
    "--out",
    "out_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the run (summary and histories) to this HDF5 file.",
)
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Draw Q/P, track acceleration, wheel–rail displacement, car-body acceleration.",
)
@force_option
@json_option
def simulate(
    study,
    record_name,
    vertical_name,
    speed_kmh,
    period_s,
    pga_g,
    cars,
    window_start,
    duration,
    kernel,
    stop_on_exceed,
    out_path,
    plot_path,
    force,
    as_json,
):
    """One train–bridge–earthquake run: the record scaled to PGA, the train at SPEED on a
    bridge of period T1. The criterion window defaults to the whole record (or the study's
    window settings when STUDY.yaml is given); --window-start / --duration set it in record
    time (--duration alone: that long from the window's default start). With STUDY.yaml its
    ground.spatial input moves the supports (a travelling wave, whose window then follows the
    train; a coherency model; or, for one of its records, the given support records).

    \b
    Example:
      rq simulate --record fema-p695:farfield/RSN953_a --speed 300 --period 0.7 --pga 0.2 --json
      rq simulate configs/example.yaml --record fema-p695:farfield/RSN953_a \\
          --speed 300 --period 0.7 --pga 0.2 --plot run.png
    """
    from railquake_cli.study.simulate import mode_of_max, simulate_one

    for option, path, suffixes in (
        ("--plot", plot_path, (".png", ".pdf", ".svg")),
        ("--out", out_path, (".h5", ".hdf5")),
    ):
        if path is None:
            continue
        target = Path(path)
        if target.suffix.lower() not in suffixes:
            raise InputError(f"{option} {path}: expected a {'/'.join(suffixes)} file name")
    guard_outputs((("--plot", plot_path), ("--out", out_path)), force=force)
    want_hist = True  # the mode of the maximum needs the wheel–rail displacement at its time
    case, result, meta = simulate_one(
        study_path=study,
        record_name=record_name,
        speed_kmh=speed_kmh,
        period_s=period_s,
        pga_g=pga_g,
        cars=cars,
        window_start_s=window_start,
        duration_s=duration,
        kernel=kernel,
        stop_on_exceed=stop_on_exceed,
        histories=want_hist,
        vertical_name=vertical_name,
    )
    if out_path:
        from railquake_cli.results.runfile import write_run

        write_run(out_path, result, meta)
        info(f"rq: wrote {out_path}")
    if plot_path:
        from railquake_cli.report.run_plot import plot_run

        crit = case.params.criterion.derailment_coefficient
        title = (
            f"{meta['record']}  PGA {pga_g:g} g  V {speed_kmh:g} km/h  T1 {period_s:g} s  "
            f"max Q/P {result.max_qp:.3f}"
        )
        plot_run(result, plot_path, title, crit, case.params.contact.flange_clearance_m)
        info(f"rq: wrote {plot_path}")
    summary = {
        "max_qp": result.max_qp,
        "criterion_exceeded": result.criterion_exceeded,
        "time_of_max_s": result.time_of_max_s,
        "wheel_of_max": result.wheel_of_max,
        "track_accel_peak_g": result.track_accel_peak_g,
        "steps": result.steps,
        "wall_s": result.wall_s,
        "max_unloading": result.max_unloading,
        **mode_of_max(result, case.params.contact.flange_clearance_m),
        "max_wheelset_lateral_N": result.max_wheelset_lateral_N,
        "nonconverged_steps": result.nonconverged_steps,
        "stopped_early": result.stopped_early,
        "record": meta["record"],
        "vertical": meta["vertical"],
        "vertical_pga_g": meta["vertical_pga_g"],
        "ground_spatial": meta["ground_spatial"],
        "speed_kmh": speed_kmh,
        "period_s": period_s,
        "pga_g": pga_g,
        "window_s": list(meta["window_s"]),
        "dt_s": case.dt_s,
        "bridge_spans": case.bridge.n_spans,
    }
    if as_json:
        print_json(summary)
    else:
        rows = [(k, v) for k, v in summary.items()]
        print_table(["quantity", "value"], rows, title="rq simulate")


def register(group: click.Group) -> None:
    """Add ``simulate`` to the ``rq`` group."""
    group.add_command(simulate)
