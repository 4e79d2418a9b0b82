"""Writing a results file: :class:`ResultsWriter`, the one writer (create, resume, write a
case, fsync); the layout it fills is :mod:`railquake_cli.results.layout`, the recovery of a
crashed file :mod:`railquake_cli.results.rebuild`.

Every array over cases is created up front with shape (record, speed, period[, ...]) and
dimension scales; a case is written in place, its ``state`` last, and the file is flushed after
every case in HDF5 SWMR mode (single writer, multiple readers). SWMR orders the metadata writes
so that the file on disk is consistent after every flush; a ``kill -9`` at any moment leaves a
file whose finished cases read back. Such a file carries HDF5's "open for writing" flag;
:meth:`ResultsWriter.resume` rebuilds a clean copy (written beside it and renamed over it
atomically) before continuing.
"""

from __future__ import annotations

import datetime as _dt
import json
import platform
import socket
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import ResultsError
from railquake_cli.files import beside
from railquake_cli.results.integrity import check_digests, check_states, read_dataset
from railquake_cli.results.layout import (
    CASE_DATASETS,
    REALIZATION_DATASETS,
    create_layout,
    record_columns,
)
from railquake_cli.results.lock import cover_before_rename
from railquake_cli.results.reader import check_writable, open_h5_read, read_header
from railquake_cli.results.rebuild import rebuild
from railquake_cli.results.schema import (
    CASE_PENDING,
    FORMAT_NAME,
    FORMAT_VERSION,
    MESSAGE_BYTES,
    RECORD_SHA256,
    SESSION_DTYPE,
    STATE_NAMES,
    TRACK_VERTICAL_DATASETS,
    CaseResult,
    decode_text,
    encode_fixed,
    safe_text,
)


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
        # the case datasets opened once: looking one up by name costs ~0.13 ms, 20 per case
        # (a fifth of the writer's time, docs/performance.md "The last measurements")
        self._cases = {name: cases[name] for name in cases}
        self._shape = tuple(cases["state"].shape)
        self._n_meas = int(cases["measures"].shape[3])
        self._max_eval = int(cases["history"].shape[3])
        self._measure_names = [decode_text(m) for m in h5file["axes"]["measure"][:]]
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
        measure_definition: Mapping[str, Any] | None = None,
        train_preset: Mapping[str, Any] | None = None,
        record_sha256: Sequence[str] | None = None,
        vertical_records: Sequence[str] | None = None,
        ground_spatial: Mapping[str, Any] | None = None,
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
        measure_definition
            The measures' definition (``MeasureDefinition.as_dict()``; None: the default), stored
            as JSON in the ``measure_definition`` attribute.
        train_preset
            The train's provenance (``study.config.train_provenance``: the preset, the fields the
            study overrides, its running range and the warning when the speeds exceed it), as
            JSON in the ``train_preset`` attribute (None: not stored).
        record_sha256
            Each record's content hash (``Record.content_sha256``), stored as
            ``records/content_sha256`` so a resume can tell a changed record (None: not stored).
        vertical_records
            The vertical component paired with each record (``ground.vertical: record``): stored
            as ``records/vertical_id``, the file's ``ground_vertical`` attribute is "record" and
            the cases get the vertical track motion (None: the transverse component alone).
        """
        import h5py

        path = Path(path)
        shape = (len(records), len(speeds_kmh), len(periods_s))
        if min(shape) < 1:
            raise ResultsError(f"{path}: a study needs at least one record, speed and period")
        pga = (
            np.full(len(records), np.nan)
            if record_pga_g is None
            else np.asarray(record_pga_g, dtype=np.float64)
        )
        columns = record_columns(records)
        if record_sha256 is not None:
            if len(record_sha256) != len(records):
                raise ValueError("record_sha256: one hash per record expected")
            columns[RECORD_SHA256] = np.array(list(record_sha256), dtype=h5py.string_dtype())
        if vertical_records is not None:
            if len(vertical_records) != len(records):
                raise ValueError("vertical_records: one vertical per record expected")
            columns["vertical_id"] = np.array(list(vertical_records), dtype=h5py.string_dtype())
        with beside(path) as (tmp,):  # written beside, renamed into place (files.py)
            with h5py.File(tmp, "w", libver="latest", locking=False) as f:
                f.attrs["format"] = FORMAT_NAME
                f.attrs["format_version"] = FORMAT_VERSION
                f.attrs["name"] = name
                f.attrs["config_sha256"] = config_sha256
                f.attrs["config_canonical"] = config_canonical
                f.attrs["study_yaml"] = config_text
                if measure_definition is not None:
                    f.attrs["measure_definition"] = json.dumps(
                        dict(measure_definition), sort_keys=True
                    )
                if train_preset is not None:
                    f.attrs["train_preset"] = json.dumps(dict(train_preset), sort_keys=True)
                if vertical_records is not None:
                    f.attrs["ground_vertical"] = "record"
                if ground_spatial is not None:
                    f.attrs["ground_spatial"] = json.dumps(dict(ground_spatial), sort_keys=True)
                f.attrs["created_at"] = _now()
                for key, value in _versions().items():
                    f.attrs[key] = value
                f.attrs["host"] = socket.gethostname()
                f.attrs["command_line"] = safe_text(
                    command_line if command_line is not None else _argv()
                )
                # mutable mirrors of the latest session, fixed size so they are modified in place
                f.attrs.create("status", np.bytes_("partial"), dtype="S16")
                f.attrs.create("started_at", np.bytes_(_now()), dtype="S32")
                f.attrs.create("ended_at", np.bytes_(""), dtype="S32")
                create_layout(
                    f,
                    columns,
                    pga,
                    np.asarray(speeds_kmh, dtype=np.float64),
                    np.asarray(periods_s, dtype=np.float64),
                    list(measure_names),
                    [measure_units[m] for m in measure_names],
                    max_evaluations,
                    realizations,
                    vertical=vertical_records is not None,
                )
            cover_before_rename(path, tmp)  # its name is never unlocked (results/lock.py)
        return cls._open_swmr(path, command_line, workers, backend)

    @classmethod
    def _open_swmr(
        cls, path: Path, command_line: str | None, workers: int, backend: str
    ) -> ResultsWriter:
        import h5py

        # no HDF5 file lock: rq run has its own lock file (results/lock.py), and HDF5's exclusive
        # lock would fail whenever a reader happens to be opening the file (issue 11)
        f = h5py.File(path, "r+", libver="latest", locking=False)
        try:
            f.swmr_mode = True
            sessions = f["provenance"]["sessions"]
            n = sessions.shape[0]
            sessions.resize((n + 1,))
            row = np.zeros((), dtype=SESSION_DTYPE)
            values = {
                "started_at": _now(),
                "ended_at": "",
                "status": "running",
                "command_line": command_line if command_line is not None else _argv(),
                "host": socket.gethostname(),
                **_versions(),
            }
            for key, value in values.items():
                row[key] = encode_fixed(value, SESSION_DTYPE[key].itemsize)
            row["workers"] = workers
            row["backend"] = encode_fixed(backend, 16)
            sessions[n] = row
            f.attrs.modify("started_at", np.bytes_(encode_fixed(values["started_at"], 32)))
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
        check_writable(path, read_header(path))  # ResultsError if not ours, or another format
        with open_h5_read(path) as f:
            check_digests(path, f)  # damaged axes or records are not copied into a rebuild
            for name in CASE_DATASETS + REALIZATION_DATASETS:  # chunks a new case shares
                if name in f["cases"]:
                    read_dataset(path, f["cases"][name])  # damaged: one line, nothing written
            check_states(path, np.asarray(read_dataset(path, f["cases"]["state"])))
            derived = f.attrs.get("derived_from")
        if derived is not None:
            # a remeasured file's cases are the source's under another definition; cases run
            # into it would make its provenance false
            source = json.loads(derived).get("source", "its source") if derived else "its source"
            raise ResultsError(
                f"{path}: made by `rq remeasure` from {source}; it is not resumed: finish the "
                "source with `rq run` and remeasure it again"
            )
        try:
            probe = h5py.File(path, "r+", libver="latest", locking=False)
        except OSError:
            rebuild(path)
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
        c["message"][i, j, k] = encode_fixed(result.message, MESSAGE_BYTES)
        hist = np.full((self._max_eval, 3), np.nan)
        hist[: history.shape[0]] = history
        c["history"][i, j, k, :, :] = hist
        accel = np.asarray(result.track_accel_mps2, dtype=np.float64).ravel()
        motion = {"track_accel_mps2": accel}
        for name, values in (
            ("track_velocity_mps", result.track_velocity_mps),
            ("track_displacement_m", result.track_displacement_m),
            ("track_rel_accel_mps2", result.track_rel_accel_mps2),
            ("track_rel_velocity_mps", result.track_rel_velocity_mps),
            ("track_rel_displacement_m", result.track_rel_displacement_m),
            *((name, getattr(result, name)) for name in TRACK_VERTICAL_DATASETS if name in c),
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
            c["limit_mode"][i, j, k] = encode_fixed(result.limit_mode, 16)
            c["limit_mode_wheel"][i, j, k] = encode_fixed(result.limit_mode_wheel, 16)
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
            rt = np.asarray(result.realization_track, dtype=np.float64)
            if "realization_track" in c and rt.size:
                if rt.shape[:2] != (n_real, 6):
                    raise ValueError(f"write_case: realization_track shape {rt.shape}")
                ds = c["realization_track"]
                if rt.shape[2] > ds.shape[5]:
                    ds.resize(rt.shape[2], axis=5)
                ds[i, j, k, :, :, : rt.shape[2]] = rt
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
            row["ended_at"] = encode_fixed(ended, 32)
            row["status"] = encode_fixed(self._status, 16)
            sessions[self._session] = row
            f.flush()
            f.attrs.modify("ended_at", np.bytes_(encode_fixed(ended, 32)))
            f.attrs.modify("status", np.bytes_(encode_fixed(self._status, 16)))
            f.flush()
        finally:
            f.close()
            self._f = None

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _argv() -> str:
    return " ".join(sys.argv)
