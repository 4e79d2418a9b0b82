"""``rq run`` (run or resume a study) and ``rq status`` (what a results file holds)."""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import shlex
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import click

from railquake_cli.cli.output import info, json_option, print_json, print_table, warn
from railquake_cli.errors import InputError
from railquake_cli.report.documents import status_data
from railquake_cli.report.plan import remaining_data, remaining_text
from railquake_cli.results import (
    CASE_CENSORED,
    CASE_DONE,
    CASE_FAILED,
    CASE_UNSAFE_AT_ZERO,
    STATE_NAMES,
    CaseResult,
)
from railquake_cli.study.progress import Progress, format_duration, parse_duration


@contextlib.contextmanager
def sigterm_stops() -> Iterator[dict[str, bool]]:
    """A SIGTERM handler for the block that only sets ``stop["flag"]`` (the engine's should_stop
    reads it: no new case starts, the running ones finish); the previous handler afterwards."""
    stop = {"flag": False}

    def on_term(signum: int, frame: Any) -> None:
        stop["flag"] = True

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        yield stop
    finally:
        signal.signal(signal.SIGTERM, previous)


# --------------------------------------------------------------------------------------------
# progress output


class ProgressReporter:
    """The engine's progress sink: rich bar on a terminal, plain lines otherwise, a log file."""

    def __init__(
        self,
        mode: str,
        log: IO[str] | None,
        every_cases: int,
        every_s: float,
    ) -> None:
        self.mode = mode  # "rich", "plain" or "quiet"
        self.log = log
        self.every_cases = every_cases
        self.every_s = every_s
        self._last_line = time.monotonic()
        self._last_count = 0
        self._bar: Any = None
        self._task: Any = None

    def _log(self, text: str) -> None:
        if self.log is not None:
            stamp = _dt.datetime.now().isoformat(timespec="seconds")
            try:
                self.log.write(f"{stamp} {text}\n")
                self.log.flush()
            except OSError as exc:  # a full disk: the log stops, the run (and its file) go on
                name = getattr(self.log, "name", "the log")
                self.log = None
                warn(
                    f"--log {name}: cannot write to it ({exc.strerror or exc}); the log stops "
                    "here, the run goes on"
                )

    def _err(self, text: str) -> None:
        if self.mode == "quiet":
            return
        if self._bar is not None:
            self._bar.console.print(text, markup=False, highlight=False)
        else:
            info(text)

    @staticmethod
    def _status_line(p: Progress) -> str:
        pct = 100.0 * p.finished / p.total if p.total else 100.0
        return (
            f"{p.finished}/{p.total} cases ({pct:.0f}%), {p.failed} failed this run, "
            f"elapsed {format_duration(p.elapsed_s)}, ETA {format_duration(p.eta_s)}"
        )

    def start(self, progress: Progress, message: str) -> None:
        self._log(message)
        if self.mode == "rich":
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )
            from rich.progress import Progress as RichProgress

            self._bar = RichProgress(
                TextColumn("[bold]cases"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[failed]} failed"),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                console=Console(stderr=True),
                transient=False,
            )
            self._bar.start()
            self._bar.console.print(message, markup=False, highlight=False)
            self._task = self._bar.add_task(
                "cases", total=progress.total, completed=progress.finished, failed=0
            )
        else:
            self._err(message)

    def case(
        self, progress: Progress, index: tuple[int, int, int], label: str, result: CaseResult
    ) -> None:
        state = STATE_NAMES[result.state]
        if result.state in (CASE_DONE, CASE_CENSORED):
            what = (
                f"limit {result.limit_pga_g:.4g} g, Q/P {result.max_qp_at_limit:.3f}, "
                f"{result.n_evaluations} runs"
            )
        else:
            what = result.message
        line = f"case {label}: {state}: {what} ({result.wall_s:.1f} s)"
        self._log(line)
        if result.state in (CASE_FAILED, CASE_UNSAFE_AT_ZERO):
            self._err(f"rq: {line}")
        if self._bar is not None:
            self._bar.update(self._task, completed=progress.finished, failed=progress.failed)
            return
        now = time.monotonic()
        due = (
            progress.computed - self._last_count >= self.every_cases
            or now - self._last_line >= self.every_s
            or progress.computed == progress.todo
        )
        if due:
            self._last_line, self._last_count = now, progress.computed
            status = self._status_line(progress)
            self._err(status)
            self._log(status)

    def note(self, message: str) -> None:
        self._log(message)
        if message.startswith("warning:"):
            warn(message[len("warning:") :].strip())  # not progress: shown under --quiet too
            return
        self._err(message)

    def finish(self, progress: Progress, message: str) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
        self._log(message)
        self._err(message)


# --------------------------------------------------------------------------------------------
# rq run


# the most worker processes a run may ask for (execution.workers has the same bound)
MAX_WORKERS = 4096

