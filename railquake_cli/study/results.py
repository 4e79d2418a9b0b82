"""The study results file (HDF5): the one writer and the one reader.

The layout is documented in ``docs/results-format.md`` (the contract between ``rq run`` and
``rq status/rank/limits/check/plot/track``). In short: every array over cases is created up front
with shape (record, speed, period[, ...]) and dimension scales; a case is written in place, its
``state`` last, and the file is flushed after every case in HDF5 SWMR mode (single writer,
multiple readers). SWMR orders the metadata writes so that the file on disk is consistent after
every flush; a ``kill -9`` at any moment leaves a file whose finished cases read back. Such a file
carries HDF5's "open for writing" flag, which plain ``h5py.File(path)`` refuses; the reader here
opens in SWMR-read mode, which accepts it, and :meth:`ResultsWriter.resume` rebuilds a clean copy
(written beside it and renamed over it atomically) before continuing.

Only this module touches results HDF5 files (DESIGN.md §5).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import os
import platform
import socket
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import ResultsError

FORMAT_NAME = "railquake-results"
FORMAT_VERSION = 2

# Case states (docs/results-format.md) are defined once, in the reduce layer that reads them.
from railquake_cli.reduce.cov import (  # noqa: E402
    CASE_CENSORED,
    CASE_DONE,
    CASE_FAILED,
    CASE_PENDING,
    CASE_UNSAFE_AT_ZERO,
)

STATE_NAMES = {
    CASE_PENDING: "pending",
    CASE_DONE: "done",
    CASE_CENSORED: "censored",
    CASE_FAILED: "failed",
    CASE_UNSAFE_AT_ZERO: "unsafe-at-zero",
}

HISTORY_COLUMNS = ("pga_g", "max_qp", "unsafe")
MESSAGE_BYTES = 512
_TRACK_CHUNK = 4096
_TRACK_DATASETS = ("track_accel_mps2", "track_velocity_mps", "track_displacement_m")

# RecordMeta fields stored under /records (docs/architecture.md); missing values are stored as
# "" (strings), -1 (integers) or NaN (floats).
RECORD_FIELDS: tuple[tuple[str, type], ...] = (
    ("id", str),
    ("source", str),
    ("dt_s", float),
    ("npts", int),
    ("rsn", int),
    ("event", str),
    ("year", int),
    ("magnitude", float),
    ("distance_epicentral_km", float),
    ("distance_rupture_km", float),
    ("distance_jb_km", float),
    ("vs30_mps", float),
    ("fault_type", str),
    ("station", str),
    ("component", str),
    ("title", str),
    ("path", str),
)
_REQUIRED_RECORD_FIELDS = ("id", "source", "dt_s", "npts")


@dataclass(frozen=True)
class CaseResult:
    """The outcome of one case's limit search (record i, speed j, period k).

    Attributes
    ----------
    state
        One of ``CASE_DONE``, ``CASE_CENSORED``, ``CASE_FAILED``, ``CASE_UNSAFE_AT_ZERO``.
    limit_pga_g
        Largest record PGA found safe [g] (the upper bound when censored; NaN otherwise).
    max_qp_at_limit
        Max derailment coefficient Q/P of the run at ``limit_pga_g`` [-].
    measures
        The 15 measures of the limit-state track-surface acceleration (units of MEASURE_UNITS).
    track_accel_mps2
        Limit-state track-surface lateral absolute acceleration [m/s²] (empty when none): the
        whole record from its first sample, plus the free-vibration tail.
    track_velocity_mps, track_displacement_m
        Its absolute velocity [m/s] and displacement [m] (ground + bridge relative), same
        samples.
    track_dt_s
        Its sample interval [s] (NaN when none).
    history
        (n, 3) array of evaluations in order: amplitude [g], max Q/P [-], unsafe (1.0/0.0).
    n_evaluations
        Number of model runs of the search.
    wall_s
        Wall time of the case [s] (preparation + runs + measures).
    message
        Failure message (failed cases), a note otherwise (may be empty).
    """

    state: int
    limit_pga_g: float = float("nan")
    max_qp_at_limit: float = float("nan")
    measures: Mapping[str, float] = field(default_factory=dict)
    track_accel_mps2: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    track_dt_s: float = float("nan")
    history: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    track_velocity_mps: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    track_displacement_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    # realizations (K > 1 only; empty otherwise): every realization's limit, state, evaluation
    # count and measures (in realization_measure_names order), and the one whose limit state
    # this case's fields hold
    realization_limit_pga_g: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    realization_state: NDArray[np.int8] = field(default_factory=lambda: np.zeros(0, np.int8))
    realization_n_evaluations: NDArray[np.int16] = field(
        default_factory=lambda: np.zeros(0, np.int16)
    )
    realization_measures: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    realization_measure_names: tuple[str, ...] = ()
    realization_chosen: int = 0
    # how the criterion fired just above the limit (the smallest unsafe run): "wheel_lift",
    # "flange_climb", "lateral_force", "unloading" or "wheelset_force"; the wheel; record time [s]
    limit_mode: str = ""
    limit_mode_wheel: str = ""
    limit_mode_time_s: float = float("nan")
    n_evaluations: int = 0
    wall_s: float = 0.0
    message: str = ""


@dataclass(frozen=True)
class Session:
    """One ``rq run`` invocation that wrote to the file (provenance)."""

    started_at: str
    ended_at: str
    status: str
    command_line: str
    host: str
    rq_version: str
    python_version: str
    numpy_version: str
    numba_version: str
    h5py_version: str
    hdf5_version: str
    workers: int
    backend: str


_SESSION_DTYPE = np.dtype(
    [
        ("started_at", "S32"),
        ("ended_at", "S32"),
        ("status", "S16"),
        ("command_line", "S1024"),
        ("host", "S128"),
        ("rq_version", "S32"),
        ("python_version", "S32"),
        ("numpy_version", "S32"),
        ("numba_version", "S32"),
        ("h5py_version", "S32"),
        ("hdf5_version", "S32"),
        ("workers", "i2"),
        ("backend", "S16"),
    ]
)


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
        self, i: int, j: int, k: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]:
        """The limit-state track-surface lateral absolute motion of case (i, j, k).

        Returns
        -------
        (accel_mps2, velocity_mps, displacement_m, dt_s)
            The whole record plus its tail (empty for cases without a limit state) and the
            time step [s]; the values are the stored float32 ones.
        """
        with _open_read(self.path) as f:
            cases = f["cases"]
            n = int(cases["track_npts"][i, j, k])
            dt = float(cases["track_dt_s"][i, j, k])
            out = [
                np.asarray(cases[name][i, j, k, :n], dtype=np.float64) for name in _TRACK_DATASETS
            ]
        return out[0], out[1], out[2], dt

    def track_accel(self, i: int, j: int, k: int) -> tuple[NDArray[np.float64], float]:
        """The limit-state track-surface lateral absolute acceleration of case (i, j, k).

        Returns
        -------
        (accel_mps2, dt_s)
            Acceleration [m/s²] (empty for cases without a limit state) and its time step [s].
        """
        with _open_read(self.path) as f:
            cases = f["cases"]
            n = int(cases["track_npts"][i, j, k])
            dt = float(cases["track_dt_s"][i, j, k])
            accel = np.asarray(cases["track_accel_mps2"][i, j, k, :n], dtype=np.float64)
        return accel, dt

    def history(self, i: int, j: int, k: int) -> NDArray[np.float64]:
        """The search history of case (i, j, k): (n, 3) amplitude [g], max Q/P, unsafe (0/1)."""
        with _open_read(self.path) as f:
            n = int(f["cases"]["n_evaluations"][i, j, k])
            return np.asarray(f["cases"]["history"][i, j, k, :n, :], dtype=np.float64)

    def to_xarray(self) -> Any:
        """The results as a labelled ``xarray.Dataset`` (record × speed × period × measure);
        layout in docs/results-format.md ("Export")."""
        from railquake_cli.reduce.export import to_dataset

        return to_dataset(self)


def _axis_index(axis: NDArray[np.float64], value: float) -> int | None:
    hits = np.flatnonzero(np.isclose(axis, value, rtol=1e-9, atol=1e-9))
    return int(hits[0]) if hits.size else None


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _versions() -> dict[str, str]:
    import h5py

    from railquake_cli import __version__

    try:
        import numba

        numba_version = numba.__version__
    except ImportError:  # pragma: no cover - numba is a dependency
        numba_version = ""
    return {
        "rq_version": __version__,
        "python_version": platform.python_version(),
        "numpy_version": np.__version__,
        "numba_version": numba_version,
        "h5py_version": h5py.__version__,
        "hdf5_version": h5py.version.hdf5_version,
    }


def _fixed(text: str, nbytes: int) -> bytes:
    """UTF-8 bytes of ``text`` cut to at most ``nbytes`` without splitting a character."""
    raw = text.encode("utf-8")
    if len(raw) <= nbytes:
        return raw
    return raw[:nbytes].decode("utf-8", errors="ignore").encode("utf-8")


def _text(value: Any) -> str:
    if isinstance(value, bytes | np.bytes_):
        return bytes(value).decode("utf-8", errors="replace")
    return str(value)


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

    from railquake_cli.study.lock import is_locked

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


def _h5_message(exc: BaseException) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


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
        first = _h5_message(exc)
        if "already open for write" not in first and "file is already open" not in first:
            raise ResultsError(
                f"{path}: not a readable HDF5 file ({first}); "
                "expected a results file written by `rq run`"
            ) from None
    try:
        return h5py.File(path, "r", libver="latest", swmr=True, locking=False)
    except OSError as exc:
        raise ResultsError(
            f"{path}: not a readable HDF5 file ({_h5_message(exc)}); "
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
                return _text(f.attrs.get("format", "")) == FORMAT_NAME
        except Exception:
            continue
    return True


class _open_read:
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


def read_results(path: Path | str) -> StudyResults:
    """Read a results file written by ``rq run`` (complete, partial or interrupted).

    Raises
    ------
    ResultsError
        Naming the file, when it is missing, not HDF5, not a railquake results file, of an
        unknown format version, or corrupt.
    """
    path = Path(path)
    with _open_read(path) as f:
        try:
            return _read(path, f)
        except ResultsError:
            raise
        except (KeyError, OSError, ValueError, TypeError, IndexError, RuntimeError) as exc:
            # RuntimeError: HDF5 reporting a damaged structure (e.g. a bad heap signature)
            raise ResultsError(
                f"{path}: corrupt or incomplete railquake results file ({type(exc).__name__}: "
                f"{str(exc).splitlines()[0] if str(exc) else ''})"
            ) from None


def _read(path: Path, f: Any) -> StudyResults:
    from railquake_cli.records import RecordMeta

    fmt = _text(f.attrs.get("format", ""))
    if fmt != FORMAT_NAME:
        raise ResultsError(
            f"{path}: not a railquake results file (attribute format = {fmt!r}, expected "
            f"{FORMAT_NAME!r}); write one with `rq run STUDY.yaml`"
        )
    version = int(f.attrs["format_version"])
    if version != FORMAT_VERSION:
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
            f"{path}: results format version {version}, this rq reads version "
            f"{FORMAT_VERSION}{hint}"
        )
    axes = f["axes"]
    measures = tuple(_text(m) for m in axes["measure"][:])
    units_list = [_text(u) for u in axes["measure"].attrs["units"]]
    units = dict(zip(measures, units_list, strict=True))
    speeds = np.asarray(axes["speed_kmh"][:], dtype=np.float64)
    periods = np.asarray(axes["period_s"][:], dtype=np.float64)

    rec = f["records"]
    meta_fields = {fl.name for fl in dataclasses.fields(RecordMeta)}
    columns: dict[str, list[Any]] = {}
    for name, kind in RECORD_FIELDS:
        if name not in rec:
            continue
        raw = rec[name][:]
        if kind is str:
            values: list[Any] = [_text(v) for v in raw]
            if name not in _REQUIRED_RECORD_FIELDS:
                values = [v if v != "" else None for v in values]
        elif kind is int:
            values = [int(v) for v in raw]
            if name not in _REQUIRED_RECORD_FIELDS:
                values = [v if v >= 0 else None for v in values]
        else:
            values = [float(v) for v in raw]
            if name not in _REQUIRED_RECORD_FIELDS:
                values = [v if np.isfinite(v) else None for v in values]
        columns[name] = values
    n_rec = len(columns["id"])
    records = [
        RecordMeta(**{name: columns[name][i] for name in columns if name in meta_fields})
        for i in range(n_rec)
    ]
    pga = np.asarray(rec["pga_g"][:], dtype=np.float64)

    cases = f["cases"]
    state = np.asarray(cases["state"][...], dtype=np.int8)
    raw_msgs = cases["message"][...]
    messages: dict[tuple[int, int, int], str] = {}
    for idx in zip(*np.nonzero(raw_msgs != b""), strict=True):
        key = (int(idx[0]), int(idx[1]), int(idx[2]))
        messages[key] = _text(raw_msgs[key])

    session_list = []
    for row in f["provenance"]["sessions"][...]:
        fields_: dict[str, Any] = {
            name: int(row[name]) if name == "workers" else _text(row[name])
            for name in _SESSION_DTYPE.names or ()
        }
        session_list.append(Session(**fields_))
    sessions = tuple(session_list)
    expected = (n_rec, len(speeds), len(periods))
    if state.shape != expected:
        raise ResultsError(f"{path}: cases/state has shape {state.shape}, expected {expected}")
    status = _text(f.attrs.get("status", b"partial")).strip()
    if np.any(state == CASE_PENDING):
        status = "partial"
    return StudyResults(
        path=path,
        name=_text(f.attrs["name"]),
        records=records,
        record_pga_g=pga,
        speeds_kmh=speeds,
        periods_s=periods,
        measures=measures,
        units=units,
        state=state,
        limit_pga_g=np.asarray(cases["limit_pga_g"][...], dtype=np.float64),
        max_qp_at_limit=np.asarray(cases["max_qp_at_limit"][...], dtype=np.float64),
        measure_values=np.asarray(cases["measures"][...], dtype=np.float64),
        n_evaluations=np.asarray(cases["n_evaluations"][...], dtype=np.int16),
        wall_s=np.asarray(cases["wall_s"][...], dtype=np.float64),
        messages=messages,
        config_sha256=_text(f.attrs["config_sha256"]),
        config_canonical=_text(f.attrs.get("config_canonical", "")),
        rq_version=_text(f.attrs["rq_version"]),
        study_yaml=_text(f.attrs.get("study_yaml", "")),
        status=status,
        created_at=_text(f.attrs.get("created_at", "")),
        sessions=sessions,
        format_version=version,
        realizations=int(f.attrs.get("realizations", 1)),
        limit_mode=(
            np.vectorize(lambda b: _text(b).strip("\x00"), otypes=[str])(cases["limit_mode"][...])
            if "limit_mode" in cases
            else None
        ),
        realization_limit_pga_g=(
            np.asarray(cases["realization_limit_pga_g"][...], dtype=np.float64)
            if "realization_limit_pga_g" in cases
            else None
        ),
        realization_state=(
            np.asarray(cases["realization_state"][...], dtype=np.int8)
            if "realization_state" in cases
            else None
        ),
        realization_measures=(
            np.asarray(cases["realization_measures"][...], dtype=np.float64)
            if "realization_measures" in cases
            else None
        ),
        realization_chosen=(
            np.asarray(cases["realization_chosen"][...], dtype=np.int8)
            if "realization_chosen" in cases
            else None
        ),
    )


def read_header(path: Path | str) -> dict[str, Any]:
    """The identifying attributes of a results file (format, name, config hash, canonical config)
    without reading the case arrays; ResultsError if it is not a railquake results file."""
    path = Path(path)
    with _open_read(path) as f:
        fmt = _text(f.attrs.get("format", ""))
        if fmt != FORMAT_NAME:
            raise ResultsError(
                f"{path}: not a railquake results file (attribute format = {fmt!r}, expected "
                f"{FORMAT_NAME!r})"
            )
        return {
            "name": _text(f.attrs.get("name", "")),
            "config_sha256": _text(f.attrs.get("config_sha256", "")),
            "config_canonical": _text(f.attrs.get("config_canonical", "")),
            "format_version": int(f.attrs.get("format_version", -1)),
        }


class ResultsWriter:
    """The single writer of a results file (used by the study engine in the main process).

    Create with :meth:`create` (new file) or :meth:`resume` (existing file); then
    :meth:`write_case` once per finished case, :meth:`set_status`, :meth:`close`.
    The file is in SWMR-write mode between those calls and is flushed after every case.
    """

    def __init__(self, path: Path, h5file: Any, session_index: int) -> None:
        self.path = path
        self._f = h5file
        self._session = session_index
        cases = h5file["cases"]
        self._cases = cases
        self._shape = tuple(cases["state"].shape)
        self._n_meas = int(cases["measures"].shape[3])
        self._max_eval = int(cases["history"].shape[3])
        self._measure_names = [_text(m) for m in h5file["axes"]["measure"][:]]
        self._status = "partial"

    # -- construction -------------------------------------------------------------------------

    @classmethod
    def create(
        cls,
        path: Path | str,
        name: str,
        records: Sequence[Any],
        speeds_kmh: Sequence[float],
        periods_s: Sequence[float],
        measure_names: Sequence[str],
        measure_units: Mapping[str, str],
        config_text: str,
        config_sha256: str,
        *,
        config_canonical: str = "",
        record_pga_g: Sequence[float] | None = None,
        max_evaluations: int = 16,
        command_line: str | None = None,
        workers: int = 1,
        backend: str = "loky",
        realizations: int = 1,
    ) -> ResultsWriter:
        """Create a new results file at ``path`` (replacing one there) with every dataset.

        The file is built under a temporary name and renamed into place, so ``path`` never
        holds a half-created file.

        Parameters
        ----------
        records
            RecordMeta of each record (axis 0), in study order.
        speeds_kmh, periods_s
            The case grid's speeds [km/h] (axis 1) and lateral bridge periods T1 [s] (axis 2).
        measure_names, measure_units
            The measures stored per case (axis 3 of ``cases/measures``) and their units.
        config_text, config_sha256, config_canonical
            The study YAML as written, the hash of its validated canonical form, that form (JSON).
        record_pga_g
            PGA of each record as loaded [g] (NaN if not given).
        max_evaluations
            Longest search history a case may have (axis 3 of ``cases/history``).
        """
        import h5py

        path = Path(path)
        shape = (len(records), len(speeds_kmh), len(periods_s))
        if min(shape) < 1:
            raise ResultsError(f"{path}: a study needs at least one record, speed and period")
        tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
        pga = (
            np.full(len(records), np.nan)
            if record_pga_g is None
            else np.asarray(record_pga_g, dtype=np.float64)
        )
        columns = _record_columns(records)
        with h5py.File(tmp, "w", libver="latest", locking=False) as f:
            f.attrs["format"] = FORMAT_NAME
            f.attrs["format_version"] = FORMAT_VERSION
            f.attrs["name"] = name
            f.attrs["config_sha256"] = config_sha256
            f.attrs["config_canonical"] = config_canonical
            f.attrs["study_yaml"] = config_text
            f.attrs["created_at"] = _now()
            for key, value in _versions().items():
                f.attrs[key] = value
            f.attrs["host"] = socket.gethostname()
            f.attrs["command_line"] = command_line if command_line is not None else _argv()
            # mutable mirrors of the latest session, fixed size so they are modified in place
            f.attrs.create("status", np.bytes_("partial"), dtype="S16")
            f.attrs.create("started_at", np.bytes_(_now()), dtype="S32")
            f.attrs.create("ended_at", np.bytes_(""), dtype="S32")
            _create_layout(
                f,
                columns,
                pga,
                np.asarray(speeds_kmh, dtype=np.float64),
                np.asarray(periods_s, dtype=np.float64),
                list(measure_names),
                [measure_units[m] for m in measure_names],
                max_evaluations,
                realizations,
            )
        _fsync_path(tmp)
        os.replace(tmp, path)
        _fsync_dir(path.parent)
        return cls._open_swmr(path, command_line, workers, backend)

    @classmethod
    def _open_swmr(
        cls, path: Path, command_line: str | None, workers: int, backend: str
    ) -> ResultsWriter:
        import h5py

        # no HDF5 file lock: rq run has its own lock file (study/lock.py), and HDF5's exclusive
        # lock would fail whenever a reader happens to be opening the file (issue 11)
        f = h5py.File(path, "r+", libver="latest", locking=False)
        try:
            f.swmr_mode = True
            sessions = f["provenance"]["sessions"]
            n = sessions.shape[0]
            sessions.resize((n + 1,))
            row = np.zeros((), dtype=_SESSION_DTYPE)
            values = {
                "started_at": _now(),
                "ended_at": "",
                "status": "running",
                "command_line": command_line if command_line is not None else _argv(),
                "host": socket.gethostname(),
                **_versions(),
            }
            for key, value in values.items():
                row[key] = _fixed(value, _SESSION_DTYPE[key].itemsize)
            row["workers"] = workers
            row["backend"] = _fixed(backend, 16)
            sessions[n] = row
            f.attrs.modify("started_at", np.bytes_(_fixed(values["started_at"], 32)))
            f.flush()
        except Exception:
            f.close()
            raise
        return cls(path, f, n)

    @classmethod
    def resume(
        cls,
        path: Path | str,
        command_line: str | None = None,
        workers: int = 1,
        backend: str = "loky",
    ) -> ResultsWriter:
        """Open an existing results file to continue writing it.

        A file left by a killed run (HDF5's write flag still set) is first rebuilt: its content
        is copied into a new file beside it, which is then renamed over it (so a kill during the
        rebuild leaves the old file intact).
        """
        import h5py

        path = Path(path)
        read_header(path)  # ResultsError if not ours
        try:
            probe = h5py.File(path, "r+", libver="latest", locking=False)
        except OSError:
            _rebuild(path)
        else:
            probe.close()
        return cls._open_swmr(path, command_line, workers, backend)

    # -- writing ------------------------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int, int]:
        return self._shape  # type: ignore[return-value]

    def states(self) -> NDArray[np.int8]:
        """The state array as written so far."""
        return np.asarray(self._cases["state"][...], dtype=np.int8)

    def write_case(self, i: int, j: int, k: int, result: CaseResult) -> None:
        """Write one finished case (its state last) and flush the file."""
        c = self._cases
        if result.state not in STATE_NAMES or result.state == CASE_PENDING:
            raise ValueError(f"write_case: state {result.state!r} is not a finished state")
        history = np.asarray(result.history, dtype=np.float64).reshape(-1, 3)
        if history.shape[0] > self._max_eval:
            raise ValueError(
                f"write_case: {history.shape[0]} evaluations exceed the file's capacity "
                f"{self._max_eval}"
            )
        measures = np.full(self._n_meas, np.nan)
        for m, name in enumerate(self._measure_names):
            if name in result.measures:
                measures[m] = float(result.measures[name])
        c["limit_pga_g"][i, j, k] = result.limit_pga_g
        c["max_qp_at_limit"][i, j, k] = result.max_qp_at_limit
        c["measures"][i, j, k, :] = measures
        c["n_evaluations"][i, j, k] = result.n_evaluations
        c["wall_s"][i, j, k] = result.wall_s
        c["message"][i, j, k] = _fixed(result.message, MESSAGE_BYTES)
        hist = np.full((self._max_eval, 3), np.nan)
        hist[: history.shape[0]] = history
        c["history"][i, j, k, :, :] = hist
        accel = np.asarray(result.track_accel_mps2, dtype=np.float64).ravel()
        motion = {"track_accel_mps2": accel}
        for name, values in (
            ("track_velocity_mps", result.track_velocity_mps),
            ("track_displacement_m", result.track_displacement_m),
        ):
            arr = np.asarray(values, dtype=np.float64).ravel()
            if arr.size not in (0, accel.size):
                raise ValueError(f"write_case: {name} has {arr.size} samples, accel {accel.size}")
            motion[name] = arr if arr.size else np.full(accel.size, np.nan)
        for name, arr in motion.items():
            ta = c[name]
            if arr.size > ta.shape[3]:
                ta.resize(arr.size, axis=3)
            if arr.size:
                ta[i, j, k, : arr.size] = arr
        c["track_npts"][i, j, k] = accel.size
        if "limit_mode" in c:
            c["limit_mode"][i, j, k] = _fixed(result.limit_mode, 16)
            c["limit_mode_wheel"][i, j, k] = _fixed(result.limit_mode_wheel, 16)
            c["limit_mode_time_s"][i, j, k] = result.limit_mode_time_s
        if "realization_limit_pga_g" in c and np.asarray(result.realization_limit_pga_g).size:
            n_real = int(c["realization_limit_pga_g"].shape[3])
            if np.asarray(result.realization_limit_pga_g).size != n_real:
                raise ValueError(
                    f"write_case: {np.asarray(result.realization_limit_pga_g).size} "
                    f"realizations, the file holds {n_real}"
                )
            c["realization_limit_pga_g"][i, j, k, :] = result.realization_limit_pga_g
            c["realization_state"][i, j, k, :] = result.realization_state
            c["realization_n_evaluations"][i, j, k, :] = result.realization_n_evaluations
            rm = np.full((n_real, self._n_meas), np.nan)
            for q, name in enumerate(result.realization_measure_names):
                if name in self._measure_names:
                    rm[:, self._measure_names.index(name)] = result.realization_measures[:, q]
            c["realization_measures"][i, j, k, :, :] = rm
            c["realization_chosen"][i, j, k] = result.realization_chosen
        c["track_dt_s"][i, j, k] = result.track_dt_s
        # the other datasets must reach the file before the state says the case is finished
        self._f.flush()
        c["state"][i, j, k] = result.state
        self._f.flush()

    def set_status(self, status: str) -> None:
        """Mark the study ``complete`` or ``partial`` (written at close)."""
        if status not in ("complete", "partial"):
            raise ValueError(f"set_status: {status!r}, expected complete or partial")
        self._status = status

    def abandon(self) -> None:
        """Close the file after a failed write (a full disk) without writing anything more:
        its finished cases stay as the last successful flush left them, and the next
        ``rq run`` rebuilds it like the file of a killed run."""
        f, self._f = self._f, None
        if f is None:
            return
        try:
            f.close()
        except Exception:  # the close's own flush fails on the same full disk
            pass

    def close(self) -> None:
        """Record the session's end and status and close the file."""
        if self._f is None:
            return
        f = self._f
        try:
            ended = _now()
            sessions = f["provenance"]["sessions"]
            row = sessions[self._session]
            row["ended_at"] = _fixed(ended, 32)
            row["status"] = _fixed(self._status, 16)
            sessions[self._session] = row
            f.flush()
            f.attrs.modify("ended_at", np.bytes_(_fixed(ended, 32)))
            f.attrs.modify("status", np.bytes_(_fixed(self._status, 16)))
            f.flush()
        finally:
            f.close()
            self._f = None

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _record_columns(records: Sequence[Any]) -> dict[str, NDArray[Any]]:
    """The /records columns of RecordMeta-like objects (missing: "", -1 or NaN)."""
    import h5py

    columns: dict[str, NDArray[Any]] = {}
    for fname, kind in RECORD_FIELDS:
        values = [getattr(r, fname, None) for r in records]
        if kind is str:
            columns[fname] = np.array(
                ["" if v is None else str(v) for v in values], dtype=h5py.string_dtype()
            )
        elif kind is int:
            columns[fname] = np.array([-1 if v is None else int(v) for v in values], np.int64)
        else:
            columns[fname] = np.array([np.nan if v is None else float(v) for v in values])
    return columns


def _create_layout(
    f: Any,
    columns: Mapping[str, NDArray[Any]],
    pga: NDArray[np.float64],
    speeds: NDArray[np.float64],
    periods: NDArray[np.float64],
    measure_names: list[str],
    measure_units: list[str],
    max_evaluations: int,
    realizations: int = 1,
) -> None:
    """Create the axes, records, cases and provenance groups (every dataset, empty); with
    ``realizations`` > 1 also the per-realization datasets."""
    import h5py

    record_ids = [_text(v) for v in columns["id"]]
    shape = (len(record_ids), len(speeds), len(periods))
    axes = f.create_group("axes")
    rec_scale = axes.create_dataset("record", data=np.array(record_ids, dtype=h5py.string_dtype()))
    rec_scale.make_scale("record")
    sp = axes.create_dataset("speed_kmh", data=speeds)
    sp.attrs["units"] = "km/h"
    sp.attrs["long_name"] = "train speed"
    sp.make_scale("speed_kmh")
    pe = axes.create_dataset("period_s", data=periods)
    pe.attrs["units"] = "s"
    pe.attrs["long_name"] = "fundamental lateral period of the bridge T1"
    pe.make_scale("period_s")
    me = axes.create_dataset("measure", data=np.array(measure_names, dtype=h5py.string_dtype()))
    unit_array = np.array(measure_units, dtype=h5py.string_dtype())
    me.attrs["units"] = unit_array
    me.make_scale("measure")
    scales = (rec_scale, sp, pe)

    recs = f.create_group("records")
    for fname, _kind in RECORD_FIELDS:
        ds = recs.create_dataset(fname, data=columns[fname])
        ds.dims[0].attach_scale(rec_scale)
    ds = recs.create_dataset("pga_g", data=np.asarray(pga, dtype=np.float64))
    ds.attrs["units"] = "g"
    ds.dims[0].attach_scale(rec_scale)
    for fname, unit in (
        ("dt_s", "s"),
        ("magnitude", "1"),
        ("distance_epicentral_km", "km"),
        ("distance_rupture_km", "km"),
        ("distance_jb_km", "km"),
        ("vs30_mps", "m/s"),
    ):
        recs[fname].attrs["units"] = unit

    cases = f.create_group("cases")
    per_rec = (1, shape[1], shape[2])

    def make(name: str, dtype: Any, fill: Any, unit: str | None, extra: tuple[int, ...] = ()):
        ds = cases.create_dataset(
            name,
            shape=shape + extra,
            dtype=dtype,
            chunks=per_rec + extra,
            fillvalue=fill,
            compression="gzip",
            compression_opts=4,
            shuffle=True,
        )
        for axis in range(3):
            ds.dims[axis].attach_scale(scales[axis])
        if unit is not None:
            ds.attrs["units"] = unit
        return ds

    st = make("state", np.int8, CASE_PENDING, None)
    st.attrs["legend"] = ", ".join(f"{k} {v}" for k, v in STATE_NAMES.items())
    make("limit_pga_g", np.float64, np.nan, "g")
    make("max_qp_at_limit", np.float64, np.nan, "1")
    ms = make("measures", np.float64, np.nan, None, extra=(len(measure_names),))
    ms.dims[3].attach_scale(me)
    ms.attrs["units"] = unit_array
    make("n_evaluations", np.int16, 0, "1")
    make("wall_s", np.float64, np.nan, "s")
    make("message", f"S{MESSAGE_BYTES}", b"", None)
    hi = make("history", np.float64, np.nan, None, extra=(max_evaluations, 3))
    hi.attrs["columns"] = np.array(HISTORY_COLUMNS, dtype=h5py.string_dtype())
    hi.attrs["units"] = np.array(["g", "1", "1"], dtype=h5py.string_dtype())
    make("track_npts", np.int32, 0, "1")
    make("track_dt_s", np.float64, np.nan, "s")
    lm = make("limit_mode", "S16", b"", None)
    lm.attrs["long_name"] = (
        "how the criterion fired in the smallest unsafe run above the limit: wheel_lift, "
        "flange_climb, lateral_force (Q/P), unloading (dP/P0), wheelset_force (H)"
    )
    make("limit_mode_wheel", "S16", b"", None)
    make("limit_mode_time_s", np.float64, np.nan, "s")
    for name, unit, what in (
        ("track_accel_mps2", "m/s^2", "acceleration"),
        ("track_velocity_mps", "m/s", "velocity"),
        ("track_displacement_m", "m", "displacement"),
    ):
        ta = cases.create_dataset(
            name,
            shape=shape + (0,),
            maxshape=shape + (None,),
            dtype=np.float32,
            chunks=(1, 1, 1, _TRACK_CHUNK),
            fillvalue=np.nan,
            compression="gzip",
            compression_opts=4,
            shuffle=True,
        )
        for axis in range(3):
            ta.dims[axis].attach_scale(scales[axis])
        ta.attrs["units"] = unit
        ta.attrs["long_name"] = (
            f"limit-state track-surface lateral absolute {what} over the whole record from its "
            "first sample plus the free-vibration tail; the first track_npts samples of each "
            "case are valid, at track_dt_s"
        )
    f.attrs["realizations"] = int(realizations)
    if realizations > 1:
        kk = (int(realizations),)
        make("realization_limit_pga_g", np.float64, np.nan, "g", extra=kk)
        rs = make("realization_state", np.int8, CASE_PENDING, None, extra=kk)
        rs.attrs["legend"] = ", ".join(f"{k} {v}" for k, v in STATE_NAMES.items())
        make("realization_n_evaluations", np.int16, 0, "1", extra=kk)
        rm = make(
            "realization_measures", np.float64, np.nan, None, extra=kk + (len(measure_names),)
        )
        rm.attrs["units"] = unit_array
        make("realization_chosen", np.int8, -1, None)
    prov = f.create_group("provenance")
    prov.create_dataset(
        "sessions", shape=(0,), maxshape=(None,), dtype=_SESSION_DTYPE, chunks=(16,)
    )


_CASE_DATASETS = (
    "limit_pga_g",
    "max_qp_at_limit",
    "measures",
    "n_evaluations",
    "wall_s",
    "message",
    "history",
    "track_npts",
    "track_dt_s",
    "limit_mode",
    "limit_mode_wheel",
    "limit_mode_time_s",
    "state",
)
_REALIZATION_DATASETS = (
    "realization_limit_pga_g",
    "realization_state",
    "realization_n_evaluations",
    "realization_measures",
    "realization_chosen",
)


def _rebuild(path: Path) -> None:
    """Copy a crashed (but SWMR-consistent) results file into a clean one and rename it over.

    Only cases whose ``state`` says finished are copied (a case being written at the kill may
    have some of its datasets written and its state still pending: it is dropped, to be rerun).
    """
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    import contextlib
    import errno
    import io
    import shutil

    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:
        free = None
    if free is not None and free < path.stat().st_size + (1 << 20):
        raise OSError(errno.ENOSPC, f"No space left on device to rebuild {path}")
    previous_hook = sys.unraisablehook
    sys.unraisablehook = _quiet_h5_dealloc(previous_hook)
    noise = io.StringIO()  # h5py prints the failures of freeing objects on a full disk
    try:
        with contextlib.redirect_stderr(noise):
            _rebuild_into(path, tmp)
    finally:
        sys.unraisablehook = previous_hook
    _fsync_path(tmp)
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _quiet_h5_dealloc(previous: Any) -> Any:
    """An unraisable-exception hook that drops h5py's errors from freeing objects of a file
    whose writes fail (a full disk: the error that matters is raised, once, by the write)."""

    def hook(unraisable: Any) -> None:
        if "h5py" in repr(getattr(unraisable, "object", "")) or isinstance(
            unraisable.exc_value, RuntimeError
        ):
            return
        previous(unraisable)

    return hook


def _rebuild_into(path: Path, tmp: Path) -> None:
    import h5py

    try:
        with h5py.File(path, "r", libver="latest", swmr=True, locking=False) as src:
            with h5py.File(tmp, "w", libver="latest", locking=False) as dst:
                for key, value in src.attrs.items():
                    if key not in ("status", "started_at", "ended_at"):
                        dst.attrs[key] = value
                for key, size in (("status", 16), ("started_at", 32), ("ended_at", 32)):
                    text = _text(src.attrs.get(key, b"")).strip("\x00")
                    dst.attrs.create(key, np.bytes_(_fixed(text, size)), dtype=f"S{size}")
                axes, scases = src["axes"], src["cases"]
                columns = {name: src["records"][name][:] for name, _ in RECORD_FIELDS}
                _create_layout(
                    dst,
                    columns,
                    src["records"]["pga_g"][:],
                    axes["speed_kmh"][:],
                    axes["period_s"][:],
                    [_text(m) for m in axes["measure"][:]],
                    [_text(u) for u in axes["measure"].attrs["units"]],
                    int(scases["history"].shape[3]),
                    int(src.attrs.get("realizations", 1)),
                )
                dcases = dst["cases"]
                state = scases["state"][...]
                finished = state != CASE_PENDING
                n_track = int(scases["track_accel_mps2"].shape[3])
                if n_track:
                    for name in _TRACK_DATASETS:
                        dcases[name].resize(n_track, axis=3)
                for i in range(state.shape[0]):
                    if not finished[i].any():
                        continue
                    mask = finished[i]
                    names = _CASE_DATASETS[:-1] + tuple(
                        n for n in _REALIZATION_DATASETS if n in scases
                    )
                    for name in names + ("state",):
                        block = scases[name][i]
                        if name != "state":
                            fill = dcases[name][i]
                            fill[mask] = block[mask]
                            block = fill
                        else:
                            block = np.where(mask, block, CASE_PENDING).astype(np.int8)
                        dcases[name][i] = block
                    if n_track:
                        for j, k in zip(*np.nonzero(mask), strict=True):
                            for name in _TRACK_DATASETS:
                                dcases[name][i, j, k, :] = scases[name][i, j, k, :]
                sessions = src["provenance"]["sessions"][...]
                for n in range(sessions.shape[0]):
                    if sessions[n]["status"] == b"running":
                        sessions[n]["status"] = b"interrupted"
                dsess = dst["provenance"]["sessions"]
                dsess.resize((sessions.shape[0],))
                if sessions.shape[0]:
                    dsess[...] = sessions
    except (OSError, RuntimeError, KeyError) as exc:
        tmp.unlink(missing_ok=True)
        text = str(exc)
        if "No space left" in text or "errno = 28" in text or isinstance(exc, RuntimeError):
            raise  # a full disk (or a failed write): the old file is intact, rerun later
        raise ResultsError(
            f"{path}: could not recover the interrupted results file ({exc}); "
            "start over with `rq run --fresh`"
        ) from None


def _argv() -> str:
    return " ".join(sys.argv)


def _fsync_path(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)
