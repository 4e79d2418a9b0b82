"""Reading a results file: :class:`StudyResults` and :func:`read_results`, the one reader.

Opens crashed and live files too (HDF5 SWMR-read mode), refuses truncated ones at once
(:func:`check_not_truncated`) and names the file in every error (docs/results-format.md).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import ResultsError
from railquake_cli.results.integrity import (
    check_digests,
    check_layout,
    check_states,
    check_values_of,
    dataset,
    h5_message,
    layout_sizes,
    read_dataset,
)
from railquake_cli.results.schema import (
    CASE_PENDING,
    FORMAT_NAME,
    FORMAT_VERSION,
    REALIZATION_TRACK_COMPONENTS,
    RECORD_FIELDS,
    RECORD_SHA256,
    REQUIRED_RECORD_FIELDS,
    SESSION_DTYPE,
    TRACK_DATASETS,
    TRACK_REL_DATASETS,
    Session,
    decode_text,
)

READABLE_VERSIONS = (2, FORMAT_VERSION)
"""Format versions this rq reads (version 2: no relative track motion, the 15 measures)."""


@dataclass(frozen=True)
class StudyResults:
    """Everything a results file holds except the per-case histories and accelerations, which
    :meth:`history` and :meth:`track_accel` read on demand.

    Arrays over cases have shape (n_records, n_speeds, n_periods); ``measure_values`` has a fourth
    axis over ``measures``. Values of cases that are not done are NaN (censored cases hold the
    bound and its measures).
    """

    path: Path
    name: str
    records: list[Any]  # list[railquake_cli.records.RecordMeta]
    record_pga_g: NDArray[np.float64]
    speeds_kmh: NDArray[np.float64]
    periods_s: NDArray[np.float64]
    measures: tuple[str, ...]
    units: dict[str, str]
    state: NDArray[np.int8]
    limit_pga_g: NDArray[np.float64]
    max_qp_at_limit: NDArray[np.float64]
    measure_values: NDArray[np.float64]
    n_evaluations: NDArray[np.int16]
    wall_s: NDArray[np.float64]
    messages: dict[tuple[int, int, int], str]
    config_sha256: str
    config_canonical: str
    rq_version: str
    study_yaml: str
    status: str
    created_at: str
    sessions: tuple[Session, ...]
    format_version: int
    realizations: int = 1
    """Irregularity / entry-phase realizations per case (K); the arrays below exist when K > 1."""
    realization_limit_pga_g: NDArray[np.float64] | None = None
    """(n_rec, n_v, n_T, K) every realization's limit [g]."""
    realization_state: NDArray[np.int8] | None = None
    realization_measures: NDArray[np.float64] | None = None
    """(n_rec, n_v, n_T, K, n_meas) every realization's limit-state measures."""
    realization_chosen: NDArray[np.int8] | None = None
    """The realization whose limit state the case's fields hold (-1: not finished)."""
    limit_mode: NDArray[np.str_] | None = None
    """How the criterion fired just above each case's limit ("" where unknown)."""
    limit_mode_time_s: NDArray[np.float64] | None = None
    """The record time of that first exceedance [s] (NaN where unknown; None: not stored)."""
    measure_definition_doc: dict[str, Any] | None = None
    """The measures' definition as stored (None: a file from before definitions were stored:
    absolute motion, no processing)."""
    train_preset_doc: dict[str, Any] | None = None
    """The train's provenance as ``rq run`` stored it (None: a file from before presets)."""
    provenance: dict[str, Any] | None = None
    """Where a derived file came from (``rq remeasure``: source file, its checksum, the keys
    changed); None for a file ``rq run`` wrote."""
    ground_spatial_doc: dict[str, Any] | None = None
    """The spatially varying input (``ground.spatial``) as stored; None: uniform."""
    ground_vertical: str = "none"
    """The ground-motion input's vertical component: ``none`` (the transverse component alone)
    or ``record`` (each record with the vertical of its recording; ``ground.vertical``)."""
    record_sha256: tuple[str, ...] | None = None
    """Each record's content hash (``Record.content_sha256``) as the run that created the file
    stored it; None for a file written before hashes were stored."""
    sizes: Mapping[str, int] = dataclasses.field(default_factory=dict)
    """The file's sizes its datasets' rules name (``schema.LAYOUT_SIZES``: record, speed,
    period, measure, realization), as read; the on-demand reads below check against them."""

    @property
    def measure_definition(self) -> Any:
        """The :class:`~railquake_cli.measures.definition.MeasureDefinition` of the stored
        measures."""
        from railquake_cli.measures.definition import MeasureDefinition

        if self.measure_definition_doc is None:
            return MeasureDefinition()
        return MeasureDefinition.from_dict(self.measure_definition_doc)

    @property
    def train_preset(self) -> dict[str, Any]:
        """``{"preset": P, "overrides": {...}, ...}``: the train preset and the fields the study
        overrode; for a file from before presets existed, the packaged preset its canonical model
        parameters differ least from, marked ``"inferred"``. Computed on each access: read it
        once."""
        import json

        from railquake_cli.model.presets import provenance_of_canonical

        if self.train_preset_doc is not None:
            return dict(self.train_preset_doc)
        try:
            model = json.loads(self.config_canonical).get("model", {})
        except ValueError:
            model = {}
        return provenance_of_canonical(model)

    @property
    def ground_input(self) -> str:
        """The ground-motion input the limits were derived under, in words."""
        text = (
            "transverse + vertical component (each record's own)"
            if self.ground_vertical == "record"
            else "transverse component only"
        )
        sp = self.ground_spatial_doc
        if sp and sp.get("support_records"):
            text += f"; spatially varying: given per-support records ({sp['support_records']})"
        elif sp:
            v = sp.get("apparent_velocity_mps")
            parts = [
                f"wave passage at {v:g} m/s {str(sp.get('wave_direction', '')).replace('_', ' ')}"
                if v
                else "no wave passage",
            ]
            if sp.get("coherency", "none") != "none":
                parts.append(f"{sp['coherency']} coherency (seed {sp.get('seed', 0)})")
            text += "; spatially varying: " + ", ".join(parts)
        else:
            text += ", uniform along the bridge"
        return text

    @property
    def has_relative_motion(self) -> bool:
        """Whether the file stores the track motion relative to the ground (format 3 on)."""
        return self.format_version >= 3

    @property
    def record_ids(self) -> list[str]:
        return [r.id for r in self.records]

    @property
    def shape(self) -> tuple[int, int, int]:
        return (len(self.records), len(self.speeds_kmh), len(self.periods_s))

    @property
    def cases_total(self) -> int:
        return int(self.state.size)

    def count(self, state: int) -> int:
        """Number of cases in ``state``."""
        return int(np.count_nonzero(self.state == state))

    def case_index(self, record_id: str, speed_kmh: float, period_s: float) -> tuple[int, int, int]:
        """(i, j, k) of a case; raises ResultsError naming what is not in the study."""
        ids = self.record_ids
        if record_id not in ids:
            raise ResultsError(
                f"{self.path}: record {record_id!r} is not in the study; expected one of "
                f"{', '.join(ids[:8])}{' ...' if len(ids) > 8 else ''}"
            )
        j = _axis_index(self.speeds_kmh, speed_kmh)
        if j is None:
            raise ResultsError(
                f"{self.path}: speed {speed_kmh} km/h is not in the study; expected one of "
                f"{', '.join(f'{v:g}' for v in self.speeds_kmh)}"
            )
        k = _axis_index(self.periods_s, period_s)
        if k is None:
            raise ResultsError(
                f"{self.path}: period {period_s} s is not in the study; expected one of "
                f"{', '.join(f'{v:g}' for v in self.periods_s)}"
            )
        return ids.index(record_id), j, k

    def track_motion(
        self, i: int, j: int, k: int, motion: str = "absolute"
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]:
        """The limit-state track-surface lateral motion of case (i, j, k): ``absolute`` or
        ``relative`` to the ground.

        Returns
        -------
        (accel_mps2, velocity_mps, displacement_m, dt_s)
            The whole record plus its tail (empty for cases without a limit state) and the
            time step [s]; the values are the stored float32 ones.
        """
        names = TRACK_DATASETS if motion == "absolute" else TRACK_REL_DATASETS
        if motion not in ("absolute", "relative"):
            raise ValueError(f"motion {motion!r}: expected absolute or relative")
        if motion == "relative" and not self.has_relative_motion:
            raise ResultsError(
                f"{self.path}: results format version {self.format_version} stores no track "
                "motion relative to the ground (version 3 on does): rerun the study with "
                "`rq run --fresh`"
            )
        with open_read(self.path) as f:
            n, dt = self._track_length(f, i, j, k)
            out = [
                np.asarray(self._read(f, f"cases/{name}", (i, j, k, slice(0, n)))) for name in names
            ]
        out = [np.asarray(a, dtype=np.float64) for a in out]
        return out[0], out[1], out[2], dt

    def _read(self, f: Any, name: str, sel: Any) -> Any:
        """``name[sel]`` of the open file ``f``, by its rule (:func:`read_dataset`)."""
        return read_dataset(self.path, dataset(self.path, f, name, self.sizes), sel, self.sizes)

    def _track_length(self, f: Any, i: int, j: int, k: int) -> tuple[int, float]:
        """(valid samples, time step [s]) of case (i, j, k)'s track records."""
        n = int(self._read(f, "cases/track_npts", (i, j, k)))
        return n, float(self._read(f, "cases/track_dt_s", (i, j, k)))

    def realization_track(self, i: int, j: int, k: int) -> tuple[NDArray[np.float64], float]:
        """(K, 6, n) every realization's track motion of case (i, j, k) (absolute a, v, d, then
        relative a, v, d: ``REALIZATION_TRACK_COMPONENTS``) and its time step [s]; ResultsError
        when the file keeps only the chosen realization's (K = 1, or an older file)."""
        with open_read(self.path) as f:
            cases = f["cases"]
            if "realization_track" not in cases:
                raise ResultsError(
                    f"{self.path}: the file keeps no per-realization track motion (K = "
                    f"{self.realizations}{', or written before it was kept' if self.realizations > 1 else ''})"
                )
            ds = cases["realization_track"]
            names = [decode_text(c) for c in ds.attrs["components"]]
            if tuple(names) != REALIZATION_TRACK_COMPONENTS:
                raise ResultsError(f"{self.path}: cases/realization_track components {names}")
            n, dt = self._track_length(f, i, j, k)
            block = self._read(
                f, "cases/realization_track", (i, j, k, slice(None), slice(None), slice(0, n))
            )
            return np.asarray(block, dtype=np.float64), dt

    def track_accel(self, i: int, j: int, k: int) -> tuple[NDArray[np.float64], float]:
        """The limit-state track-surface lateral absolute acceleration of case (i, j, k).

        Returns
        -------
        (accel_mps2, dt_s)
            Acceleration [m/s²] (empty for cases without a limit state) and its time step [s].
        """
        with open_read(self.path) as f:
            n, dt = self._track_length(f, i, j, k)
            accel = np.asarray(
                self._read(f, "cases/track_accel_mps2", (i, j, k, slice(0, n))), dtype=np.float64
            )
        return accel, dt

    def history(self, i: int, j: int, k: int) -> NDArray[np.float64]:
        """The search history of case (i, j, k): (n, 3) amplitude [g], max Q/P, unsafe (0/1)."""
        with open_read(self.path) as f:
            n = int(self._read(f, "cases/n_evaluations", (i, j, k)))
            block = self._read(f, "cases/history", (i, j, k, slice(0, n)))
            return np.asarray(block, dtype=np.float64)

    def to_xarray(self) -> Any:
        """The results as a labelled ``xarray.Dataset`` (record × speed × period × measure);
        layout in docs/results-format.md ("Export")."""
        from railquake_cli.results.export import to_dataset

        return to_dataset(self)


