"""The study engine: ``rq run`` without the printing.

For every case (record i, speed j, period k) a task builds one
:class:`~railquake_cli.model.run.PreparedCase` (set up once, run ~10 times), runs the limit search
of :mod:`railquake_cli.study.search` on it, conditions the limit-state track-surface acceleration
(``measures:`` low-pass / resampling, :mod:`railquake_cli.measures.conditioning`) and computes its 15 measures with T1 = the case's period.
Tasks fan out through :mod:`railquake_cli.study.execution`; the results stream back to the one
writer here, which puts each case in its place in the results file as it arrives (so the file's
content does not depend on completion order) and flushes it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import math
import os
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli import G_MPS2
from railquake_cli.errors import (
    ConfigError,
    InputError,
    ParameterError,
    RailquakeError,
    RecordError,
    RunDiverged,
    RunFailure,
)
from railquake_cli.files import TEMP_MARK, check_can_create, is_disk_full, write_error
from railquake_cli.measures.conditioning import Conditioning, condition_motion, resample_factor
from railquake_cli.results import (
    CASE_CENSORED,
    CASE_DONE,
    CASE_FAILED,
    CASE_PENDING,
    CASE_UNSAFE_AT_ZERO,
    LIMIT_MODE_DIVERGED,
    CaseResult,
    ResultsWriter,
    read_header,
    read_results,
)
from railquake_cli.results.lock import OutputLock
from railquake_cli.results.reader import check_writable
from railquake_cli.results.schema import as_stored
from railquake_cli.study.config import Study
from railquake_cli.study.execution import StoppedBeforeStart, open_backend
from railquake_cli.study.progress import Progress, ProgressSink
from railquake_cli.study.search import SearchSettings, find_limit

# --------------------------------------------------------------------------------------------
# one case (runs in a worker process)


@dataclass(frozen=True)
class CaseTask:
    """Everything one case needs, picklable (sent to a worker)."""

    index: tuple[int, int, int]
    record_id: str
    accel_g: NDArray[np.float64]
    dt_s: float
    speed_kmh: float
    period_s: float
    window_s: tuple[float, float]
    params: Any  # ModelParams
    settings: SearchSettings
    measure_options: Any  # MeasureOptions
    conditioning: Conditioning
    stop_on_exceed: bool
    tail_s: float = 8.0
    realizations: int = 1
    vary: tuple[str, ...] = ("irregularity",)
    realization_quantile: float = 0.5
    definition: Any = None  # MeasureDefinition (None: the default)

    @property
    def label(self) -> str:
        return f"{self.record_id} {self.speed_kmh:g} km/h T1 {self.period_s:g} s"

    def prepare(self, k: int = 0) -> Any:
        """The case's :class:`~railquake_cli.model.run.PreparedCase` for realization ``k``
        (:func:`realization_setup`)."""
        from railquake_cli.model.run import prepare_case

        params, offset = realization_setup(self.params, k, self.realizations, self.vary)
        return prepare_case(
            params,
            self.accel_g,
            self.dt_s,
            self.speed_kmh,
            self.period_s,
            self.window_s,
            self.tail_s,
            entry_offset_m=offset,
        )


def realization_seed(seed: int, k: int) -> int:
    """The track-irregularity seed of realization ``k``: the study's own seed for k = 0 (so a
    study with one realization is the single-sample study), otherwise the first 32-bit word of
    ``numpy.random.SeedSequence([seed, k])`` (reproducible, and independent streams)."""
    if k == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(k)]).generate_state(1, dtype=np.uint32)[0])


def realization_setup(params: Any, k: int, n: int, vary: tuple[str, ...]) -> tuple[Any, float]:
    """(model parameters, train entry offset [m]) of realization k of n: the irregularity seed
    from :func:`realization_seed` when ``irregularity`` is varied, the train's starting position
    moved by k/n of a span when ``entry_phase`` is varied (k = 0: the study's own set-up)."""
    import dataclasses

    if k == 0:
        return params, 0.0
    if "irregularity" in vary:
        track = params.track.with_overrides({"seed": realization_seed(params.track.seed, k)})
        params = dataclasses.replace(params, track=track)
    offset = (k / n) * params.bridge.span_m if "entry_phase" in vary else 0.0
    return params, float(offset)


def _realization_order(results: list[CaseResult]) -> list[int]:
    """Realizations ordered by limit (a case unsafe at zero counts as 0, a censored one as its
    bound)."""

    def key(r: int) -> float:
        res = results[r]
        if res.state == CASE_UNSAFE_AT_ZERO:
            return 0.0
        return float(res.limit_pga_g)

    return sorted(range(len(results)), key=lambda r: (key(r), r))


def run_case(task: CaseTask) -> tuple[tuple[int, int, int], CaseResult]:
    """Run one case's limit search (for each realization); never raises (a failure is a failed
    CaseResult).

    With K realizations the case's limit state is the realization at the
    ``realization_quantile`` of their limits (numpy's "lower" rule: position ⌊q·(K−1)⌋ of the
    sorted limits, so K = 3, q = 0.5 is the median one, and K = 2 the lower one): an actual run,
    whose limit, measures and track record belong together. Every realization's limit, state,
    measures and evaluation count are kept. Any failed realization fails the case."""
    if task.realizations <= 1:
        return task.index, _run_one(task, 0)
    t0 = time.perf_counter()
    results = [_run_one(task, k) for k in range(task.realizations)]
    failed = [k for k, r in enumerate(results) if r.state == CASE_FAILED]
    names = list(results[0].measures) if results[0].measures else []
    for r in results:
        if r.measures:
            names = list(r.measures)
            break
    meas = np.full((task.realizations, len(names)), np.nan)
    for k, r in enumerate(results):
        for q, m in enumerate(names):
            if m in r.measures:
                meas[k, q] = float(r.measures[m])
    extra: dict[str, Any] = dict(
        realization_limit_pga_g=np.array([r.limit_pga_g for r in results], dtype=np.float64),
        realization_state=np.array([r.state for r in results], dtype=np.int8),
        realization_n_evaluations=np.array([r.n_evaluations for r in results], dtype=np.int16),
        realization_measures=meas,
        realization_measure_names=tuple(names),
        realization_track=_realization_tracks(results),
    )
    wall = time.perf_counter() - t0
    if failed:
        k = failed[0]
        return task.index, dataclasses.replace(
            results[k],
            wall_s=wall,
            message=f"realization {k} of {task.realizations}: {results[k].message}",
            realization_chosen=k,
            **extra,
        )
    order = _realization_order(results)
    pos = int(math.floor(task.realization_quantile * (task.realizations - 1) + 1e-12))
    chosen = order[pos]
    base = results[chosen]
    note = f"realization {chosen} of {task.realizations} (quantile {task.realization_quantile:g})"
    return task.index, dataclasses.replace(
        base,
        wall_s=wall,
        message="; ".join(x for x in (note, base.message) if x),
        realization_chosen=chosen,
        **extra,
    )


def _realization_tracks(results: list[CaseResult]) -> NDArray[np.float64]:
    """(K, 6, n) every realization's stored track motion (absolute a, v, d, then relative a, v,
    d; NaN where a realization has none, e.g. one unsafe at zero)."""
    from railquake_cli.results.schema import REALIZATION_TRACK_COMPONENTS

    n = max(r.track_accel_mps2.size for r in results)
    out = np.full((len(results), 6, n), np.nan)
    for k, r in enumerate(results):
        m = r.track_accel_mps2.size
        if not m:
            continue
        for c, name in enumerate(REALIZATION_TRACK_COMPONENTS):
            x = getattr(r, name)
            if x.size == m:
                out[k, c, :m] = x
    return out


def _run_one(task: CaseTask, k: int) -> CaseResult:
    """One realization's limit search of a case (the body of :func:`run_case`)."""
    t0 = time.perf_counter()
    history: Any = None
    notes: list[str] = []
    try:
        from railquake_cli.measures.definition import MeasureDefinition, limit_state_measures

        case = task.prepare(k)
        nonconverged = [0, 0]
        diverged: list[float] = []
        count_diverged = task.settings.on_diverged == "unsafe"

        def unsafe_diverged(pga_g: float, exc: RunDiverged) -> tuple[bool, float, Any]:
            # search.on_diverged: unsafe — the car body left its suspension's range before the
            # criterion fired: a derailment; the limit's mode is "diverged" when it brackets it
            exceedances[float(pga_g)] = {
                "mode": LIMIT_MODE_DIVERGED,
                "wheel": "",
                "time_s": exc.time_s,
            }
            diverged.append(float(pga_g))
            return True, math.inf, None

        def evaluate(pga_g: float) -> tuple[bool, float, Any]:
            try:
                run = case.run(pga_g, stop_on_exceed=task.stop_on_exceed)
            except RunFailure as exc:
                if task.stop_on_exceed:
                    if count_diverged and isinstance(exc, RunDiverged):
                        return unsafe_diverged(pga_g, exc)
                    raise
                # run to the end (Illinois), the train left the track and the run diverged:
                # the early-stopping run gives the verdict; its max Q/P is not the run's
                try:
                    run = case.run(pga_g, stop_on_exceed=True)
                except RunDiverged as again:
                    if count_diverged:
                        return unsafe_diverged(pga_g, again)
                    raise
                if not run.criterion_exceeded:
                    raise
                exceedances[float(pga_g)] = run.exceedance
                return True, math.inf, run
            if run.nonconverged_steps:
                nonconverged[0] += run.nonconverged_steps
                nonconverged[1] += 1
            if run.criterion_exceeded:
                exceedances[float(pga_g)] = run.exceedance
            return run.criterion_exceeded, run.max_qp, run

        exceedances: dict[float, Any] = {}
        outcome = find_limit(evaluate, task.settings)
        # the limit's mode: how the criterion fired in the smallest unsafe run (the bracket's
        # upper end)
        mode = exceedances.get(float(outcome.bracket_g[1])) or {}
        history = outcome.history_array()
        if diverged:
            notes.append(
                f"{len(diverged)} of {outcome.n_evaluations} runs diverged and counted as "
                f"unsafe (search.on_diverged), the lowest at {min(diverged):g} g"
            )
        if nonconverged[0]:
            notes.append(
                f"{nonconverged[0]} integration steps did not converge in {nonconverged[1]} of "
                f"{outcome.n_evaluations} runs (solver.max_iterations)"
            )
        if outcome.status == "unsafe_at_zero":
            zero = [e for e in outcome.history if e.pga_g == 0.0]
            qp0 = zero[-1].max_qp if zero else math.nan
            what = (
                "the run diverged with no earthquake (search.on_diverged: unsafe)"
                if 0.0 in diverged
                else f"criterion exceeded with no earthquake (max Q/P {qp0:.3g})"
            )
            return CaseResult(
                state=CASE_UNSAFE_AT_ZERO,
                history=history,
                n_evaluations=outcome.n_evaluations,
                wall_s=time.perf_counter() - t0,
                message="; ".join(
                    [
                        f"{what}: the train, track irregularity or criterion is wrong for this "
                        "speed",
                        *notes,
                    ]
                ),
            )
        run = outcome.payload
        tr = case.track_record(run)
        (accel, vel, disp, r_accel, r_vel, r_disp), dt = condition_motion(
            (tr.accel_mps2, tr.velocity_mps, tr.displacement_m, *tr.relative),
            tr.dt_s,
            task.conditioning,
        )
        accel, vel, disp = as_stored(accel), as_stored(vel), as_stored(disp)
        r_accel, r_vel, r_disp = as_stored(r_accel), as_stored(r_vel), as_stored(r_disp)
        measures = limit_state_measures(
            (accel, vel, disp),
            (r_accel, r_vel, r_disp),
            dt,
            task.period_s,
            task.measure_options,
            task.definition if task.definition is not None else MeasureDefinition(),
        )
        state = CASE_CENSORED if outcome.status == "censored" else CASE_DONE
        if state == CASE_CENSORED:
            notes.insert(0, f"safe at the search bound {outcome.limit_pga_g:g} g")
        return CaseResult(
            state=state,
            limit_pga_g=outcome.limit_pga_g,
            max_qp_at_limit=outcome.max_qp_at_limit,
            measures=measures,
            track_accel_mps2=accel,
            track_velocity_mps=vel,
            track_displacement_m=disp,
            track_rel_accel_mps2=r_accel,
            track_rel_velocity_mps=r_vel,
            track_rel_displacement_m=r_disp,
            track_dt_s=dt,
            history=history,
            n_evaluations=outcome.n_evaluations,
            wall_s=time.perf_counter() - t0,
            message="; ".join(notes),
            limit_mode=str(mode.get("mode", "")),
            limit_mode_wheel=str(mode.get("wheel", "")),
            limit_mode_time_s=float(mode.get("time_s", math.nan)),
        )
    except Exception as exc:  # recorded, the study goes on
        text = str(exc).splitlines()[0] if str(exc) else ""
        where = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
        at = f" [{Path(where.filename).name}:{where.lineno}]" if where is not None else ""
        return CaseResult(
            state=CASE_FAILED,
            history=history if history is not None else np.zeros((0, 3)),
            n_evaluations=0 if history is None else int(history.shape[0]),
            wall_s=time.perf_counter() - t0,
            message=f"{type(exc).__name__}: {text}{at}",
        )


# --------------------------------------------------------------------------------------------
# the study


@dataclass(frozen=True)
class RunOptions:
    """How to run a study (from the command line; none of it changes results)."""

    workers: int = 1
    backend: str = "loky"
    scheduler: str | None = None
    fresh: bool = False
    retry_failed: bool = False
    max_time_s: float | None = None
    command_line: str | None = None
    connect_timeout_s: float = 30.0
    strict: bool = False
    """Refuse (ConfigError, exit 2) a study whose speeds exceed its train preset's running range
    instead of warning."""


@dataclass(frozen=True)
class RunSummary:
    """What a run did (the CLI turns it into the last log line and the exit code)."""

    out_path: Path
    cases_total: int
    finished_before: int
    computed: int
    by_state: dict[int, int]
    file_counts: dict[int, int]
    status: str
    wall_s: float
    backup_path: Path | None = None
    stopped: str | None = None
    """"max-time" or "signal" when stopped early; the status is then "partial", or "not
    started" for a signal during the Dask scheduler check (nothing run, nothing written)."""

    @property
    def failed_in_file(self) -> int:
        return self.file_counts.get(CASE_FAILED, 0)


@dataclass
class _Stopper:
    deadline: float | None
    should_stop: Callable[[], bool] | None
    reason: str | None = field(default=None)

    def stop_now(self) -> bool:
        if self.reason is not None:
            return True
        if self.should_stop is not None and self.should_stop():
            self.reason = "signal"
        elif self.deadline is not None and time.monotonic() >= self.deadline:
            self.reason = "max-time"
        return self.reason is not None


def default_output(study_path: Path | str) -> Path:
    """``path/study.yaml`` -> ``path/study.h5``."""
    p = Path(study_path)
    return p.with_suffix(".h5") if p.suffix in (".yaml", ".yml") else p.with_name(p.name + ".h5")


def search_settings(study: Study) -> SearchSettings:
    s = study.config.search
    qp = study.params.criterion.derailment_coefficient
    return SearchSettings(
        method=s.method,
        steps=s.steps,
        pga_max_g=s.pga_max_g,
        on_safe_at_bound=s.on_safe_at_bound,
        extend_factor=s.extend_factor,
        max_extensions=s.max_extensions,
        check_zero=s.check_zero,
        qp_limit=qp if qp is not None else 0.8,
        relative_tolerance=s.relative_tolerance,
        on_diverged=s.on_diverged,
    )


def criterion_window(
    accel_g: NDArray[np.float64], dt_s: float, w: Any, duration_s: float | None = None
) -> tuple[float, float]:
    """The criterion window of one record [s] from a ``window:`` section (``WindowConfig``).

    A fixed ``start_s`` / ``duration_s`` window as given; otherwise the Husid interval from
    ``arias_from`` to ``arias_to`` (default 0 and 1: the whole record; ``arias_from: 0`` starts
    it at the record's first sample and ``arias_to: 1`` ends it at its last), capped at
    ``max_duration_s`` from its start, or ending ``duration_s`` after its start when that is
    given (``rq simulate --duration``)."""
    if w.start_s is not None and w.duration_s is not None:
        return (float(w.start_s), float(w.start_s + w.duration_s))
    from railquake_cli.measures import significant_duration

    acc = np.asarray(accel_g, dtype=np.float64)
    total = (acc.size - 1) * dt_s
    start, end = 0.0, total
    if w.arias_from > 0 or w.arias_to < 1:
        sd = significant_duration(acc * G_MPS2, dt_s, w.arias_from, w.arias_to)
        if w.arias_from > 0:
            start = sd.t_start_s
        if w.arias_to < 1:
            end = sd.t_end_s
    if duration_s is not None:
        end = start + duration_s
    elif w.max_duration_s is not None:
        end = min(end, start + w.max_duration_s)
    return (float(start), float(end))


def record_window(accel_g: NDArray[np.float64], dt_s: float, study: Study) -> tuple[float, float]:
    """The criterion window of one record [s] (the study's ``window:``; see
    :func:`criterion_window`)."""
    return criterion_window(accel_g, dt_s, study.config.window)


def load_records(study: Study) -> list[Any]:
    from railquake_cli.records import check_measurable, open_source

    sources: dict[tuple[str, str | None], Any] = {}
    out = []
    for r in study.records:
        key = (r.source, r.catalogue)
        if key not in sources:
            sources[key] = open_source(r.source, catalogue=r.catalogue, base_dir=r.base_dir)
        rec = sources[key].load(r.meta.id)
        accel = np.asarray(rec.accel_g)
        where = f"record {r.meta.id} ({rec.meta.path or r.source})"
        try:  # refused before the results file is created
            if accel.size < 2:
                raise RecordError(f"{where}: {accel.size} sample(s), expected at least 2")
            check_measurable(accel, rec.meta.dt_s, float(np.max(study.periods_s)), where)
        except RecordError as exc:
            raise study.error(("records",), str(exc)) from None
        out.append(rec)
    return out


def _check_conditioning(study: Study, records: list[Any]) -> Conditioning:
    m = study.config.measures
    cond = Conditioning.from_config(m)
    if m.resample_dt_s is not None:
        for rec in records:
            try:
                resample_factor(rec.dt_s, m.resample_dt_s)
            except ParameterError:
                raise study.error(
                    ("measures", "resample_dt_s"),
                    f"{m.resample_dt_s}: not a whole multiple of record {rec.id}'s dt = "
                    f"{rec.dt_s} s; expected a multiple of every record's dt",
                ) from None
            if m.lowpass_hz is None or m.lowpass_hz >= 0.5 / m.resample_dt_s:
                raise study.error(
                    ("measures", "lowpass_hz"),
                    f"{m.lowpass_hz}: resampling to {m.resample_dt_s} s needs a low-pass below "
                    f"its Nyquist frequency {0.5 / m.resample_dt_s:g} Hz (against aliasing)",
                )
    return cond


def build_tasks(study: Study, records: list[Any]) -> dict[tuple[int, int, int], CaseTask]:
    """Every case's task, keyed by (i, j, k)."""
    settings = search_settings(study)
    cond = _check_conditioning(study, records)
    stop_on_exceed = settings.method == "bisection"
    m = study.config.measures
    tail = float(m.tail_s) if m.tail_s is not None else 2.0 * float(m.period_max_s)
    tasks: dict[tuple[int, int, int], CaseTask] = {}
    for i, rec in enumerate(records):
        window = record_window(rec.accel_g, rec.dt_s, study)
        for j, speed in enumerate(study.speeds_kmh):
            for k, period in enumerate(study.periods_s):
                tasks[(i, j, k)] = CaseTask(
                    index=(i, j, k),
                    record_id=rec.id,
                    accel_g=np.asarray(rec.accel_g),
                    dt_s=float(rec.dt_s),
                    speed_kmh=float(speed),
                    period_s=float(period),
                    window_s=window,
                    params=study.params,
                    settings=settings,
                    measure_options=study.measure_options,
                    conditioning=cond,
                    stop_on_exceed=stop_on_exceed,
                    tail_s=tail,
                    realizations=study.config.search.realizations,
                    vary=tuple(study.config.search.vary),
                    realization_quantile=study.config.search.realization_quantile,
                    definition=study.measure_definition,
                )
    return tasks


def task_order(shape: tuple[int, int, int]) -> list[tuple[int, int, int]]:
    """Speed, then period, then record: a partial run completes whole (speed, period) slices,
    which is what the COV over records needs."""
    n_rec, n_v, n_t = shape
    return [(i, j, k) for j in range(n_v) for k in range(n_t) for i in range(n_rec)]


def run_study(
    study: Study,
    out_path: Path | str,
    options: RunOptions = RunOptions(),
    sink: ProgressSink | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> RunSummary:
    """Run (or resume) a study into ``out_path``.

    Raises
    ------
    LockHeld
        Another ``rq run`` writes ``out_path``.
    ConfigError
        The file holds a different study (names what changed; ``--fresh`` starts over).
    InputError
        Records that cannot be loaded, a bad backend or scheduler.
    RunFailure
        A worker process died (the finished cases stay in the file, status partial).
    """
    from railquake_cli.study.config import running_range_warning

    out = Path(out_path)
    if out.is_symlink():  # lock and write the file itself: a second name must not bypass the lock
        out = out.resolve()
    range_warning = running_range_warning(study)
    if range_warning is not None and options.strict:
        raise ConfigError(
            f"{study.path}: speeds_kmh: {range_warning}; --strict refuses it (lower the speeds or "
            "choose another train preset)"
        )
    if range_warning is not None and sink is not None:
        sink.note(f"warning: {range_warning}")
    t_start = time.monotonic()
    with OutputLock(out) as lock:
        if options.fresh or not out.exists():  # a new file will be made: the folder must allow it
            check_can_create(out.parent, out)
        # temporaries beside the file left by a killed run (and by older rq: NAME.tmp-PID): ours now
        for pattern in (f".{out.name}{TEMP_MARK}*", f"{out.name}.tmp-*"):
            for stale in out.parent.glob(pattern):
                with contextlib.suppress(OSError):
                    stale.unlink()
        backup: Path | None = None
        resume = out.exists() and not options.fresh
        if resume:
            header = read_header(out)
            check_writable(out, header)
            made = None
            if header["config_sha256"] != study.sha256:
                from railquake_cli.study.config import as_file_was_made

                made = as_file_was_made(study, header["config_canonical"])
                if made is not None and header["config_sha256"] == made.sha256:
                    study = made  # the file predates search.on_diverged: resume as it was made
                    if sink is not None:
                        sink.note(
                            f"note: {out.name} was written before search.on_diverged existed: "
                            "resumed with on_diverged: fail, as it was made (a diverged run "
                            "fails its case)"
                        )
            if header["config_sha256"] != study.sha256:
                from railquake_cli.study.config import config_diff

                # against the study as the file was made when it predates search.on_diverged and
                # the study leaves the key out: the diff names only what the user changed
                changes = config_diff(header["config_canonical"], (made or study).canonical)
                if any(c.startswith("model.solver.iteration: (absent)") for c in changes):
                    changes.append(
                        "the file predates the modified-Newton force iteration: add "
                        "`solver: {iteration: fixed_point}` to the study to continue it"
                    )
                if any(c.startswith("search.on_diverged: (absent)") for c in changes):
                    changes.append(
                        "the file predates search.on_diverged (a diverged run failed its case): "
                        "write `on_diverged: fail` under search (or leave the key out) to "
                        "continue it"
                    )
                raise ConfigError(
                    f"{out}: holds results of a different configuration of the study "
                    f"(changed: {'; '.join(changes) or 'unknown'}); resume needs the same "
                    "study, or use --fresh to start over (the old file is kept as a backup)"
                )
        records = load_records(study)
        if resume:
            check_record_contents(out, header["record_sha256"], study, records, sink)
        tasks = build_tasks(study, records)
        with contextlib.ExitStack() as stack:
            try:
                if should_stop is not None and should_stop():
                    raise StoppedBeforeStart  # a SIGTERM while the study and records were read
                backend = stack.enter_context(
                    open_backend(
                        options.backend,
                        options.workers,
                        options.scheduler,
                        options.connect_timeout_s,
                        should_stop,
                    )
                )
            except StoppedBeforeStart:  # SIGTERM before any case started: nothing written
                summary = _not_started(study, out, t_start)
                if sink is not None:
                    done = summary.finished_before
                    sink.finish(Progress(study.n_cases, done, 0), _summary_text(summary))
                return summary
            if out.exists() and options.fresh:
                stamp = _dt.datetime.now().strftime("%Y%m%dT%H%M%S")
                backup = out.with_name(f"{out.name}.bak-{stamp}")
                try:
                    out.rename(backup)
                except OSError as exc:
                    raise write_error(out, exc, kept=True) from None
            workers = backend.n_dask_workers if backend.name == "dask" else options.workers
            try:
                writer = _open_writer(resume, out, study, records, options, workers, backend.name)
            except (OSError, RuntimeError) as exc:
                raise write_failure(out, exc, _cases_in_file(out), study.n_cases) from None
            try:
                lock.cover(out)  # the file as opened (a rebuild or a new file is a new inode)
            except BaseException:
                writer.abandon()  # another run writes this file under another name
                raise
            n_safe = 0
            try:
                states = writer.states()
                redo = {CASE_PENDING, CASE_FAILED} if options.retry_failed else {CASE_PENDING}
                todo = [idx for idx in task_order(study.shape) if int(states[idx]) in redo]
                progress = Progress(
                    total=study.n_cases,
                    finished_before=int(np.count_nonzero(states != CASE_PENDING))
                    - sum(1 for idx in todo if states[idx] != CASE_PENDING),
                    todo=len(todo),
                )
                stopper = _Stopper(
                    None if options.max_time_s is None else t_start + options.max_time_s,
                    should_stop,
                )
                if sink is not None:
                    verb = "resuming" if resume else "starting"
                    where = (
                        f"a Dask cluster of {workers} workers ({options.scheduler})"
                        if backend.name == "dask"
                        else f"{workers} worker{'s' if workers != 1 else ''}"
                    )
                    sink.start(
                        progress,
                        f"{verb} {study.name}: {len(todo)} of {study.n_cases} cases to run "
                        f"({len(records)} records × {len(study.speeds_kmh)} speeds × "
                        f"{len(study.periods_s)} periods) on {where} -> {out}",
                    )

                n_safe = int(np.count_nonzero(states != CASE_PENDING))  # finished in the file

                def feed() -> Iterator[CaseTask]:
                    for idx in todo:
                        if stopper.stop_now():
                            return
                        yield tasks[idx]

                for idx, result in backend.map_unordered(run_case, feed()):
                    try:
                        writer.write_case(*idx, result)
                    except (OSError, RuntimeError) as exc:
                        writer.abandon()
                        raise write_failure(out, exc, n_safe, study.n_cases) from None
                    n_safe += int(states[idx] == CASE_PENDING)
                    progress.add(result)
                    if sink is not None:
                        sink.case(progress, idx, tasks[idx].label, result)
                final = writer.states()
                status = "complete" if not np.any(final == CASE_PENDING) else "partial"
                writer.set_status(status)
            finally:
                try:
                    writer.close()
                except (OSError, RuntimeError) as exc:
                    writer.abandon()
                    raise write_failure(out, exc, n_safe, study.n_cases) from None
    counts = {int(s): int(np.count_nonzero(final == s)) for s in np.unique(final)}
    summary = RunSummary(
        out_path=out,
        cases_total=study.n_cases,
        finished_before=progress.finished_before,
        computed=progress.computed,
        by_state=dict(progress.by_state),
        file_counts=counts,
        status=status,
        wall_s=time.monotonic() - t_start,
        backup_path=backup,
        stopped=stopper.reason if status == "partial" else None,
    )
    if sink is not None:
        sink.finish(progress, _summary_text(summary))
    return summary


def _not_started(study: Study, out: Path, t_start: float) -> RunSummary:
    """The summary of a run stopped by a signal before its backend was open (nothing run,
    nothing written): the results file as it is, or every case pending where there is none."""
    if out.exists():
        res = read_results(out)
        counts = {int(s): int(np.count_nonzero(res.state == s)) for s in np.unique(res.state)}
        status = str(res.status)
    else:
        counts, status = {CASE_PENDING: study.n_cases}, "not started"
    return RunSummary(
        out_path=out,
        cases_total=study.n_cases,
        finished_before=study.n_cases - counts.get(CASE_PENDING, 0),
        computed=0,
        by_state={},
        file_counts=counts,
        status=status,
        wall_s=time.monotonic() - t_start,
        stopped="signal",
    )


def _open_writer(
    resume: bool,
    out: Path,
    study: Study,
    records: Any,
    options: RunOptions,
    workers: int,
    backend: str,
) -> ResultsWriter:
    """Resume ``out`` or create it for the study."""
    from railquake_cli.measures.definition import (
        STORED_MEASURES,
        STORED_UNITS,
        MeasureDefinition,
    )
    from railquake_cli.study.config import train_provenance

    if resume:
        return ResultsWriter.resume(out, options.command_line, workers, backend)
    out.parent.mkdir(parents=True, exist_ok=True)
    return ResultsWriter.create(
        out,
        study.name,
        [rec.meta for rec in records],
        study.speeds_kmh,
        study.periods_s,
        STORED_MEASURES,
        STORED_UNITS,
        study.text,
        study.sha256,
        config_canonical=study.canonical,
        record_pga_g=[rec.pga_g for rec in records],
        max_evaluations=search_settings(study).max_evaluations,
        command_line=options.command_line,
        workers=workers,
        backend=backend,
        realizations=study.config.search.realizations,
        measure_definition=(study.measure_definition or MeasureDefinition()).as_dict(),
        train_preset=train_provenance(study),
        record_sha256=[rec.content_sha256 for rec in records],
    )


def check_record_contents(
    out: Path,
    stored: Sequence[str] | None,
    study: Study,
    records: Sequence[Any],
    sink: ProgressSink | None = None,
) -> None:
    """Refuse (ConfigError, exit 2) to resume ``out`` when a record's content differs from the
    one its finished cases were computed from (``records/content_sha256``, the sha256 of the
    samples as loaded): the same name no longer means the same record. A file written before
    hashes were stored resumes with a note (its records cannot be checked)."""
    if stored is None:
        if sink is not None:
            sink.note(
                f"note: {out} holds no record content hashes (written before rq stored them): "
                "the records' contents are not checked against its finished cases"
            )
        return
    for n, rec in enumerate(records):
        old = stored[n] if n < len(stored) else "(none)"
        new = rec.content_sha256
        if old != new:
            r = study.records[n]
            raise ConfigError(
                f"{out}: record {r.meta.id} ({rec.meta.path or r.source}) changed since the "
                f"file's cases were computed from it (content sha256 {old[:12]}… in the file, "
                f"{new[:12]}… now); resume needs the same records: restore the record, or use "
                "--fresh to start over (the old file is kept as a backup)"
            )


def _cases_in_file(path: Path) -> int:
    """Finished cases in a results file (0 when it cannot be read)."""
    try:
        return int(np.count_nonzero(read_results(path).state != CASE_PENDING))
    except Exception:
        return 0


def write_failure(path: Path, exc: BaseException, safe: int, total: int) -> RailquakeError:
    """One line for a results file that could not be written: a full disk says so and how many
    cases are safe in the file (the next ``rq run`` resumes from them), exit 1; a folder or file
    the user must change (read-only, no permission) exit 2 (``railquake_cli.files``)."""
    import shutil

    from railquake_cli.files import PATH_ERRNOS, error_errno

    text = str(exc)
    full = is_disk_full(exc)
    if not full and error_errno(exc) is None:
        try:
            full = shutil.disk_usage(path.parent).free < 1 << 20
        except OSError:
            pass
    failure: RailquakeError
    if full:
        failure = RunFailure(
            f"{path}: no space left on device ({safe} of {total} cases are safe in the file); "
            "free space and rerun to resume"
        )
    elif error_errno(exc) in PATH_ERRNOS:
        code = error_errno(exc)
        failure = InputError(
            f"{path}: cannot write there ({os.strerror(code or 0)}; {safe} of {total} cases are "
            "safe in the file); write elsewhere with -o, or make it writable and rerun to resume"
        )
    else:
        first = text.splitlines()[0] if text else type(exc).__name__
        failure = RunFailure(
            f"{path}: cannot write the results file ({first}; {safe} of {total} cases are safe "
            "in the file); rerun to resume"
        )
    # HDF5 keeps a file whose close failed open and would flush it again at interpreter exit,
    # which crashes (SIGSEGV) on the same full disk: the CLI ends the process without that
    setattr(failure, "hdf5_unclosed", True)  # noqa: B010
    return failure


def _summary_text(s: RunSummary) -> str:
    from railquake_cli.results import STATE_NAMES

    parts = [f"{n} {STATE_NAMES[k]}" for k, n in sorted(s.file_counts.items()) if n]
    why = {"max-time": " (stopped at --max-time)", "signal": " (stopped by a signal)"}.get(
        s.stopped or "", ""
    )
    if s.status == "not started":
        return f"not started{why}: nothing computed, no results file written ({s.out_path})"
    return (
        f"{s.status}{why}: {s.computed} cases computed in {s.wall_s:.1f} s; file {s.out_path}: "
        f"{', '.join(parts)}"
    )
