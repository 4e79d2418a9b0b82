"""A study resolved once, before it runs: the plan the engine executes.

:func:`plan_study` reads and checks every input of a study once (as OpenQuake's calculators do in
their ``pre_execute``): the parsed config and its identity — against the results file it resumes,
when there is one (a file written before ``search.on_diverged`` is resumed as it was made; any
other change is refused, naming it) —, the train with its provenance and running range, the
records loaded with their content hashes (checked against the file's), the search settings, the
track record's conditioning and every case's :class:`~railquake_cli.study.case.CaseTask`. The
:class:`StudyPlan` is immutable; :mod:`railquake_cli.study.engine` only runs it and never goes
back to the study file or its configuration.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli import G_MPS2
from railquake_cli.errors import ConfigError, ParameterError, RecordError
from railquake_cli.measures.conditioning import Conditioning, resample_factor
from railquake_cli.study.case import CaseTask
from railquake_cli.study.config import Study
from railquake_cli.study.identity import as_file_was_made, config_diff
from railquake_cli.study.provenance import (
    running_range_kmh,
    running_range_warning,
    train_provenance,
)
from railquake_cli.study.search import SearchSettings

Index = tuple[int, int, int]


@dataclass(frozen=True)
class StudyPlan:
    """A study resolved for running (:func:`plan_study`): nothing in it is read again."""

    study: Study
    """The parsed config and its identity (``sha256``, ``canonical``), as the results file being
    resumed was made."""
    records: tuple[Any, ...]
    """The records (``railquake_cli.records.Record``), loaded, each with its content hash."""
    train: Mapping[str, Any]
    """The train's provenance as the results file records it (:func:`train_provenance`: preset,
    overrides, running range, the range warning or None)."""
    settings: SearchSettings
    conditioning: Conditioning
    tasks: Mapping[Index, CaseTask]
    """Every case's task, keyed by (record, speed, period) index."""
    resume: bool
    """The plan continues an existing results file (its identity checked)."""
    notes: tuple[str, ...] = ()
    """Lines for the user (warnings and notes) found while resolving, in order."""

    @property
    def name(self) -> str:
        return self.study.name

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.study.shape

    @property
    def n_cases(self) -> int:
        return self.study.n_cases

    def order(self) -> list[Index]:
        """The cases in the order they are run (:func:`task_order`)."""
        return task_order(self.shape)


def plan_study(
    study: Study,
    out: Path | None = None,
    header: Mapping[str, Any] | None = None,
    strict: bool = False,
) -> StudyPlan:
    """Resolve ``study`` for a run into ``out``, resuming the file whose header is ``header``
    (``results.read_header``; None: a new file).

    Raises
    ------
    ConfigError
        ``strict`` and the speeds exceed the train preset's running range; the file holds a
        different study (names what changed) or was computed from records whose contents
        changed; a record or ``measures:`` setting that cannot be run.
    InputError
        A record that cannot be loaded.
    """
    notes: list[str] = []
    warning = running_range_warning(study)
    if warning is not None and strict:
        raise ConfigError(
            f"{study.path}: speeds_kmh: {warning}; --strict refuses it (lower the speeds or "
            "choose another train preset)"
        )
    if warning is not None:
        notes.append(f"warning: {warning}")
    if study.skipped_no_vertical:
        n = len(study.skipped_no_vertical)
        shown = ", ".join(study.skipped_no_vertical[:6])
        more = f" and {n - 6} more" if n > 6 else ""
        notes.append(
            f"warning: ground.missing_vertical: skip left out {n} record{'s' if n > 1 else ''} "
            f"with no vertical component: {shown}{more}"
        )
    where = out if out is not None else Path("<results>")
    if header is not None:
        study = _as_in_file(study, where, header, notes)
    records = load_records(study)
    if header is not None:
        note = check_record_contents(where, header.get("record_sha256"), study, records)
        if note is not None:
            notes.append(note)
    settings = search_settings(study)
    cond = check_conditioning(study, records)
    return StudyPlan(
        study=study,
        records=tuple(records),
        train=train_provenance(study),
        settings=settings,
        conditioning=cond,
        tasks=build_tasks(study, records, settings, cond),
        resume=header is not None,
        notes=tuple(notes),
    )