def _axis_index(axis: NDArray[np.float64], value: float) -> int | None:
    hits = np.flatnonzero(np.isclose(axis, value, rtol=1e-9, atol=1e-9))
    return int(hits[0]) if hits.size else None


_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def _stored_eof(path: Path) -> tuple[int, int] | None:
    """(base address + end-of-file address stored in the HDF5 superblock, file size), read from
    the superblock bytes without HDF5; None when the file has no superblock this parser knows
    (HDF5 itself then decides). A file shorter than its stored end of file is truncated."""
    size = path.stat().st_size
    with open(path, "rb") as fh:
        offset = 0
        while offset + 8 <= size and offset <= 1 << 20:  # signature at 0, 512, 1024, 2048, ...
            fh.seek(offset)
            head = fh.read(96)
            if head[:8] == _HDF5_SIGNATURE:
                break
            offset = 512 if offset == 0 else offset * 2
        else:
            return None
    version = head[8] if len(head) > 8 else -1
    try:
        if version in (2, 3):
            n_off = head[9]
            pos = 12
        elif version in (0, 1):
            n_off = head[13]
            pos = 24 + (4 if version == 1 else 0)
        else:
            return None
        if n_off not in (2, 4, 8):
            return None
        fields = [
            int.from_bytes(head[pos + n * n_off : pos + (n + 1) * n_off], "little")
            for n in range(3)
        ]
    except IndexError:
        return None
    base, eof = fields[0], fields[2]
    if len(head) < pos + 3 * n_off:
        return (1 << 62, size)  # the superblock itself is cut
    return base + eof, size


