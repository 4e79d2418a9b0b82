"""``rq plan``: a study's cases, expected runs, simulated time, core-hours, wall-clock at
``-j N`` and ``--max-time`` slices, before it runs (:mod:`railquake_cli.study.cost`)."""

from __future__ import annotations

import math

import click

from railquake_cli.cli.output import info, json_option, print_json, print_text, warn
from railquake_cli.errors import InputError

MAX_WORKERS = 4096

_PLAN_EPILOG = """\b
Example:
  rq plan configs/reference.yaml -j 2 --max-time 8h
  rq plan configs/example.yaml --json
"""


@click.command("plan", epilog=_PLAN_EPILOG)
@click.argument("study_file", metavar="STUDY.yaml", type=click.Path(dir_okay=False))
@click.option(
    "-j",
    "--jobs",
    "jobs",
    type=int,
    default=None,
    help="Worker processes to plan for (default execution.workers, 1); 0 = every CPU here.",
)
@click.option(
    "--max-time",
    "max_time",
    metavar="DURATION",
    default=None,
    help="The --max-time of each rq run (2h, 90m, 3600): how many such runs the study needs.",
)
@click.option(
    "--calibrate",
    is_flag=True,
    help="Time rq bench's standard run here (3 runs, about 2 s) and scale the estimate to "
    "this machine.",
)
@click.option(
    "--machine-factor",
    "machine_factor",
    type=float,
    default=None,
    metavar="X",
    help="This machine is X times as slow as the calibration's (e.g. rq bench's standard_run_s "
    "/ 0.60).",
)
@json_option
def plan_command(
    study_file: str,
    jobs: int | None,
    max_time: str | None,
    calibrate: bool,
    machine_factor: float | None,
    as_json: bool,
) -> None:
    """Before a study runs: its cases, the runs its searches are expected to take, the
    simulated coupled seconds, the estimated core-hours and wall-clock at -j N, and how many
    `rq run --max-time` slices it needs. The cost model (docs/performance.md, "The cost
    model") is calibrated on committed per-case wall times; the machine is the calibration's
    unless --calibrate or --machine-factor say otherwise. Runs no simulation (--calibrate: three
    standard runs, under a second each on the calibration machine). Exit 2 on bad input."""
    from railquake_cli.report.plan import plan_blocks, plan_document
    from railquake_cli.study.config import load_study
    from railquake_cli.study.cost import estimate_other_stop, estimate_plan
    from railquake_cli.study.cost_calibration import CALIBRATION
    from railquake_cli.study.execution import available_cpus
    from railquake_cli.study.plan import plan_study
    from railquake_cli.study.progress import parse_duration

    if jobs is not None and not 0 <= jobs <= MAX_WORKERS:
        raise InputError(f"-j {jobs}: expected 0 (every CPU) to {MAX_WORKERS} workers")
    max_time_s = None
    if max_time is not None:
        try:
            max_time_s = parse_duration(max_time)
        except ValueError as exc:
            raise InputError(f"--max-time {exc}") from None
    if machine_factor is not None and not (math.isfinite(machine_factor) and machine_factor > 0):
        raise InputError(f"--machine-factor {machine_factor}: expected a number > 0")
    if calibrate and machine_factor is not None:
        raise InputError("--calibrate and --machine-factor: give one of them")
    study = load_study(study_file)
    workers = study.config.execution.workers if jobs is None else jobs
    if workers == 0:
        workers = available_cpus()
    plan = plan_study(study)
    for note in plan.notes:
        if note.startswith("warning: "):
            warn(note.removeprefix("warning: "))
        else:
            info(note)
    factor, source, standard_run_s = 1.0, "stored", None
    if machine_factor is not None:
        factor, source = machine_factor, "given"
    elif calibrate:
        from railquake_cli.bench.standard import time_standard_run

        info("rq plan: timing the standard run (--calibrate) ...")
        standard_run_s = time_standard_run(repeats=2)
        factor, source = standard_run_s / CALIBRATION.reference_standard_run_s, "measured"
    est = estimate_plan(plan, workers, max_time_s, CALIBRATION, factor, source)
    other = estimate_other_stop(plan, workers, max_time_s, CALIBRATION, factor, source)
    if as_json:
        print_json(plan_document(plan, est, standard_run_s, other))
    else:
        print_text(plan_blocks(plan, est, standard_run_s, other))


def register(group: click.Group) -> None:
    """Add ``rq plan`` to the ``rq`` group."""
    group.add_command(plan_command)
