"""One case's limit-state track-surface record out of the results file, as PEER files
(``rq track``): the acceleration as AT2 (g), on request the velocity as VT2 (cm/s) and the
displacement as DT2 (cm).

The files' title starts with :data:`TRACK_TITLE_PREFIX`, by which ``rq check`` knows their
samples are already conditioned as the study measured them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from railquake_cli.errors import ResultsError
from railquake_cli.files import text_writer, write_all_atomically

if TYPE_CHECKING:
    from railquake_cli.records import SeriesKind
    from railquake_cli.results.reader import StudyResults

TRACK_TITLE_PREFIX = "railquake limit-state track-surface lateral acceleration"
"""How `rq track` starts an exported file's title: its samples are already conditioned."""


@dataclass(frozen=True)
class TrackExport:
    """The files :func:`export_track_record` wrote, and the case they hold."""

    path: Path
    """The AT2 file (acceleration, g)."""
    files: dict[str, str]
    """``acceleration`` (and ``velocity``, ``displacement`` when written): their paths."""
    index: tuple[int, int, int]
    """(record, speed, period) index of the case."""
    npts: int
    dt_s: float
    peak_g: float
    """The acceleration's peak [g]."""
    limit_pga_g: float
    max_qp_at_limit: float
    measures: dict[str, float]
    """The case's stored limit-state measures."""


def export_track_record(
    res: StudyResults,
    record_id: str,
    speed_kmh: float,
    period_s: float,
    output: str | Path,
    velocity_out: str | Path | None = None,
    displacement_out: str | Path | None = None,
    motion: str = "absolute",
) -> TrackExport:
    """Write the limit-state track-surface lateral motion of the case (``record_id``,
    ``speed_kmh``, ``period_s``) of ``res``: the acceleration to ``output`` (AT2, g), the
    velocity to ``velocity_out`` (VT2, cm/s) and the displacement to ``displacement_out`` (DT2,
    cm) when given. ``motion``: ``absolute`` (the track's motion) or ``relative`` (to the ground:
    the bridge's own deformation, format 3 files on).

    Raises ResultsError (exit 2 at the CLI) naming the file when the case is not in the study,
    has no limit state or holds no track motion.
    """
    import numpy as np

    from railquake_cli import G_MPS2
    from railquake_cli.records import peer_series_text
    from railquake_cli.results.schema import CASE_DONE, STATE_NAMES

    i, j, k = res.case_index(record_id, speed_kmh, period_s)
    state = int(res.state[i, j, k])
    if state != CASE_DONE:
        reason = {
            2: "safe up to the search's upper bound, so it has no limit state",
        }.get(state, "it has no limit state")
        msg = res.messages.get((i, j, k))
        raise ResultsError(
            f"{res.path}: case {record_id} at {speed_kmh:g} km/h, {period_s:g} s is "
            f"{STATE_NAMES.get(state, str(state))}: {reason}" + (f" ({msg})" if msg else "")
        )
    accel, vel, disp, dt = res.track_motion(i, j, k, motion)
    if accel.size == 0 or not math.isfinite(dt):
        raise ResultsError(
            f"{res.path}: case {record_id} at {speed_kmh:g} km/h, {period_s:g} s holds no "
            "track-surface acceleration"
        )
    title = (
        f"{TRACK_TITLE_PREFIX} ({'absolute' if motion == 'absolute' else 'relative to the ground'}"
        f", conditioned as measured), study {res.name}, "
        f"record {record_id}, {speed_kmh:g} km/h, T1 {period_s:g} s, "
        f"limit PGA {res.limit_pga_g[i, j, k]:.6g} g"
    )
    texts = [
        (Path(output), peer_series_text(accel / G_MPS2, dt, "acceleration", title, str(output)))
    ]
    written = {"acceleration": str(output)}
    targets: tuple[tuple[str | Path | None, SeriesKind, Any], ...] = (
        (velocity_out, "velocity", vel),
        (displacement_out, "displacement", disp),
    )
    for target, kind, values in targets:
        if target is None:
            continue
        if not bool(np.all(np.isfinite(values))):
            raise ResultsError(f"{res.path}: case {record_id} holds no track {kind}")
        title_k = title.replace("lateral acceleration", f"lateral {kind}", 1)
        texts.append(
            (Path(target), peer_series_text(values * 100.0, dt, kind, title_k, str(target)))
        )
        written[kind] = str(target)
    # every file written beside its name first, then all renamed into place: a failure (a full
    # disk) leaves each existing file as it was
    write_all_atomically([(p, text_writer(text)) for p, text in texts])
    path = Path(output)
    return TrackExport(
        path=path,
        files=written,
        index=(i, j, k),
        npts=int(accel.size),
        dt_s=dt,
        peak_g=float(abs(accel).max()) / G_MPS2,
        limit_pga_g=float(res.limit_pga_g[i, j, k]),
        max_qp_at_limit=float(res.max_qp_at_limit[i, j, k]),
        measures={m: float(res.measure_values[i, j, k, q]) for q, m in enumerate(res.measures)},
    )