_RUN_EPILOG = """\b
Example:
  rq run configs/example.yaml -o out/example.h5 -j 2
  rq run study.yaml --max-time 6h --quiet --log study.log   # from cron; rerun to continue
  rq run study.yaml --backend dask --scheduler tcp://head:8786
"""


def _check_log_is_not_an_input(log: Path, study: Path, out: Path) -> None:
    """InputError when --log names the study file, the results file or its lock (the same file
    by any name: a symlink or hard link too): appending a log to them would damage them."""
    from railquake_cli.results.lock import lock_path

    for what, other in (
        ("the study file", study),
        ("the results file", out),
        ("the results file's lock", lock_path(out)),
    ):
        same = log.resolve() == other.resolve()
        if not same and log.exists() and other.exists():
            try:
                same = os.path.samefile(log, other)
            except OSError:
                same = False
        if same:
            raise InputError(
                f"--log {log}: is {what} ({other}); expected a log file of its own, "
                "e.g. --log study.log"
            )


@click.command("run", epilog=_RUN_EPILOG)
@click.argument("study_file", metavar="STUDY.yaml", type=click.Path(dir_okay=False))
@click.option(
    "-o",
    "--out",
    "out",
    metavar="OUT.h5",
    type=click.Path(dir_okay=False),
    help="Results file (default: the study file with .h5, beside it). Resumed if it exists.",
)
@click.option(
    "-j",
    "--jobs",
    "jobs",
    type=int,
    default=None,
    help="Worker processes (default execution.workers, 1); 0 = every CPU.",
)
@click.option(
    "--backend",
    type=click.Choice(["loky", "dask"]),
    default=None,
    help="loky: local processes (default); dask: an existing Dask cluster (--scheduler).",
)
@click.option("--scheduler", metavar="ADDR", default=None, help="Dask scheduler address.")
@click.option(
    "--max-time",
    "max_time",
    metavar="DURATION",
    default=None,
    help="Stop starting cases after this long (2h, 90m, 3600); finish the running ones, "
    "write, exit 0 with the study partial.",
)
@click.option(
    "--fresh", is_flag=True, help="Start over; the old file is kept as OUT.h5.bak-<time>."
)
@click.option("--retry-failed", is_flag=True, help="On resume, run failed cases again too.")
@click.option(
    "--strict",
    is_flag=True,
    help="Refuse (exit 2) a study whose speeds exceed its train preset's running range, "
    "instead of warning.",
)
@click.option("--quiet", "-q", is_flag=True, help="No progress output (errors only).")
@click.option(
    "--log",
    "log_file",
    metavar="FILE",
    type=click.Path(dir_okay=False),
    default=None,
    help="Append a timestamped log line per case to FILE.",
)
def run_command(
    study_file: str,
    out: str | None,
    jobs: int | None,
    backend: str | None,
    scheduler: str | None,
    max_time: str | None,
    fresh: bool,
    retry_failed: bool,
    strict: bool,
    quiet: bool,
    log_file: str | None,
) -> None:
    """Run (or resume) a study: for every (record, speed, period) case, search the record
    amplitude at which the train derails, and write limits, measures and histories to OUT.h5.

    An existing OUT.h5 of the same study is resumed (finished cases are kept); one of a
    different configuration is refused (exit 2, naming what changed) unless --fresh. Exit codes:
    0 done (or stopped by --max-time), 1 some case failed (see `rq status`), 2 bad input,
    75 another `rq run` is writing OUT.h5.
    """
    from railquake_cli.study.config import load_study
    from railquake_cli.study.engine import RunOptions, default_output, run_study
    from railquake_cli.study.execution import available_cpus

    # the SIGTERM handler from the start: a signal while the study and its records are read
    # (seconds for a bundled set) ends the run before any case, exit 0, nothing written
    with sigterm_stops() as stop:
        study = load_study(study_file)
        ex = study.config.execution
        workers = ex.workers if jobs is None else jobs
        if workers == 0:
            workers = available_cpus()
        if workers < 0:
            raise click.BadParameter("expected a number of workers >= 0", param_hint="-j")
        if workers > MAX_WORKERS:
            raise click.BadParameter(
                f"{workers} workers: expected at most {MAX_WORKERS} (0 = every CPU)",
                param_hint="-j",
            )
        max_time_s = None
        if max_time is not None:
            try:
                max_time_s = parse_duration(max_time)
            except ValueError as exc:
                raise click.BadParameter(str(exc), param_hint="--max-time") from None
        options = RunOptions(
            workers=workers,
            backend=backend or ex.backend,
            scheduler=scheduler or ex.scheduler,
            connect_timeout_s=ex.scheduler_timeout_s,
            fresh=fresh,
            retry_failed=retry_failed,
            max_time_s=max_time_s,
            command_line=" ".join(shlex.quote(a) for a in ["rq", *sys.argv[1:]]),
            strict=strict,
        )
        out_path = Path(out) if out else default_output(study_file)
        if out_path.is_symlink():  # lock and write the file itself, not a second name of it
            out_path = out_path.resolve()
        mode = "quiet" if quiet else ("rich" if sys.stderr.isatty() else "plain")
        log = None
        if log_file:
            _check_log_is_not_an_input(Path(log_file), Path(study_file), out_path)
            try:
                log = open(log_file, "a", encoding="utf-8")  # noqa: SIM115
            except OSError as exc:
                raise InputError(
                    f"--log {log_file}: cannot open it for appending ({exc.strerror or exc})"
                ) from None
        try:
            reporter = ProgressReporter(mode, log, ex.progress_every_cases, ex.progress_every_s)
            summary = run_study(study, out_path, options, reporter, lambda: stop["flag"])
        finally:
            if log is not None:
                with contextlib.suppress(OSError):  # what a full disk refused was said already
                    log.close()
        if summary.failed_in_file:
            raise click.exceptions.Exit(1)


