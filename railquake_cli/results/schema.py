"""The results file's names and constants: format, case states, record fields, case result.

The one place that says what a results file holds (docs/results-format.md); the reader
(:mod:`railquake_cli.results.reader`), the writer (:mod:`railquake_cli.results.writer`), the
export (:mod:`railquake_cli.results.export`) and the reductions all take their names from here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FORMAT_NAME = "railquake-results"
FORMAT_VERSION = 3

# Case states as stored in the results file (docs/results-format.md): the study layer writes them,
# the reduce layer reads them.
CASE_PENDING = 0
"""Not run yet (a partial study)."""
CASE_DONE = 1
"""The search ended in a limit: the measures at the limit are valid."""
CASE_CENSORED = 2
"""Safe at the search's upper bound: no limit found below it."""
CASE_FAILED = 3
"""A run raised or did not converge."""
CASE_UNSAFE_AT_ZERO = 4
"""Unsafe without any earthquake (the train derails on the track irregularity alone)."""


STATE_NAMES = {
    CASE_PENDING: "pending",
    CASE_DONE: "done",
    CASE_CENSORED: "censored",
    CASE_FAILED: "failed",
    CASE_UNSAFE_AT_ZERO: "unsafe-at-zero",
}

LIMIT_MODE_DIVERGED = "diverged"
"""The limit mode of a case whose smallest unsafe run diverged (``search.on_diverged: unsafe``)."""
LIMIT_MODES = (
    "wheel_lift",
    "flange_climb",
    "lateral_force",
    "unloading",
    "wheelset_force",
    LIMIT_MODE_DIVERGED,
)
"""Every ``cases/limit_mode`` value but ``""`` (unknown: censored cases, files before modes)."""

HISTORY_COLUMNS = ("pga_g", "max_qp", "unsafe")
MESSAGE_BYTES = 512
TRACK_CHUNK = 4096
TRACK_DATASETS = ("track_accel_mps2", "track_velocity_mps", "track_displacement_m")
TRACK_REL_DATASETS = (
    "track_rel_accel_mps2",
    "track_rel_velocity_mps",
    "track_rel_displacement_m",
)
"""The limit state's track motion relative to the ground (format version 3 on)."""
REALIZATION_TRACK_COMPONENTS = TRACK_DATASETS + TRACK_REL_DATASETS
"""The six histories of ``cases/realization_track`` (K > 1), in order."""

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
REQUIRED_RECORD_FIELDS = ("id", "source", "dt_s", "npts")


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
        The measures of the limit-state track-surface motion (measures.definition's
        STORED_MEASURES: the reference study's 15, PD_rel, PV_rel and SI).
    track_accel_mps2
        Limit-state track-surface lateral absolute acceleration [m/s²] (empty when none): the
        whole record from its first sample, plus the free-vibration tail.
    track_velocity_mps, track_displacement_m
        Its absolute velocity [m/s] and displacement [m] (ground + bridge relative), same
        samples.
    track_rel_accel_mps2, track_rel_velocity_mps, track_rel_displacement_m
        The same motion relative to the ground (the bridge's own deformation), same samples.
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
    track_rel_accel_mps2: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    track_rel_velocity_mps: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    track_rel_displacement_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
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
    # (K, 6, n) every realization's track motion (REALIZATION_TRACK_COMPONENTS order)
    realization_track: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 6, 0)))
    # how the criterion fired just above the limit (the smallest unsafe run): "wheel_lift",
    # "flange_climb", "lateral_force", "unloading" or "wheelset_force"; or "diverged" (that run
    # diverged and search.on_diverged counted it unsafe: no wheel, the divergence's time); the
    # wheel; record time [s]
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


SESSION_DTYPE = np.dtype(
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


def safe_text(text: str) -> str:
    """``text`` with what UTF-8 cannot hold (the surrogates Python makes of a file name's
    non-UTF-8 bytes) replaced by U+FFFD, so it can be stored; valid text is unchanged."""
    return text.encode("utf-8", "surrogateescape").decode("utf-8", "replace")


def encode_fixed(text: str, nbytes: int) -> bytes:
    """UTF-8 bytes of ``text`` (:func:`safe_text`) cut to at most ``nbytes`` without splitting a
    character."""
    raw = safe_text(text).encode("utf-8")
    if len(raw) <= nbytes:
        return raw
    return raw[:nbytes].decode("utf-8", errors="ignore").encode("utf-8")


def decode_text(value: Any) -> str:
    if isinstance(value, bytes | np.bytes_):
        return bytes(value).decode("utf-8", errors="replace")
    return str(value)


def as_stored(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """The values as the results file stores them (float32), back in float64: the study measures
    exactly what it stores, so `rq track` → `rq check` reproduces the measures."""
    return np.asarray(np.asarray(x, dtype=np.float32), dtype=np.float64)


# -- integrity (docs/results-format.md, "Integrity") ------------------------------------------

RECORD_SHA256 = "content_sha256"
"""``records/content_sha256``: each record's :attr:`Record.content_sha256` (absent in files
written before it was stored)."""

DIGEST_ATTR = "sha256"
"""The attribute holding :func:`array_sha256` of a dataset written once at creation (``axes/*``,
``records/*``: arrays HDF5's fletcher32 filter cannot cover, variable-length strings)."""

NON_NEGATIVE_MEASURES_NAN_ALLOWED = ("PD_rel", "PV_rel")
"""Measures a finished case may lack (NaN): those of the motion relative to the ground, which a
file may not know."""


def array_sha256(values: Any) -> str:
    """sha256 (hex) of an array's contents as read back: numbers as little-endian bytes of
    their dtype, strings (bytes or str) as their UTF-8 bytes each preceded by its length."""
    import hashlib

    arr = np.asarray(values)
    h = hashlib.sha256(f"{arr.shape}".encode())
    if arr.dtype.kind in "OSU":
        for v in arr.ravel():
            raw = bytes(v) if isinstance(v, bytes | np.bytes_) else str(v).encode("utf-8")
            h.update(len(raw).to_bytes(8, "little"))
            h.update(raw)
    else:
        h.update(np.ascontiguousarray(arr, dtype=arr.dtype.newbyteorder("<")).tobytes())
    return h.hexdigest()
