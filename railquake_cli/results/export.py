"""A study's results as a labelled dataset (issue 13): xarray, netCDF and tidy CSV.

:func:`to_dataset` turns a :class:`~railquake_cli.results.StudyResults` into an
``xarray.Dataset`` over record × speed × period × measure (and realization when the study has
K > 1 realizations); :func:`write_netcdf` writes it with the ``h5netcdf`` engine;
:func:`write_csv` writes ``cases.csv`` (one row per case), ``records.csv`` (the record
metadata) and, with realizations, ``realizations.csv``. The layout is documented in
docs/results-format.md ("Export"). xarray is imported lazily: the rest of rq does not need it.

The values are the file's, unchanged: missing numbers are NaN, missing strings ``""``.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.files import write_all_atomically, write_atomically, write_error
from railquake_cli.results.schema import FORMAT_NAME, RECORD_FIELDS, STATE_NAMES

if TYPE_CHECKING:
    import xarray as xr

    from railquake_cli.results.reader import StudyResults

# how a case's state is exported: the int8 of the results file, with this mapping (CF flags)
STATE_FLAG_VALUES = (0, 1, 2, 3, 4)
"""pending, done, censored, failed, unsafe-at-zero (``railquake_cli.results.STATE_NAMES``)."""

# record metadata fields as exported (the /records columns), with their units
_RECORD_UNITS = {
    "dt_s": "s",
    "magnitude": "1",
    "distance_epicentral_km": "km",
    "distance_rupture_km": "km",
    "distance_jb_km": "km",
    "vs30_mps": "m/s",
    "record_pga_g": "g",
}

_RECORD_LONG_NAMES = {
    "source": "record source",
    "dt_s": "record time step",
    "npts": "record samples",
    "rsn": "PEER record sequence number",
    "event": "earthquake",
    "year": "year of the earthquake",
    "magnitude": "moment magnitude",
    "distance_epicentral_km": "epicentral distance",
    "distance_rupture_km": "rupture distance Rrup",
    "distance_jb_km": "Joyner-Boore distance Rjb",
    "vs30_mps": "Vs30 of the station",
    "fault_type": "fault mechanism",
    "station": "recording station",
    "component": "record component",
    "title": "record title",
    "path": "record file",
    "record_pga_g": "the record's PGA as loaded (the search scales it)",
}

CASES_CSV = "cases.csv"
RECORDS_CSV = "records.csv"
REALIZATIONS_CSV = "realizations.csv"
ALL_CSV_FILES = (CASES_CSV, RECORDS_CSV, REALIZATIONS_CSV)


def _state_names() -> dict[int, str]:

    return {int(k): str(v) for k, v in STATE_NAMES.items()}


def bracket_upper_pga_g(res: StudyResults) -> NDArray[np.float64]:
    """(n_rec, n_v, n_T) the smallest amplitude the case's search found unsafe [g]: the upper
    end of the bracket whose lower end is ``limit_pga_g`` (NaN when no run was unsafe, e.g. a
    censored or pending case). From the stored search histories (of the chosen realization)."""
    out = np.full(res.shape, np.nan)
    for i, j, k in zip(*np.nonzero(res.n_evaluations > 0), strict=True):
        hist = res.history(int(i), int(j), int(k))
        unsafe = hist[(hist[:, 2] == 1.0) & np.isfinite(hist[:, 0]), 0]
        if unsafe.size:
            out[i, j, k] = float(unsafe.min())
    return out


def limit_mode_time_s(res: StudyResults) -> NDArray[np.float64]:
    """(n_rec, n_v, n_T) the record time of the first exceedance at the bracket's upper end [s]
    (``cases/limit_mode_time_s``); NaN where unknown, all NaN in a file that does not store it."""
    if res.limit_mode_time_s is None:
        return np.full(res.shape, np.nan)
    return np.asarray(res.limit_mode_time_s, dtype=np.float64)


def _record_columns(res: StudyResults) -> dict[str, tuple[NDArray[Any], str | None, bool]]:
    """The record metadata as columns: name → (values, units, integer field). Missing values
    are NaN (numbers; integer fields other than ``npts`` are float for that) or ``""``."""

    cols: dict[str, tuple[NDArray[Any], str | None, bool]] = {}
    for name, kind in RECORD_FIELDS:
        if name == "id":
            continue
        values = [getattr(r, name, None) for r in res.records]
        arr: NDArray[Any]
        if kind is str:
            arr = np.array(["" if v is None else str(v) for v in values], dtype=str)
        elif name == "npts":  # required, never missing
            arr = np.array([-1 if v is None else int(v) for v in values], dtype=np.int64)
        else:
            arr = np.array([np.nan if v is None else float(v) for v in values], dtype=np.float64)
        cols[name] = (arr, _RECORD_UNITS.get(name), kind is int)
    cols["record_pga_g"] = (np.asarray(res.record_pga_g, dtype=np.float64), "g", False)
    return cols


def _strings(values: NDArray[Any]) -> NDArray[Any]:
    """A str array for netCDF (``""`` for empty), shape kept."""
    return np.asarray(values, dtype=str)


def to_dataset(res: StudyResults) -> xr.Dataset:
    """The results as an ``xarray.Dataset`` (layout: docs/results-format.md, "Export")."""
    import xarray as xr

    from railquake_cli import __version__

    names = _state_names()
    case_dims = ("record", "speed", "period")
    coords: dict[str, Any] = {
        "record": ("record", np.array(res.record_ids, dtype=str), {"long_name": "record ID"}),
        "speed": (
            "speed",
            np.asarray(res.speeds_kmh, np.float64),
            {"units": "km/h", "long_name": "train speed"},
        ),
        "period": (
            "period",
            np.asarray(res.periods_s, np.float64),
            {"units": "s", "long_name": "fundamental lateral period of the bridge T1"},
        ),
        "measure": ("measure", np.array(res.measures, dtype=str), {"long_name": "measure name"}),
        "unit": (
            "measure",
            np.array([res.units.get(m, "") for m in res.measures], dtype=str),
            {"long_name": "unit of the measure (of measure_value)"},
        ),
    }
    for name, (values, unit, _integer) in _record_columns(res).items():
        meta_attrs = {"long_name": _RECORD_LONG_NAMES.get(name, f"record {name}")}
        if unit is not None:
            meta_attrs["units"] = unit
        coords[name] = ("record", values, meta_attrs)

    messages = np.full(res.shape, "", dtype=object)
    for key, text in res.messages.items():
        messages[key] = text
    data: dict[str, Any] = {
        "limit_pga_g": (
            case_dims,
            np.asarray(res.limit_pga_g, np.float64),
            {
                "units": "g",
                "long_name": "limit PGA: the largest record PGA found safe (done); the search's "
                "upper bound, a lower bound of the limit (censored); NaN otherwise",
            },
        ),
        "bracket_upper_pga_g": (
            case_dims,
            bracket_upper_pga_g(res),
            {
                "units": "g",
                "long_name": "smallest record PGA found unsafe: the upper end of the search's "
                "bracket, whose lower end is limit_pga_g (NaN when no run was unsafe)",
            },
        ),
        "state": (
            case_dims,
            np.asarray(res.state, np.int8),
            {
                "long_name": "case state",
                "flag_values": np.array(STATE_FLAG_VALUES, dtype=np.int8),
                "flag_meanings": " ".join(names[v] for v in STATE_FLAG_VALUES),
            },
        ),
        "measure_value": (
            case_dims + ("measure",),
            np.asarray(res.measure_values, np.float64),
            {
                "long_name": "the measures of the limit-state track-surface motion",
                "units_coordinate": "unit",
                "comment": "the unit of each measure is the unit coordinate on the measure dim",
            },
        ),
        "max_qp_at_limit": (
            case_dims,
            np.asarray(res.max_qp_at_limit, np.float64),
            {"units": "1", "long_name": "max derailment coefficient Q/P of the run at the limit"},
        ),
        "n_evaluations": (
            case_dims,
            np.asarray(res.n_evaluations, np.int16),
            {"units": "1", "long_name": "model runs of the case's limit search"},
        ),
        "wall_s": (
            case_dims,
            np.asarray(res.wall_s, np.float64),
            {"units": "s", "long_name": "wall time of the case"},
        ),
        "message": (
            case_dims,
            _strings(messages),
            {"long_name": "failure message (failed cases) or note, else empty"},
        ),
    }
    if res.limit_mode is not None:
        data["limit_mode"] = (
            case_dims,
            _strings(res.limit_mode),
            {
                "long_name": "how the criterion fired in the smallest unsafe run above the limit: "
                "wheel_lift, flange_climb, lateral_force, unloading, wheelset_force, or diverged "
                "(the run diverged, counted unsafe: search.on_diverged); empty when unknown",
            },
        )
    data["limit_mode_time_s"] = (
        case_dims,
        limit_mode_time_s(res),
        {
            "units": "s",
            "long_name": "record time of the first exceedance in the smallest unsafe run above "
            "the limit (diverged: the time the run diverged); NaN when unknown",
        },
    )
    realization_arrays = (
        res.realization_limit_pga_g,
        res.realization_state,
        res.realization_measures,
        res.realization_chosen,
    )
    if res.realizations > 1 and all(a is not None for a in realization_arrays):
        lim, st, meas, chosen = realization_arrays
        assert lim is not None and st is not None and meas is not None and chosen is not None
        rdims = case_dims + ("realization",)
        coords["realization"] = (
            "realization",
            np.arange(res.realizations, dtype=np.int64),
            {"long_name": "irregularity / entry-phase realization"},
        )
        data["realization_limit_pga_g"] = (
            rdims,
            np.asarray(lim, np.float64),
            {"units": "g", "long_name": "every realization's limit PGA"},
        )
        data["realization_state"] = (
            rdims,
            np.asarray(st, np.int8),
            {
                "long_name": "every realization's state",
                "flag_values": np.array(STATE_FLAG_VALUES, dtype=np.int8),
                "flag_meanings": " ".join(names[v] for v in STATE_FLAG_VALUES),
            },
        )
        data["realization_measure_value"] = (
            rdims + ("measure",),
            np.asarray(meas, np.float64),
            {
                "long_name": "every realization's limit-state measures",
                "units_coordinate": "unit",
                "comment": "the unit of each measure is the unit coordinate on the measure dim",
            },
        )
        data["realization_chosen"] = (
            case_dims,
            np.asarray(chosen, np.int8),
            {
                "long_name": "the realization whose limit state the case's variables hold "
                "(-1: not finished)"
            },
        )
    attrs: dict[str, Any] = {
        "title": f"railquake study {res.name}",
        "study_name": res.name,
        "config_sha256": res.config_sha256,
        "rq_version": res.rq_version,
        "results_format": FORMAT_NAME,
        "results_format_version": int(res.format_version),
        "results_status": res.status,
        "created_at": res.created_at,
        "realizations": int(res.realizations),
        "source_file": str(res.path),
        "exported_by": f"rq {__version__}",
        "study_yaml": res.study_yaml,
    }
    return xr.Dataset(data_vars=data, coords=coords, attrs=attrs)


def write_netcdf(res: StudyResults, path: str | os.PathLike[str]) -> Path:
    """Write :func:`to_dataset` as netCDF-4 (``engine="h5netcdf"``); returns the path."""
    ds = to_dataset(res)
    encoding = {
        name: {"zlib": True, "complevel": 4}
        for name, var in ds.data_vars.items()
        if var.dtype.kind == "f" and var.ndim >= 4
    }

    def write(tmp: Path) -> None:
        ds.to_netcdf(tmp, engine="h5netcdf", encoding=encoding)

    return write_atomically(Path(path), write)


def measure_column(measure: str, unit: str) -> str:
    """The CSV column of a measure: its name and unit, ``PA_g``, ``PV_m/s`` (``1`` → none)."""
    return f"{measure}_{unit}" if unit and unit != "1" else measure


def _cell(value: Any) -> Any:
    """A CSV cell: floats round-trip exactly (repr), NaN is an empty cell."""
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return repr(x) if math.isfinite(x) else ""
    if isinstance(value, (np.integer,)):
        return int(value)
    return value


def _rows_writer(header: Sequence[str], rows: Any) -> Any:
    """A ``write(tmp)`` of a CSV file of ``header`` and ``rows`` (for write_all_atomically)."""

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh, lineterminator="\n")
            writer.writerow(header)
            for row in rows:
                writer.writerow([_cell(v) for v in row])

    return write


def csv_files(res: StudyResults) -> tuple[str, ...]:
    """The file names :func:`write_csv` writes for ``res``."""
    names: tuple[str, ...] = (CASES_CSV, RECORDS_CSV)
    if res.realizations > 1 and res.realization_limit_pga_g is not None:
        names += (REALIZATIONS_CSV,)
    return names


def write_csv(res: StudyResults, folder: str | os.PathLike[str]) -> list[Path]:
    """Write ``cases.csv``, ``records.csv`` (and ``realizations.csv`` with K > 1 realizations)
    into ``folder`` (created if needed; a ``realizations.csv`` already there is removed when
    the study has none); returns the paths. Columns: docs/results-format.md."""
    out = Path(folder)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_error(out, exc) from None
    names = _state_names()
    ids = res.record_ids
    mcols = [measure_column(m, res.units.get(m, "")) for m in res.measures]
    upper = bracket_upper_pga_g(res)
    mode = res.limit_mode
    mode_time = limit_mode_time_s(res)
    header = [
        "record",
        "speed_kmh",
        "period_s",
        "state",
        "limit_pga_g",
        "bracket_upper_pga_g",
        "max_qp_at_limit",
        "limit_mode",
        "limit_mode_time_s",
        "n_evaluations",
        "wall_s",
        *mcols,
        "message",
    ]
    n_rec, n_v, n_t = res.shape

    def case_rows() -> Any:
        for i in range(n_rec):
            for j in range(n_v):
                for k in range(n_t):
                    yield [
                        ids[i],
                        float(res.speeds_kmh[j]),
                        float(res.periods_s[k]),
                        names.get(int(res.state[i, j, k]), str(int(res.state[i, j, k]))),
                        res.limit_pga_g[i, j, k],
                        upper[i, j, k],
                        res.max_qp_at_limit[i, j, k],
                        "" if mode is None else str(mode[i, j, k]),
                        mode_time[i, j, k],
                        int(res.n_evaluations[i, j, k]),
                        res.wall_s[i, j, k],
                        *res.measure_values[i, j, k, :],
                        res.messages.get((i, j, k), ""),
                    ]

    files: list[tuple[Path, Any]] = [(out / CASES_CSV, _rows_writer(header, case_rows()))]

    cols = _record_columns(res)
    rec_header = ["record", *cols]

    def record_cell(values: NDArray[Any], integer: bool, i: int) -> Any:
        v = values[i]
        if integer and isinstance(v, (float, np.floating)):
            return int(v) if math.isfinite(float(v)) else ""
        return v

    def record_rows() -> Any:
        for i in range(n_rec):
            yield [
                ids[i],
                *(record_cell(values, integer, i) for values, _, integer in cols.values()),
            ]

    files.append((out / RECORDS_CSV, _rows_writer(rec_header, record_rows())))

    lim, st, meas, chosen = (
        res.realization_limit_pga_g,
        res.realization_state,
        res.realization_measures,
        res.realization_chosen,
    )
    if res.realizations > 1 and lim is not None and st is not None and meas is not None:
        r_header = [
            "record",
            "speed_kmh",
            "period_s",
            "realization",
            "chosen",
            "state",
            "limit_pga_g",
            *mcols,
        ]

        def realization_rows() -> Any:
            for i in range(n_rec):
                for j in range(n_v):
                    for k in range(n_t):
                        for r in range(res.realizations):
                            s = int(st[i, j, k, r])
                            yield [
                                ids[i],
                                float(res.speeds_kmh[j]),
                                float(res.periods_s[k]),
                                r,
                                int(chosen is not None and int(chosen[i, j, k]) == r),
                                names.get(s, str(s)),
                                lim[i, j, k, r],
                                *meas[i, j, k, r, :],
                            ]

        files.append((out / REALIZATIONS_CSV, _rows_writer(r_header, realization_rows())))
    # all written beside their names, then renamed into place together (files.py)
    written = write_all_atomically(files)
    if len(files) == 2 and (out / REALIZATIONS_CSV).exists():
        (out / REALIZATIONS_CSV).unlink()  # another study's: the folder holds this one only
    return written