def check_not_truncated(path: Path | str) -> None:
    """ResultsError naming the file when it is shorter than its HDF5 superblock says (a copy
    cut short, a full disk): HDF5's SWMR-read open would otherwise wait for the missing bytes
    for ever. A file an ``rq run`` is writing now may be caught between two flushes: it is
    looked at again for a moment before being called truncated."""
    import time

    from railquake_cli.results.lock import is_locked

    path = Path(path)
    deadline = time.monotonic() + 2.0
    while True:
        found = _stored_eof(path)
        if found is None or found[1] >= found[0]:
            return
        if not is_locked(path) or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    stored, size = found
    what = (
        "its HDF5 superblock is cut"
        if stored >= 1 << 62
        else f"{size} bytes, the HDF5 superblock says {stored}"
    )
    raise ResultsError(
        f"{path}: truncated results file ({what}); it was cut short (an incomplete copy or "
        "a full disk): copy it again, or rerun the study with `rq run --fresh`"
    )


def open_h5_read(path: Path | str) -> Any:
    """The one safe way to open a results file (or any HDF5 file rq reads) for reading.

    Checks the file's length against its superblock first (a truncated file is refused at
    once, it would hang HDF5's SWMR reader), then opens it in plain read mode, which verifies
    the metadata without SWMR's retries; only a file whose "open for writing" flag is set (a
    run is writing it, or was killed) is opened in SWMR-read mode. HDF5's own file locking is
    off (``rq run`` has its lock file; a reader's HDF5 lock would make the writer's reopen
    fail). Raises ResultsError naming the file.
    """
    import h5py

    path = Path(path)
    if not path.exists():
        raise ResultsError(f"{path}: no such results file")
    if path.is_dir():
        raise ResultsError(f"{path}: is a directory, expected a results file written by `rq run`")
    try:
        check_not_truncated(path)
    except OSError as exc:
        raise ResultsError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    try:
        return h5py.File(path, "r", libver="latest", locking=False)
    except OSError as exc:
        first = h5_message(exc)
        if "already open for write" not in first and "file is already open" not in first:
            raise ResultsError(
                f"{path}: not a readable HDF5 file ({first}); "
                "expected a results file written by `rq run`"
            ) from None
    try:
        return h5py.File(path, "r", libver="latest", swmr=True, locking=False)
    except OSError as exc:
        raise ResultsError(
            f"{path}: not a readable HDF5 file ({h5_message(exc)}); "
            "expected a results file written by `rq run`"
        ) from None


