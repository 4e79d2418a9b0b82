"""``rq threshold``: the train's running-safety boundary diagram on synthetic inputs (the study is
:mod:`railquake_cli.study.threshold`, what it prints :mod:`railquake_cli.report.threshold`)."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

import click

from railquake_cli.cli.options import exclusive
from railquake_cli.cli.outpath import guard_output, own_figures
from railquake_cli.cli.output import (
    csv_option,
    info,
    json_option,
    print_csv,
    print_json,
    print_text,
    warn,
)
from railquake_cli.cli.run_cmd import MAX_WORKERS, ProgressReporter, sigterm_stops
from railquake_cli.errors import InputError


@click.command("threshold")
@click.argument("study_file", metavar="[STUDY.yaml]", required=False, type=click.Path())
@click.option(
    "--train",
    "train",
    metavar="PRESET",
    default=None,
    help="Train preset, written into the study as train: {preset: PRESET} [default: the "
    "built-in crh2-liu2021, not written].",
)
@click.option(
    "--speeds",
    "speeds",
    multiple=True,
    metavar="V,V,...",
    help="Train speeds [km/h], comma-separated (or repeat the option).",
)
@click.option(
    "--period", "period", default=None, metavar="T", help="The bridge's lateral period T1 [s]."
)
@click.option(
    "--freqs",
    "freqs",
    multiple=True,
    metavar="F,F,...",
    help="Frequencies of the inputs [Hz] (a narrow band's centre), comma-separated.",
)
@click.option(
    "--input",
    "input_kind",
    default="sine",
    show_default=True,
    metavar="sine|narrowband",
    help="sine: d(t) = w(t)·sin 2πft; narrowband: d(t) = w(t)·Σ cos(2πf_k t + φ_k), f_k "
    "evenly over f ± bandwidth/2, random phases (w: cosine ramps; acceleration its exact second "
    "derivative, peak 1 g).",
)
@click.option(
    "--bandwidth",
    "bandwidth",
    default=None,
    metavar="HZ",
    help="Width of a narrow-band input [Hz], below twice the lowest frequency [default: a "
    "quarter of each frequency].",
)
@click.option(
    "--seed", "seed", default=None, metavar="S", help="Seed of the narrow-band phases [default 0]."
)
@click.option(
    "--band",
    "band",
    default="0.3,2.0",
    show_default=True,
    metavar="LO,HI",
    help="Frequencies [Hz] each measure's COV is computed over.",
)
@click.option(
    "-o",
    "--out",
    "out",
    default=None,
    metavar="OUT.h5",
    help="Results file (a normal one: rq status, rank, report, export read it). Resumed if it "
    "exists.",
)
@click.option(
    "--inputs",
    "inputs_dir",
    default=None,
    metavar="DIR",
    help="Folder of the AT2 inputs and the generated threshold.yaml [default: OUT.inputs "
    "beside OUT.h5].",
)
@click.option(
    "--figure",
    "figure_dir",
    default=None,
    metavar="DIR",
    help="Write the threshold-spectrum figure of each speed, DIR/threshold-<V>kmh.png.",
)
@click.option(
    "-j",
    "--jobs",
    "jobs",
    type=int,
    default=1,
    show_default=True,
    help="Worker processes; 0 = every CPU.",
)
@click.option(
    "--fresh", is_flag=True, help="Start over; the old file is kept as OUT.h5.bak-<time>."
)
@click.option("--quiet", "-q", is_flag=True, help="No progress output (errors only).")
@json_option
@csv_option
def threshold_command(
    study_file: str | None,
    train: str | None,
    speeds: tuple[str, ...],
    period: str | None,
    freqs: tuple[str, ...],
    input_kind: str,
    bandwidth: str | None,
    seed: str | None,
    band: str,
    out: str | None,
    inputs_dir: str | None,
    figure_dir: str | None,
    jobs: int,
    fresh: bool,
    quiet: bool,
    as_json: bool,
    as_csv: bool,
) -> None:
    """The train's running-safety boundary diagram: for each speed and each frequency of a
    synthetic ground motion, the limit PGA the study's limit search finds on a bridge of period
    T1, and every stored measure's value at the limit against the frequency; per speed, each
    measure's COV over the band's frequencies (a flat threshold predicts derailment whatever a
    record's frequency content).

    The inputs are written as PEER AT2 files beside a generated study file
    (OUT.inputs/threshold.yaml) and run as `rq run` runs a study: the same lock, and rerunning the same
    command resumes. The method is the reference one (8 cars, Q/P 0.8, bisection of 8 halvings
    on [0, 1 g], censored at 1 g), or STUDY.yaml's train, contact, track, bridge, criterion,
    solver, search, window and measures sections (its records, speeds and periods replaced).
    Exit 1 when a case failed (the diagram is still printed; see `rq status OUT.h5`).

    \b
    Example:
      rq threshold --speeds 150,250,350 --period 0.1 --freqs 0.3,0.5,0.7,1,1.4,2 \\
          -o out/threshold.h5 --figure out/threshold-figures -j 2
      rq threshold --input narrowband --bandwidth 0.1 --seed 3 --speeds 250 --period 0.9 \\
          --freqs 0.5,1,2 -o out/nb.h5 --json
    """
    from railquake_cli.report.threshold import (
        band_cov_table,
        figure_names,
        threshold_csv,
        threshold_document,
        threshold_table,
        write_threshold_figures,
    )
    from railquake_cli.study.engine import RunOptions
    from railquake_cli.study.execution import available_cpus
    from railquake_cli.study.threshold import ThresholdSpec, parse_numbers, run_threshold

    exclusive(as_json=as_json, as_csv=as_csv)
    if out is None:
        raise InputError("-o: no results file; expected -o OUT.h5")
    if period is None:
        raise InputError(
            "--period: missing; expected the bridge's period T1 [s], e.g. --period 0.9"
        )
    periods = parse_numbers(period, "--period")
    if len(periods) != 1:
        raise InputError(f"--period {period}: expected one period [s]")
    band_values = parse_numbers(band, "--band")
    if len(band_values) != 2:
        raise InputError(f"--band {band}: expected LO,HI in Hz, e.g. --band 0.3,2")
    bw = None
    if bandwidth is not None:
        widths = parse_numbers(bandwidth, "--bandwidth")
        if len(widths) != 1:
            raise InputError(f"--bandwidth {bandwidth}: expected one width [Hz]")
        bw = widths[0]
    seed_value = None
    if seed is not None:
        try:
            seed_value = int(seed)
        except ValueError:
            raise InputError(f"--seed {seed!r}: expected a whole number >= 0") from None
    spec = ThresholdSpec(
        speeds_kmh=parse_numbers(speeds, "--speeds"),
        period_s=periods[0],
        freqs_hz=parse_numbers(freqs, "--freqs"),
        input_kind=input_kind,
        bandwidth_hz=bw,
        seed=seed_value,
        band_hz=(band_values[0], band_values[1]),
        train=train,
    )
    workers = available_cpus() if jobs == 0 else jobs
    if not 1 <= workers <= MAX_WORKERS:
        raise InputError(f"-j {jobs}: expected a number of workers from 0 to {MAX_WORKERS}")
    template = Path(study_file) if study_file else None
    figures = Path(figure_dir) if figure_dir else None
    if figures is not None:
        if figures.exists() and not figures.is_dir():
            raise InputError(f"--figure {figure_dir}: is a file, expected a folder")
        names = figure_names(spec.speeds_kmh)
        own = own_figures(figures, names)
        for name in names:
            guard_output(figures / name, "--figure", own=own, make_parent=True)
    options = RunOptions(
        workers=workers,
        fresh=fresh,
        command_line=" ".join(shlex.quote(a) for a in ["rq", *sys.argv[1:]]),
    )
    mode = "quiet" if quiet else ("rich" if sys.stderr.isatty() else "plain")
    with sigterm_stops() as stop:
        run = run_threshold(
            spec,
            Path(out),
            inputs_dir=Path(inputs_dir) if inputs_dir else None,
            template=template,
            options=options,
            sink=ProgressReporter(mode, None, 10, 60.0),
            should_stop=lambda: stop["flag"],
        )
    if figures is not None:
        written = write_threshold_figures(figures, run)
        if not quiet:
            info(f"figures: {', '.join(str(p) for p in written)}")
    if as_json:
        print_json(threshold_document(run))
    elif as_csv:
        table = threshold_csv(run)
        print_csv(table.header, table.rows)
    else:
        print_text([threshold_table(run), band_cov_table(run)])
    failed = run.summary.failed_in_file if run.summary is not None else 0
    if failed:
        warn(f"{run.results_path}: {failed} failed case(s) (see `rq status {run.results_path}`)")
        raise click.exceptions.Exit(1)


def register(group: click.Group) -> None:
    """Add ``rq threshold`` to the ``rq`` group."""
    group.add_command(threshold_command)