def _as_in_file(study: Study, out: Path, header: Mapping[str, Any], notes: list[str]) -> Study:
    """The study as the results file ``out`` holds it: itself when the identities agree; as it
    was made when the file predates ``search.on_diverged`` and the study leaves the key out (a
    note says so); otherwise a ConfigError naming what changed."""
    if header["config_sha256"] == study.sha256:
        return study
    made = as_file_was_made(study, header["config_canonical"])
    if made is not None and header["config_sha256"] == made.sha256:
        notes.append(
            f"note: {out.name} was written before search.on_diverged existed: resumed with "
            "on_diverged: fail, as it was made (a diverged run fails its case)"
        )
        return made
    # against the study as the file was made when it predates search.on_diverged and the study
    # leaves the key out: the diff names only what the user changed
    changes = config_diff(header["config_canonical"], (made or study).canonical)
    if any(c.startswith("model.solver.iteration: (absent)") for c in changes):
        changes.append(
            "the file predates the modified-Newton force iteration: add "
            "`solver: {iteration: fixed_point}` to the study to continue it"
        )
    if any(c.startswith("search.on_diverged: (absent)") for c in changes):
        changes.append(
            "the file predates search.on_diverged (a diverged run failed its case): write "
            "`on_diverged: fail` under search (or leave the key out) to continue it"
        )
    raise ConfigError(
        f"{out}: holds results of a different configuration of the study "
        f"(changed: {'; '.join(changes) or 'unknown'}); resume needs the same study, or use "
        "--fresh to start over (the old file is kept as a backup)"
    )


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
    """The study's records, loaded (each with its content hash, ``Record.content_sha256``);
    a record too short to measure is refused at the study's ``records`` line."""
    from railquake_cli.records import Record, check_measurable, open_source

    sources: dict[tuple[str, str | None], Any] = {}
    out = []
    for r in study.records:
        key = (r.source, r.catalogue)
        if key not in sources:
            sources[key] = open_source(r.source, catalogue=r.catalogue, base_dir=r.base_dir)
        rec = sources[key].load(r.meta.id)
        accel = np.asarray(rec.accel_g)
        where = f"record {r.meta.id} ({rec.meta.path or r.source})"
        if r.vertical_id is not None:
            vert = sources[key].load(r.vertical_id)
            if not math.isclose(vert.dt_s, rec.dt_s, rel_tol=1e-9):
                raise study.error(
                    ("records",),
                    f"{where}: its vertical {r.vertical_id} is sampled at dt = {vert.dt_s} s, "
                    f"the horizontal at {rec.dt_s} s; expected the components of one recording "
                    "at one step",
                )
            rec = Record(rec.meta, rec.accel_g, vert)
        if r.support_files is not None:
            from railquake_cli.model.spatial_input import SpatialInput
            from railquake_cli.study.ground import support_accelerations

            ref = SpatialInput.reference_support(len(r.support_files) - 1)
            try:
                sup = support_accelerations(rec, r.support_files, ref, where)
            except RecordError as exc:
                raise study.error(("ground", "spatial", "support_records"), str(exc)) from None
            rec = Record(rec.meta, rec.accel_g, rec.vertical, sup)
        try:  # refused before the results file is created
            if accel.size < 2:
                raise RecordError(f"{where}: {accel.size} sample(s), expected at least 2")
            check_measurable(accel, rec.meta.dt_s, float(np.max(study.periods_s)), where)
        except RecordError as exc:
            raise study.error(("records",), str(exc)) from None
        out.append(rec)
    return out


def check_conditioning(study: Study, records: Sequence[Any]) -> Conditioning:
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


def build_tasks(
    study: Study,
    records: Sequence[Any],
    settings: SearchSettings | None = None,
    cond: Conditioning | None = None,
) -> dict[tuple[int, int, int], CaseTask]:
    """Every case's task, keyed by (i, j, k) (:class:`~railquake_cli.study.case.CaseTask`),
    sharing ``settings`` and ``cond`` (resolved from the study when not given)."""
    if settings is None:
        settings = search_settings(study)
    if cond is None:
        cond = check_conditioning(study, records)
    stop_on_exceed = settings.method == "bisection"
    m = study.config.measures
    tail = float(m.tail_s) if m.tail_s is not None else 2.0 * float(m.period_max_s)
    geometry_bytes = int(study.config.execution.geometry_table_max_mib * 2**20)
    stop_cfg = study.config.search.safe_run_stop
    safe_stop = stop_cfg.rule() if stop_cfg is not None else None
    # the safe-run stop acts within the train's running range only: beyond it the train's own
    # hunting can set in at any time, earthquake or not (docs/performance.md, "Where
    # derailments happen"), so no time after the shaking is safe to stop at
    range_kmh = running_range_kmh(study) if safe_stop is not None else math.inf
    spatial = study.config.ground.spatial.spatial_input()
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
                    geometry_table_max_bytes=geometry_bytes,
                    safe_stop=safe_stop if speed <= range_kmh + 1e-9 else None,
                    vertical_accel_g=(
                        np.asarray(rec.vertical.accel_g) * study.config.ground.vertical_scale
                        if rec.vertical is not None
                        else None
                    ),
                    spatial=spatial,
                    support_accel_g=(
                        np.asarray(rec.supports) if rec.supports is not None else None
                    ),
                )
    return tasks


def task_order(shape: tuple[int, int, int]) -> list[tuple[int, int, int]]:
    """Speed, then period, then record: a partial run completes whole (speed, period) slices,
    which is what the COV over records needs."""
    n_rec, n_v, n_t = shape
    return [(i, j, k) for j in range(n_v) for k in range(n_t) for i in range(n_rec)]


def check_record_contents(
    out: Path,
    stored: Sequence[str] | None,
    study: Study,
    records: Sequence[Any],
) -> str | None:
    """Refuse (ConfigError, exit 2) to resume ``out`` when a record's content differs from the
    one its finished cases were computed from (``records/content_sha256``, the sha256 of the
    samples as loaded): the same name no longer means the same record. A file written before
    hashes were stored resumes with a note (its records cannot be checked), which is returned."""
    if stored is None:
        return (
            f"note: {out} holds no record content hashes (written before rq stored them): "
            "the records' contents are not checked against its finished cases"
        )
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
    return None
