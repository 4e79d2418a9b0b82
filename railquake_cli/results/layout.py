"""A results file's layout: every group and dataset a study's file has, created empty and
filled case by case by :class:`~railquake_cli.results.writer.ResultsWriter`; the datasets a
case writes (:data:`CASE_DATASETS`, its state last) and, with realizations, theirs."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.results.schema import (
    CASE_PENDING,
    DIGEST_ATTR,
    HISTORY_COLUMNS,
    MESSAGE_BYTES,
    REALIZATION_TRACK_COMPONENTS,
    RECORD_FIELDS,
    RECORD_SHA256,
    SESSION_DTYPE,
    STATE_NAMES,
    TRACK_CHUNK,
    array_sha256,
    decode_text,
    safe_text,
)

CASE_FILTERS: dict[str, Any] = {
    "compression": "gzip",
    "compression_opts": 4,
    "shuffle": True,
    "fletcher32": True,
}
"""The HDF5 filters of every array over cases: gzip level 4 after byte shuffling, and a
fletcher32 checksum per chunk (what the readers check, results/integrity.py)."""


def record_columns(records: Sequence[Any]) -> dict[str, NDArray[Any]]:
    """The /records columns of RecordMeta-like objects (missing: "", -1 or NaN)."""
    import h5py

    columns: dict[str, NDArray[Any]] = {}
    for fname, kind in RECORD_FIELDS:
        values = [getattr(r, fname, None) for r in records]
        if kind is str:
            columns[fname] = np.array(
                ["" if v is None else safe_text(str(v)) for v in values], dtype=h5py.string_dtype()
            )
        elif kind is int:
            columns[fname] = np.array([-1 if v is None else int(v) for v in values], np.int64)
        else:
            columns[fname] = np.array([np.nan if v is None else float(v) for v in values])
    return columns


def create_layout(
    f: Any,
    columns: Mapping[str, NDArray[Any]],
    pga: NDArray[np.float64],
    speeds: NDArray[np.float64],
    periods: NDArray[np.float64],
    measure_names: list[str],
    measure_units: list[str],
    max_evaluations: int,
    realizations: int = 1,
    vertical: bool = False,
) -> None:
    """Create the axes, records, cases and provenance groups (every dataset, empty); with
    ``realizations`` > 1 also the per-realization datasets, with ``vertical`` the vertical track
    motion's."""
    import h5py

    record_ids = [decode_text(v) for v in columns["id"]]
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
    if RECORD_SHA256 in columns:
        ds = recs.create_dataset(RECORD_SHA256, data=columns[RECORD_SHA256])
        ds.attrs["long_name"] = "sha256 of the record's samples as loaded (dt_s, then accel_g)"
        ds.dims[0].attach_scale(rec_scale)
    if "vertical_id" in columns:
        ds = recs.create_dataset("vertical_id", data=columns["vertical_id"])
        ds.attrs["long_name"] = "the ID of the vertical component paired with the record"
        ds.dims[0].attach_scale(rec_scale)
    ds = recs.create_dataset("pga_g", data=np.asarray(pga, dtype=np.float64))
    ds.attrs["units"] = "g"
    ds.dims[0].attach_scale(rec_scale)
    # arrays written once, some of variable-length strings (which HDF5 filters cannot take):
    # each carries the sha256 of its contents; the case arrays below carry fletcher32 checksums
    for group in (axes, recs):
        for ds in group.values():
            ds.attrs[DIGEST_ATTR] = array_sha256(ds[...])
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
            **CASE_FILTERS,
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
        "flange_climb, lateral_force (Q/P), unloading (dP/P0), wheelset_force (H), diverged (the "
        "run diverged, counted unsafe: search.on_diverged)"
    )
    make("limit_mode_wheel", "S16", b"", None)
    make("limit_mode_time_s", np.float64, np.nan, "s")
    vertical_tracks = (
        (
            ("track_v_accel_mps2", "m/s^2", "vertical absolute acceleration"),
            ("track_v_velocity_mps", "m/s", "vertical absolute velocity"),
            ("track_v_displacement_m", "m", "vertical absolute displacement"),
        )
        if vertical
        else ()
    )
    for name, unit, what in (
        ("track_accel_mps2", "m/s^2", "absolute acceleration"),
        ("track_velocity_mps", "m/s", "absolute velocity"),
        ("track_displacement_m", "m", "absolute displacement"),
        ("track_rel_accel_mps2", "m/s^2", "acceleration relative to the ground"),
        ("track_rel_velocity_mps", "m/s", "velocity relative to the ground"),
        ("track_rel_displacement_m", "m", "displacement relative to the ground"),
        *vertical_tracks,
    ):
        ta = cases.create_dataset(
            name,
            shape=shape + (0,),
            maxshape=shape + (None,),
            dtype=np.float32,
            chunks=(1, 1, 1, TRACK_CHUNK),
            fillvalue=np.nan,
            **CASE_FILTERS,
        )
        for axis in range(3):
            ta.dims[axis].attach_scale(scales[axis])
        ta.attrs["units"] = unit
        side = "" if "vertical" in what else "lateral "
        ta.attrs["long_name"] = (
            f"limit-state track-surface {side}{what} over the whole record from its "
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
        rt = cases.create_dataset(
            "realization_track",
            shape=shape + kk + (len(REALIZATION_TRACK_COMPONENTS), 0),
            maxshape=shape + kk + (len(REALIZATION_TRACK_COMPONENTS), None),
            dtype=np.float32,
            chunks=(1, 1, 1, 1, 1, TRACK_CHUNK),
            fillvalue=np.nan,
            **CASE_FILTERS,
        )
        rt.attrs["components"] = np.array(REALIZATION_TRACK_COMPONENTS, dtype=h5py.string_dtype())
        rt.attrs["long_name"] = (
            "every realization's limit-state track motion (the components' histories, as the "
            "track_* datasets hold the chosen realization's); the first track_npts samples valid"
        )
    prov = f.create_group("provenance")
    prov.create_dataset(
        "sessions",
        shape=(0,),
        maxshape=(None,),
        dtype=SESSION_DTYPE,
        chunks=(16,),
        fletcher32=True,
    )


CASE_DATASETS = (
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
REALIZATION_DATASETS = (
    "realization_limit_pga_g",
    "realization_state",
    "realization_n_evaluations",
    "realization_measures",
    "realization_chosen",
)
