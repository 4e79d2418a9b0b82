"""Track-surface records a designer hands to ``rq check``: an AT2 or a two-column CSV
acceleration, and the matching PEER velocity (VT2) and displacement (DT2) files.

Unlike the rest of this layer, these return SI units, as ``rq check`` measures them:
acceleration [m/s²], velocity [m/s], displacement [m]. RecordError (exit 2 at the CLI) names the
file and line of what does not parse; InputError a missing or contradictory unit.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from railquake_cli.errors import InputError, RecordError

if TYPE_CHECKING:
    from railquake_cli.records.at2 import SeriesKind


def read_time_accel_csv(path: Path, units: str) -> tuple[Any, float]:
    """A two-column CSV (time [s], acceleration) -> (accel [m/s²], dt [s]).

    A first line that is not numeric is a header; ``#`` starts a comment. The time step must be
    uniform (within 1e-6 relative); RecordError names the file and line otherwise.
    """
    import numpy as np

    from railquake_cli import G_MPS2

    times: list[float] = []
    values: list[float] = []
    first = True
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordError(f"{path}: cannot be read ({exc})") from None
    for n, raw in enumerate(lines, start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = [p.strip() for p in line.replace(";", ",").split(",")]
        if len(parts) == 1:
            parts = line.split()
        header_allowed, first = first, False
        try:
            t, a = (float(parts[0]), float(parts[1])) if len(parts) >= 2 else (None, None)
        except ValueError:
            if header_allowed:  # the first line may name the columns
                continue
            raise RecordError(
                f"{path}:{n}: {raw.strip()!r} is not two numbers; expected 'time, acceleration'"
            ) from None
        if t is None or a is None or len(parts) != 2:
            raise RecordError(
                f"{path}:{n}: expected two columns 'time [s], acceleration'; got {raw.strip()!r}"
            )
        if not (math.isfinite(t) and math.isfinite(a)):
            raise RecordError(f"{path}:{n}: non-finite value in {raw.strip()!r}")
        times.append(t)
        values.append(a)
    if len(times) < 2:
        raise RecordError(f"{path}: fewer than two samples; expected 'time, acceleration' rows")
    t_arr = np.asarray(times)
    steps = np.diff(t_arr)
    dt = float(steps.mean())
    if dt <= 0 or np.max(np.abs(steps - dt)) > 1e-6 * dt:
        bad = int(np.argmax(np.abs(steps - dt))) + 2
        raise RecordError(
            f"{path}: the time column is not uniformly spaced (sample {bad}); expected a constant "
            "time step"
        )
    from railquake_cli.records.at2 import DT_BOUNDS_S, MAX_ABS_VALUE, MAX_NPTS

    # the bounds of a ground motion, as for AT2 files (docs/records.md, Bounds)
    if not DT_BOUNDS_S[0] <= dt <= DT_BOUNDS_S[1]:
        hint = " (is the time column in milliseconds?)" if dt > DT_BOUNDS_S[1] else ""
        raise RecordError(
            f"{path}: time step {dt:g} s, outside {DT_BOUNDS_S[0]:g} to {DT_BOUNDS_S[1]:g} s"
            f"{hint}; expected the time column in seconds"
        )
    if len(times) > MAX_NPTS:
        raise RecordError(f"{path}: {len(times)} samples, expected at most {MAX_NPTS}")
    accel = np.asarray(values, dtype=np.float64)
    limit_g = MAX_ABS_VALUE["acceleration"]
    limit = limit_g if units == "g" else limit_g * G_MPS2
    big = np.flatnonzero(np.abs(accel) > limit)
    if big.size:
        k = int(big[0])
        shown = "g" if units == "g" else "m/s2"
        raise RecordError(
            f"{path}: sample {k + 1}: acceleration {accel[k]:g} {shown} is beyond ±{limit:g} "
            f"{shown} (±{limit_g:g} g); expected a ground motion's acceleration (is it in "
            "cm/s2? give it in g or m/s2 with --units)"
        )
    if units == "g":
        accel = accel * G_MPS2
    return accel, dt


def check_measurable(accel: Any, dt_s: float, period_s: float, where: str) -> None:
    """RecordError naming ``where`` when a record cannot be measured at T1 = ``period_s``: all
    its samples are zero (every measure would be 0 and pass any check), or it lasts less than
    one period (its spectral values at T1 would be those of a pulse, not of a response)."""
    import numpy as np

    a = np.asarray(accel)
    if a.size < 2:
        return  # too few samples to measure at all: the measures say so themselves
    if not np.any(a):
        raise RecordError(f"{where}: all {a.size} samples are zero; expected a record of motion")
    duration = a.size * dt_s
    if duration < period_s:
        raise RecordError(
            f"{where}: lasts {duration:g} s, less than the period T1 = {period_s:g} s; expected "
            "a record at least one period long"
        )


def read_track_record(path_text: str, units: str | None) -> tuple[Any, float, str, str]:
    """(accel [m/s²], dt [s], description, AT2 title or "") of an AT2 or CSV record."""
    from railquake_cli import G_MPS2
    from railquake_cli.records.at2 import read_at2

    path = Path(path_text)
    if not path.is_file():
        raise RecordError(f"{path}: no such file")
    if path.suffix.lower() == ".csv":
        if units is None:
            raise InputError(
                f"{path}: a CSV record needs --units g or --units m/s2 for its acceleration column"
            )
        accel, dt = read_time_accel_csv(path, units)
        return accel, dt, f"{path} (CSV, {units})", ""
    if units not in (None, "g"):
        raise InputError(f"{path}: AT2 files are in g; --units {units} applies to CSV records only")
    rec = read_at2(path)
    if rec.npts < 2:
        raise RecordError(f"{path}: line 4: NPTS = {rec.npts}; expected at least 2 samples")
    return rec.accel_g * G_MPS2, float(rec.meta.dt_s), f"{path} (AT2, g)", rec.meta.title or ""


def read_velocity_displacement(
    velocity_path: str | None, displacement_path: str | None, npts: int, dt_s: float
) -> tuple[Any | None, Any | None]:
    """(velocity [m/s], displacement [m]) from PEER VT2 (cm/s) and DT2 (cm) files matching the
    acceleration record's samples, or (None, None) when neither is given."""
    import numpy as np

    from railquake_cli.records.at2 import read_peer_series

    if velocity_path is None and displacement_path is None:
        return None, None
    if velocity_path is None or displacement_path is None:
        raise InputError(
            "--velocity and --displacement go together: give both files (VT2 and DT2) or neither"
        )
    out = []
    pairs: tuple[tuple[str, SeriesKind], ...] = (
        (velocity_path, "velocity"),
        (displacement_path, "displacement"),
    )
    for path_text, kind in pairs:
        path = Path(path_text)
        if not path.is_file():
            raise RecordError(f"{path}: no such file")
        values, dt, _title = read_peer_series(path, kind)
        if values.size != npts or abs(dt - dt_s) > 1e-9 * dt_s:
            raise RecordError(
                f"{path}: {values.size} samples at DT = {dt:g} s; expected the acceleration "
                f"record's {npts} samples at DT = {dt_s:g} s"
            )
        out.append(np.asarray(values, dtype=np.float64) / 100.0)  # cm -> m
    return out[0], out[1]
