"""``rq remeasure``: every limit state's measures recomputed under another definition.

A results file keeps each limit state's whole-record track motion, absolute and relative to the
ground (and, with realizations, every realization's). The measures are a function of that motion
and of the ``measures:`` section's definition keys (docs/measures.md, "Measure definitions"), so a
definition can be changed without rerunning a single train–bridge run: the source file is copied
to a new one, the measures of every case with a limit state (done or censored) are recomputed
with :func:`railquake_cli.measures.definition.limit_state_measures` — the function ``rq run``
uses — and the new file records where it came from (``derived_from``: the source's path and
SHA-256, the keys changed, the time). The source is never modified and the new file never
replaces an existing one.

The keys that act before the motion is stored (the low-/high-pass conditioning, resampling, the
free-vibration tail) cannot be changed this way: they need a rerun, and saying so is an error.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from railquake_cli.errors import InputError, ParameterError, ResultsError
from railquake_cli.files import write_atomically, write_error
from railquake_cli.study.config import MEASURE_DEFINITION_KEYS

REMEASURE_KEYS = MEASURE_DEFINITION_KEYS + (
    "period_min_s",
    "period_max_s",
    "n_periods",
    "damping",
    "intensity_period_min_s",
    "intensity_period_max_s",
    "baseline",
)
"""The ``measures:`` keys ``rq remeasure`` may set (they act on the stored motion)."""
RERUN_KEYS = (
    "lowpass_hz",
    "lowpass_order",
    "highpass_hz",
    "highpass_order",
    "resample_dt_s",
    "tail_s",
)
"""The ``measures:`` keys applied before the motion is stored (a rerun changes them)."""


@dataclass(frozen=True)
class RemeasureSummary:
    """What :func:`remeasure` did."""

    source: Path
    out: Path
    source_sha256: str
    changed: dict[str, Any]
    definition: str
    """The new definition in words (``MeasureDefinition.describe``)."""
    cases: int
    """Cases whose measures were recomputed."""
    realizations: int
    """Realization limit states recomputed (K > 1; 0 otherwise)."""
    wall_s: float


def parse_setting(text: str) -> tuple[str, Any]:
    """``measures.KEY=VALUE`` (VALUE read as YAML: ``relative``, ``[0.1, 2.5]``, ``{PD:
    relative}``) → (dotted key, value); InputError naming what is wrong."""
    if "=" not in text:
        raise InputError(f"--set {text!r}: expected measures.KEY=VALUE")
    key, raw = text.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if parts[0] != "measures" or len(parts) < 2 or not all(parts):
        raise InputError(
            f"--set {text!r}: only the measures: section's definition keys can be changed "
            f"without rerunning; expected measures.KEY=VALUE with KEY one of "
            f"{', '.join(REMEASURE_KEYS)}"
        )
    if parts[1] in RERUN_KEYS:
        raise InputError(
            f"--set {key}: applied to the track motion before it is stored; changing it needs a "
            "rerun of the study (`rq run STUDY.yaml --fresh`)"
        )
    if parts[1] not in REMEASURE_KEYS:
        raise InputError(
            f"--set {key}: not a key of measures:; expected one of {', '.join(REMEASURE_KEYS)}"
        )
    if len(parts) > 2 and parts[1] != "motion":
        raise InputError(f"--set {key}: measures.{parts[1]} has no sub-keys")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError:
        raise InputError(f"--set {key}: value {raw!r} is not valid YAML") from None
    return key, value


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _apply(measures: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")[1:]
    if len(parts) == 1:
        measures[parts[0]] = value
        if parts[0] == "spectrum_period_range_s":
            measures.pop("period_min_s", None)
            measures.pop("period_max_s", None)
        elif parts[0] in ("period_min_s", "period_max_s"):
            measures.pop("spectrum_period_range_s", None)
        return
    motion = measures.get("motion", "absolute")
    if not isinstance(motion, dict):
        motion = {"default": motion} if motion != "absolute" else {}
    motion[parts[1]] = value
    measures["motion"] = motion


def new_measures_config(study_yaml: str, settings: Sequence[tuple[str, Any]]) -> Any:
    """The study's ``measures:`` section with ``settings`` applied, validated
    (:class:`~railquake_cli.study.config.MeasuresConfig`), and the new study document."""
    from pydantic import ValidationError

    from railquake_cli.study.config import MeasuresConfig

    try:
        data = yaml.safe_load(study_yaml) if study_yaml else {}
    except yaml.YAMLError:
        data = None
    if not isinstance(data, dict):
        raise ResultsError("the results file's study_yaml is not a study mapping")
    measures = dict(data.get("measures") or {})
    for key, value in settings:
        _apply(measures, key, value)
    try:
        config = MeasuresConfig.model_validate(measures)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err.get("loc", ()) if not str(p).startswith("function"))
        raise InputError(
            f"--set: measures{'.' + where if where else ''}: {err.get('msg', 'invalid')}"
        ) from None
    data["measures"] = measures
    return config, data


def remeasure(
    source: Path | str,
    out: Path | str,
    settings: Sequence[tuple[str, Any]],
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> RemeasureSummary:
    """Recompute every limit state's measures of ``source`` under the definition changed by
    ``settings`` ((``measures.KEY``, value) pairs) into the new file ``out``.

    Raises
    ------
    InputError
        ``out`` exists (never overwritten), or a bad setting.
    ResultsError
        ``source`` is not a results file this rq reads, or stores no relative motion while the
        new definition needs it.
    """
    import time

    from railquake_cli.measures.definition import STORED_MEASURES
    from railquake_cli.results.reader import read_results
    from railquake_cli.study.config import measure_definition, measure_options_of
    from railquake_cli.study.identity import measures_identity

    t0 = time.perf_counter()
    source, out = Path(source), Path(out)
    if out.exists():
        raise InputError(f"{out}: exists; rq remeasure never writes over a file (give a new -o)")
    if source.resolve() == out.resolve():
        raise InputError(f"{out}: is the source file; give a new -o")
    res = read_results(source)
    if res.format_version < 3:
        raise ResultsError(
            f"{source}: results format version {res.format_version} stores neither the measures "
            "PD_rel, PV_rel, SI nor the motion relative to the ground; rerun the study with "
            "`rq run --fresh` to remeasure it"
        )
    if tuple(res.measures) != STORED_MEASURES:
        raise ResultsError(
            f"{source}: stores the measures {', '.join(res.measures)}; this rq computes "
            f"{', '.join(STORED_MEASURES)}"
        )
    config, study_doc = new_measures_config(res.study_yaml, settings)
    try:
        options = measure_options_of(config)
        definition = measure_definition(config)
    except ParameterError as exc:
        raise InputError(f"--set: {exc}") from None
    if definition.needs("relative") and not res.has_relative_motion:
        raise ResultsError(f"{source}: stores no motion relative to the ground")
    src_sha = file_sha256(source)
    changed = {k: v for k, v in settings}
    canonical = _new_canonical(res.config_canonical, measures_identity(config), options)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_error(out, exc) from None
    import shutil

    counts: list[tuple[int, int]] = []

    def write(tmp: Path) -> None:
        shutil.copyfile(source, tmp)
        counts.append(_rewrite(tmp, source, res, options, definition, workers, progress))
        _stamp(
            tmp,
            study_doc,
            canonical,
            definition,
            {
                "command": "rq remeasure",
                "source": str(source),
                "source_sha256": src_sha,
                "set": changed,
                "at": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            },
        )

    # written beside it, then linked into place only if the name is still free: a file that
    # appeared meanwhile is never replaced (InputError "exists; rq never writes over it")
    write_atomically(out, write, exclusive=True)
    n_cases, n_real = counts[0]
    return RemeasureSummary(
        source=source,
        out=out,
        source_sha256=src_sha,
        changed=changed,
        definition=definition.describe(),
        cases=n_cases,
        realizations=n_real,
        wall_s=time.perf_counter() - t0,
    )


def _new_canonical(old: str, measures_doc: dict[str, Any], options: Any) -> str:
    from railquake_cli.study.identity import plain_json

    try:
        doc = json.loads(old) if old else {}
    except json.JSONDecodeError:
        doc = {}
    doc["measures"] = measures_doc
    doc["measure_options"] = dataclasses.asdict(options)
    return json.dumps(plain_json(doc), sort_keys=True, separators=(",", ":"), allow_nan=True)


def _case_job(
    path: str,
    idx: tuple[int, int, int],
    period_s: float,
    options: Any,
    definition: Any,
    realizations: bool,
) -> tuple[tuple[int, int, int], Any, Any]:
    """The measures of one case (and of each of its realizations) from the stored motion."""
    from railquake_cli.measures.definition import STORED_MEASURES, limit_state_measures
    from railquake_cli.results.integrity import dataset, layout_sizes, read_dataset
    from railquake_cli.results.reader import open_h5_read
    from railquake_cli.results.schema import REALIZATION_TRACK_COMPONENTS

    i, j, k = idx
    with open_h5_read(Path(path)) as f:
        sizes = layout_sizes(f)  # once: every read below is checked against its rule

        def get(name: str, sel: tuple[Any, ...]) -> Any:  # damaged or missing: one line, exit 2
            return read_dataset(path, dataset(path, f, f"cases/{name}", sizes), sel, sizes)

        n = int(get("track_npts", (i, j, k)))
        dt = float(get("track_dt_s", (i, j, k)))
        motion = [
            np.asarray(get(name, (i, j, k, slice(0, n))), dtype=np.float64)
            for name in REALIZATION_TRACK_COMPONENTS  # the six histories, in that order
        ]
        rt = (
            np.asarray(
                get("realization_track", (i, j, k, slice(None), slice(None), slice(0, n))),
                dtype=np.float64,
            )
            if realizations
            else None
        )

    def measure(m: list[Any]) -> Any:
        values = limit_state_measures(
            (m[0], m[1], m[2]), (m[3], m[4], m[5]), dt, period_s, options, definition
        )
        return np.array([values[name] for name in STORED_MEASURES])

    row = measure(motion)
    rows = None
    if rt is not None:
        rows = np.full((rt.shape[0], len(STORED_MEASURES)), np.nan)
        for r in range(rt.shape[0]):
            if np.all(np.isfinite(rt[r, 0])) and n:
                rows[r] = measure(list(rt[r]))
    return idx, row, rows


def _rewrite(
    path: Path,
    source: Path,
    res: Any,
    options: Any,
    definition: Any,
    workers: int,
    progress: Callable[[int, int], None] | None,
) -> tuple[int, int]:
    import h5py
    from joblib import Parallel, delayed

    from railquake_cli.results.schema import CASE_CENSORED, CASE_DONE

    with h5py.File(path, "r", locking=False) as f:
        npts = f["cases"]["track_npts"][...]
        has_rt = "realization_track" in f["cases"]
    which = np.isin(res.state, (CASE_DONE, CASE_CENSORED)) & (npts > 0)
    todo = [tuple(int(x) for x in idx) for idx in zip(*np.nonzero(which), strict=True)]
    periods = np.asarray(res.periods_s, dtype=np.float64)
    # the workers read the source (never written), not the copy this process rewrites: a
    # second process cannot open a file another holds open for writing
    jobs = (
        delayed(_case_job)(str(source), idx, float(periods[idx[2]]), options, definition, has_rt)
        for idx in todo
    )
    results = Parallel(n_jobs=max(1, workers), return_as="generator")(jobs)
    n_real = 0
    with h5py.File(path, "r+", locking=False) as f:
        cases = f["cases"]
        measures = cases["measures"][...]
        rmeas = cases["realization_measures"][...] if "realization_measures" in cases else None
        for done, (idx, row, rows) in enumerate(results, start=1):
            measures[idx] = row
            if rows is not None and rmeas is not None:
                rmeas[idx] = rows
                n_real += int(np.isfinite(rows[:, 0]).sum())
            if progress is not None:
                progress(done, len(todo))
        cases["measures"][...] = measures
        if rmeas is not None:
            cases["realization_measures"][...] = rmeas
    return len(todo), n_real


def _stamp(
    path: Path, study_doc: dict[str, Any], canonical: str, definition: Any, derived: dict[str, Any]
) -> None:
    import h5py

    text = (
        f"# rq remeasure of {derived['source']}: "
        + ", ".join(f"{k}={json.dumps(v)}" for k, v in derived["set"].items())
        + "\n"
        + yaml.safe_dump(study_doc, sort_keys=False, allow_unicode=True)
    )
    with h5py.File(path, "r+", locking=False) as f:
        f.attrs["study_yaml"] = text
        f.attrs["config_canonical"] = canonical
        f.attrs["config_sha256"] = hashlib.sha256(canonical.encode("utf-8")).hexdigest()
        f.attrs["measure_definition"] = json.dumps(definition.as_dict(), sort_keys=True)
        f.attrs["derived_from"] = json.dumps(derived, sort_keys=True, default=str)