def is_results_file(path: Path | str) -> bool:
    """Whether ``path`` may be a railquake results file: HDF5 whose ``format`` attribute is
    ``railquake-results``, or an HDF5 file too damaged to tell (truncated, unreadable); never
    raises. Output guards use it: no command overwrites a results file, even with --force."""
    import h5py

    path = Path(path)
    try:
        if not path.is_file():
            return False
        found = _stored_eof(path)
    except OSError:
        return False
    if found is None:
        return False
    if found[1] < found[0]:
        return True  # an HDF5 file cut short: cannot tell, keep it
    for swmr in (False, True):
        try:
            with h5py.File(path, "r", libver="latest", swmr=swmr, locking=False) as f:
                return decode_text(f.attrs.get("format", "")) == FORMAT_NAME
        except Exception:
            continue
    return True


class open_read:
    """Context manager: open a results file for reading (:func:`open_h5_read`: crashed and
    live files open too, truncated ones are refused at once)."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self.file: Any = None

    def __enter__(self) -> Any:
        self.file = open_h5_read(self.path)
        return self.file

    def __exit__(self, *exc: object) -> None:
        if self.file is not None:
            self.file.close()


def read_results(path: Path | str, check_values: bool = True) -> StudyResults:
    """Read a results file written by ``rq run`` (complete, partial or interrupted).

    Every array read is checked (fletcher32 checksums, the digests of ``axes/`` and
    ``records/``), and with ``check_values`` (the default) the stored values are too
    (:func:`value_problems`: no ±inf, no negative measure or limit, no NaN where a finished case
    has a number): a file holding such values is refused rather than averaged. ``rq verify``
    reads with ``check_values=False`` and reports every problem instead.

    Raises
    ------
    ResultsError
        Naming the file, when it is missing, not HDF5, not a railquake results file, of an
        unknown format version, damaged (naming the array) or corrupt.
    """
    path = Path(path)
    with open_read(path) as f:
        try:
            res = _read(path, f)
        except ResultsError:
            raise
        except (KeyError, OSError, ValueError, TypeError, IndexError, RuntimeError) as exc:
            # RuntimeError: HDF5 reporting a damaged structure (e.g. a bad heap signature)
            raise ResultsError(
                f"{path}: corrupt or incomplete railquake results file ({type(exc).__name__}: "
                f"{str(exc).splitlines()[0] if str(exc) else ''})"
            ) from None
    if check_values:
        check_values_of(res)
    return res


def _read(path: Path, f: Any) -> StudyResults:
    from railquake_cli.records import RecordMeta

    fmt = decode_text(f.attrs.get("format", ""))
    if fmt != FORMAT_NAME:
        raise ResultsError(
            f"{path}: not a railquake results file (attribute format = {fmt!r}, expected "
            f"{FORMAT_NAME!r}); write one with `rq run STUDY.yaml`"
        )
    version = int(f.attrs["format_version"])
    if version not in READABLE_VERSIONS:
        hint = (
            " (version 1 stored the criterion window's track acceleration integrated from rest, "
            "whose PV, PD and long-period measures are wrong: rerun the study with "
            "`rq run STUDY.yaml --fresh` to get whole-record track records)"
            if version == 1
            else " (written by a newer rq: upgrade rq to read it)"
            if version > FORMAT_VERSION
            else ""
        )
        raise ResultsError(
            f"{path}: results format version {version}, this rq reads versions "
            f"{', '.join(str(v) for v in READABLE_VERSIONS)}{hint}"
        )
    check_digests(path, f)
    sizes = layout_sizes(f)

    def get(name: str) -> Any:  # a dataset the file must have, checked by its rule and read
        return read_dataset(path, dataset(path, f, name, sizes), (), sizes)

    def maybe(name: str, dtype: Any = None) -> Any:  # one only some files have
        ds = dataset(path, f, name, sizes, required=False)
        if ds is None:
            return None
        values = read_dataset(path, ds, (), sizes)
        return values if dtype is None else np.asarray(values, dtype=dtype)

    measures = tuple(decode_text(m) for m in get("axes/measure"))
    units_list = [decode_text(u) for u in f["axes"]["measure"].attrs["units"]]
    units = dict(zip(measures, units_list, strict=True))
    speeds = np.asarray(get("axes/speed_kmh"), dtype=np.float64)
    periods = np.asarray(get("axes/period_s"), dtype=np.float64)

    meta_fields = {fl.name for fl in dataclasses.fields(RecordMeta)}
    columns: dict[str, list[Any]] = {}
    for name, kind in RECORD_FIELDS:
        raw = get(f"records/{name}") if name in REQUIRED_RECORD_FIELDS else maybe(f"records/{name}")
        if raw is None:
            continue
        if kind is str:
            values: list[Any] = [decode_text(v) for v in raw]
            if name not in REQUIRED_RECORD_FIELDS:
                values = [v if v != "" else None for v in values]
        elif kind is int:
            values = [int(v) for v in raw]
            if name not in REQUIRED_RECORD_FIELDS:
                values = [v if v >= 0 else None for v in values]
        else:
            values = [float(v) for v in raw]
            if name not in REQUIRED_RECORD_FIELDS:
                values = [v if np.isfinite(v) else None for v in values]
        columns[name] = values
    n_rec = len(columns["id"])
    records = [
        RecordMeta(**{name: columns[name][i] for name in columns if name in meta_fields})
        for i in range(n_rec)
    ]
    pga = np.asarray(get("records/pga_g"), dtype=np.float64)

    state = np.asarray(get("cases/state"), dtype=np.int8)
    raw_msgs = get("cases/message")
    messages: dict[tuple[int, int, int], str] = {}
    for idx in zip(*np.nonzero(raw_msgs != b""), strict=True):
        key = (int(idx[0]), int(idx[1]), int(idx[2]))
        messages[key] = decode_text(raw_msgs[key])

    session_list = []
    for row in get("provenance/sessions"):
        fields_: dict[str, Any] = {
            name: int(row[name]) if name == "workers" else decode_text(row[name])
            for name in SESSION_DTYPE.names or ()
        }
        session_list.append(Session(**fields_))
    sessions = tuple(session_list)
    check_states(path, state)
    status = decode_text(f.attrs.get("status", b"partial")).strip()
    if np.any(state == CASE_PENDING):
        status = "partial"
    return StudyResults(
        path=path,
        name=decode_text(f.attrs["name"]),
        records=records,
        record_pga_g=pga,
        speeds_kmh=speeds,
        periods_s=periods,
        measures=measures,
        units=units,
        state=state,
        limit_pga_g=np.asarray(get("cases/limit_pga_g"), dtype=np.float64),
        max_qp_at_limit=np.asarray(get("cases/max_qp_at_limit"), dtype=np.float64),
        measure_values=np.asarray(get("cases/measures"), dtype=np.float64),
        n_evaluations=np.asarray(get("cases/n_evaluations"), dtype=np.int16),
        wall_s=np.asarray(get("cases/wall_s"), dtype=np.float64),
        messages=messages,
        config_sha256=decode_text(f.attrs["config_sha256"]),
        config_canonical=decode_text(f.attrs.get("config_canonical", "")),
        rq_version=decode_text(f.attrs["rq_version"]),
        study_yaml=decode_text(f.attrs.get("study_yaml", "")),
        status=status,
        created_at=decode_text(f.attrs.get("created_at", "")),
        sessions=sessions,
        format_version=version,
        realizations=int(f.attrs.get("realizations", 1)),
        limit_mode=_limit_modes(maybe("cases/limit_mode")),
        limit_mode_time_s=maybe("cases/limit_mode_time_s", np.float64),
        realization_limit_pga_g=maybe("cases/realization_limit_pga_g", np.float64),
        realization_state=maybe("cases/realization_state", np.int8),
        realization_measures=maybe("cases/realization_measures", np.float64),
        realization_chosen=maybe("cases/realization_chosen", np.int8),
        sizes=sizes,
        measure_definition_doc=_json_attr(f, "measure_definition"),
        provenance=_json_attr(f, "derived_from"),
        train_preset_doc=_json_attr(f, "train_preset"),
        record_sha256=_texts(maybe(f"records/{RECORD_SHA256}")),
        ground_vertical=decode_text(f.attrs.get("ground_vertical", "none")) or "none",
        ground_spatial_doc=_json_attr(f, "ground_spatial"),
    )


def _limit_modes(raw: Any) -> NDArray[np.str_] | None:
    if raw is None:
        return None
    return np.vectorize(lambda b: decode_text(b).strip("\x00"), otypes=[str])(raw)  # type: ignore[no-any-return]


def _texts(raw: Any) -> tuple[str, ...] | None:
    return None if raw is None else tuple(decode_text(v) for v in raw)


def _json_attr(f: Any, key: str) -> dict[str, Any] | None:
    import json

    if key not in f.attrs:
        return None
    try:
        doc = json.loads(decode_text(f.attrs[key]))
    except json.JSONDecodeError:
        return None
    return doc if isinstance(doc, dict) else None


def read_header(path: Path | str) -> dict[str, Any]:
    """The identifying attributes of a results file (format, name, config hash, canonical config)
    without reading the case arrays; ResultsError if it is not a railquake results file."""
    path = Path(path)
    with open_read(path) as f:
        fmt = decode_text(f.attrs.get("format", ""))
        if fmt != FORMAT_NAME:
            raise ResultsError(
                f"{path}: not a railquake results file (attribute format = {fmt!r}, expected "
                f"{FORMAT_NAME!r})"
            )
        raw = f.attrs.get("format_version", -1)
        try:
            version = int(raw)
        except (TypeError, ValueError):
            raise ResultsError(
                f"{path}: its format_version attribute is {decode_text(raw)!r}, not a version "
                "number: the file is damaged; rerun the study with `rq run --fresh`"
            ) from None
        return {
            "name": decode_text(f.attrs.get("name", "")),
            "config_sha256": decode_text(f.attrs.get("config_sha256", "")),
            "config_canonical": decode_text(f.attrs.get("config_canonical", "")),
            "format_version": version,
            "rq_version": decode_text(f.attrs.get("rq_version", "")),
            "record_sha256": (
                [decode_text(v) for v in read_dataset(path, f["records"][RECORD_SHA256])]
                if "records" in f and RECORD_SHA256 in f["records"]
                else None
            ),
        }


def check_writable(path: Path | str, header: dict[str, Any]) -> None:
    """ResultsError unless this rq may continue writing the file of ``header``
    (:func:`read_header`): its format version must be the one this rq writes (a newer rq's file
    is never written into: it would mix two layouts), and every dataset must follow its rule
    (:func:`check_layout`: a file without its session table, or with a state array of floats,
    is refused before anything is loaded or written)."""
    version = header["format_version"]
    if version == FORMAT_VERSION:
        check_layout(path)
        return
    if version > FORMAT_VERSION:
        by = f"rq {header.get('rq_version') or 'unknown'}"
        hint = f"written by {by}, a newer rq: upgrade rq to continue it"
    else:
        hint = (
            "an older rq's file: start over with `rq run --fresh` (the old file is kept as a "
            "backup)"
        )
    raise ResultsError(
        f"{path}: results format version {version}, this rq writes version {FORMAT_VERSION} "
        f"({hint})"
    )