# --------------------------------------------------------------------------------------------
# rq status


_STATUS_EPILOG = """\b
Example:
  rq status out/example.h5
  rq status out/example.h5 --json
"""


@click.command("status", epilog=_STATUS_EPILOG)
@click.argument("results", metavar="OUT.h5", type=click.Path(dir_okay=False))
@json_option
def status_command(results: str, as_json: bool) -> None:
    """What a results file holds: cases total / done / censored / failed / pending, elapsed
    time, an estimate of the time left, the config hash and rq version, and every failed case
    with its message. Works on a file being written or left by a killed run.

    Also names the temporary files rq's writers left beside its outputs (.NAME.rq-tmp-PID-RANDOM
    in its folder and in its rq threshold inputs folder: a write killed before it finished; --json
    key stale_temporaries). They are listed, never removed: `rq run` removes its results file's
    own when it resumes it."""
    from railquake_cli.measures.definition import MeasureDefinition

    data = status_data(results)
    data.update(remaining_data(results))  # the cost model's time left (rq plan's model)
    if as_json:
        print_json(data)
        return
    rows = [
        ["study", data["name"]],
        ["status", data["status"]],
        ["cases", data["cases_total"]],
        ["done", data["cases_done"]],
        ["censored (safe at the bound)", data["cases_censored"]],
        ["unsafe at zero", data["cases_unsafe_at_zero"]],
        ["failed", data["cases_failed"]],
        ["pending", data["cases_pending"]],
        ["elapsed", format_duration(data["elapsed_s"])],
        [
            "time left (estimate)",
            f"{format_duration(data['eta_s'])} at {data['eta_workers']} worker(s)"
            if data["cases_pending"]
            else "-",
        ],
        ["time left (cost model)", remaining_text(data) if data["cases_pending"] else "-"],
        ["config sha256", data["config_sha256"][:16] + "…"],
        [
            "limit modes",
            ", ".join(f"{m} {n}" for m, n in data["limit_modes"].items()) or "-",
        ],
        ["written by rq", data["version"]],
        ["train", _train_text(data)],
        ["measures defined by", MeasureDefinition.from_dict(data["measure_definition"]).describe()],
    ]
    if data["cases_damaged_values"]:
        rows.append(
            [
                "damaged values",
                f"{data['cases_damaged_values']} case(s) (see `rq verify {results}`; every "
                "command that reduces them refuses the file)",
            ]
        )
    if data["stale_temporaries"]:
        rows.append(
            [
                "stale temporary files",
                f"{len(data['stale_temporaries'])}: {', '.join(data['stale_temporaries'])} (left "
                "by a write stopped before it finished, or one going on now; delete them once "
                "no rq command writes there)",
            ]
        )
    derived = data["derived_from"]
    if derived:
        changed = ", ".join(f"{k}={v}" for k, v in (derived.get("set") or {}).items())
        rows.append(
            [
                "derived from",
                f"{derived.get('source')} (sha256 {str(derived.get('source_sha256'))[:16]}…) "
                f"by {derived.get('command')}: {changed}",
            ]
        )
    print_table(["", ""], rows, title=str(results))
    if data["failed"]:
        print_table(
            ["record", "speed km/h", "T1 s", "state", "message"],
            [
                [f["record"], f["speed_kmh"], f["period_s"], f["state"], f["message"]]
                for f in data["failed"]
            ],
            title="failed cases",
        )


def _train_text(data: dict[str, Any]) -> str:
    """The status table's train line: the preset, the fields the study overrode, the warning."""
    text = str(data["train_preset"])
    if data["train_overrides"]:
        text += " with " + ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                                     for k, v in data["train_overrides"].items())  # fmt: skip
    if data["running_range_warning"]:
        text += f" (beyond its running range, {data['running_range_kmh']:g} km/h)"
    return text


def register(group: click.Group) -> None:
    """Add ``rq run`` and ``rq status`` to the ``rq`` group."""
    group.add_command(run_command)
    group.add_command(status_command)
