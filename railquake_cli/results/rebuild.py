"""Recovering a results file a killed run left open for writing: a clean copy of its finished
cases, written beside it and renamed over it atomically (:func:`rebuild`)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from railquake_cli.errors import ResultsError
from railquake_cli.files import beside
from railquake_cli.results.layout import CASE_DATASETS, REALIZATION_DATASETS, create_layout
from railquake_cli.results.lock import cover_before_rename
from railquake_cli.results.schema import (
    CASE_PENDING,
    RECORD_FIELDS,
    RECORD_SHA256,
    TRACK_DATASETS,
    TRACK_REL_DATASETS,
    TRACK_VERTICAL_DATASETS,
    decode_text,
    encode_fixed,
)


def rebuild(path: Path) -> None:
    """Copy a crashed (but SWMR-consistent) results file into a clean one and rename it over.

    Only cases whose ``state`` says finished are copied (a case being written at the kill may
    have some of its datasets written and its state still pending: it is dropped, to be rerun).
    """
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
        with contextlib.redirect_stderr(noise), beside(path) as (tmp,):
            _rebuild_into(path, tmp)  # beside the file, renamed over it when complete
            cover_before_rename(path, tmp)  # the new inode locked before it has the name
    finally:
        sys.unraisablehook = previous_hook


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
                    text = decode_text(src.attrs.get(key, b"")).strip("\x00")
                    dst.attrs.create(key, np.bytes_(encode_fixed(text, size)), dtype=f"S{size}")
                axes, scases = src["axes"], src["cases"]
                columns = {name: src["records"][name][:] for name, _ in RECORD_FIELDS}
                if RECORD_SHA256 in src["records"]:
                    columns[RECORD_SHA256] = src["records"][RECORD_SHA256][:]
                if "vertical_id" in src["records"]:
                    columns["vertical_id"] = src["records"]["vertical_id"][:]
                create_layout(
                    dst,
                    columns,
                    src["records"]["pga_g"][:],
                    axes["speed_kmh"][:],
                    axes["period_s"][:],
                    [decode_text(m) for m in axes["measure"][:]],
                    [decode_text(u) for u in axes["measure"].attrs["units"]],
                    int(scases["history"].shape[3]),
                    int(src.attrs.get("realizations", 1)),
                    vertical="track_v_accel_mps2" in scases,
                )
                dcases = dst["cases"]
                state = scases["state"][...]
                finished = state != CASE_PENDING
                n_track = int(scases["track_accel_mps2"].shape[3])
                tracks = [
                    n
                    for n in TRACK_DATASETS + TRACK_REL_DATASETS + TRACK_VERTICAL_DATASETS
                    if n in scases
                ]
                if n_track:
                    for name in tracks:
                        dcases[name].resize(n_track, axis=3)
                n_rt = (
                    int(scases["realization_track"].shape[5])
                    if "realization_track" in scases
                    else 0
                )
                if n_rt:
                    dcases["realization_track"].resize(n_rt, axis=5)
                for i in range(state.shape[0]):
                    if not finished[i].any():
                        continue
                    mask = finished[i]
                    names = CASE_DATASETS[:-1] + tuple(
                        n for n in REALIZATION_DATASETS if n in scases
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
                    if n_track or n_rt:
                        for j, k in zip(*np.nonzero(mask), strict=True):
                            for name in tracks if n_track else ():
                                dcases[name][i, j, k, :] = scases[name][i, j, k, :]
                            if n_rt:
                                dcases["realization_track"][i, j, k] = scases["realization_track"][
                                    i, j, k
                                ]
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
