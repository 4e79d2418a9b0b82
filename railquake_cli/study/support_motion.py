"""Each support's ground motion of one case of a study with a spatially varying input
(``rq track --support``).

The motions are not stored in the results file as arrays: they are a deterministic function of
the stored study (its ``ground.spatial`` input with its seed), the record (whose content hash the
file keeps) and the case's bridge, so they are rebuilt here exactly as the run built them, then
scaled to the case's limit amplitude (every support by the reference support's factor).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import ResultsError

if TYPE_CHECKING:
    from railquake_cli.results import StudyResults


@dataclass(frozen=True)
class SupportMotion:
    """One support's ground motion at a case's limit amplitude."""

    support: int
    n_supports: int
    reference: int
    x_m: float
    """The support's position along the bridge [m] (the abutment of the train's entry at 0)."""
    delay_s: float
    """The wave's delay behind the reference support [s]."""
    t0_s: float
    """Record time of the first sample [s] (≤ 0: supports the wave reaches first move earlier)."""
    dt_s: float
    accel_mps2: NDArray[np.float64]
    velocity_mps: NDArray[np.float64]
    displacement_m: NDArray[np.float64]
    limit_pga_g: float


def case_support_motion(
    res: StudyResults, record_id: str, speed_kmh: float, period_s: float, support: int
) -> SupportMotion:
    """Support ``support``'s ground motion (acceleration, velocity, displacement from its first
    sample) of the case at its limit amplitude. Raises ResultsError (exit 2) naming the results
    file when the study's input is uniform, the case has no limit state, the support does not
    exist or the record's content changed since the run."""
    from railquake_cli.model.track_record import ground_velocity_displacement
    from railquake_cli.records import load_record
    from railquake_cli.results.schema import CASE_DONE, STATE_NAMES
    from railquake_cli.study.plan import build_tasks
    from railquake_cli.study.stored import stored_study

    i, j, k = res.case_index(record_id, speed_kmh, period_s)
    study = stored_study(res)
    if study is None:
        raise ResultsError(f"{res.path}: holds no study configuration to rebuild the motions from")
    if study.config.ground.spatial.uniform:
        raise ResultsError(
            f"{res.path}: the study's ground motion is uniform (every support moves as record "
            f"{record_id}); --support applies to a study with ground.spatial"
        )
    given = study.config.ground.spatial.support_records
    if given is not None:
        raise ResultsError(
            f"{res.path}: the supports' motions of this study are its given records "
            f"(ground.spatial.support_records: {given}, folder {record_id}/), not generated"
        )
    state = int(res.state[i, j, k])
    if state != CASE_DONE:
        raise ResultsError(
            f"{res.path}: case {record_id} at {speed_kmh:g} km/h, {period_s:g} s is "
            f"{STATE_NAMES.get(state, str(state))}: it has no limit state"
        )
    meta = res.records[i]
    rec = load_record(meta.path if meta.path else f"{meta.source}/{meta.id}")
    stored_hash = res.record_sha256[i] if res.record_sha256 else ""
    if stored_hash and rec.content_sha256 != stored_hash:
        raise ResultsError(
            f"{res.path}: record {record_id} ({meta.path or meta.source}) is not the one the "
            "study ran (its content hash differs)"
        )
    task = build_tasks(study, [rec])[(0, j, k)]
    doc = res.ground_spatial_doc or {}
    if "window" not in doc:  # made before the window could follow the train: it did not
        task = dataclasses.replace(
            task, spatial=dataclasses.replace(task.spatial, window="reference")
        )
    chosen = 0
    if res.realizations > 1 and res.realization_chosen is not None:
        chosen = int(res.realization_chosen[i, j, k])
    case = task.prepare(max(chosen, 0))
    motions = case.support_motions
    assert motions is not None  # a non-uniform input
    n = motions.accel.shape[0]
    if not 0 <= support < n:
        raise ResultsError(
            f"{res.path}: case {record_id} at {speed_kmh:g} km/h, {period_s:g} s has supports "
            f"0 … {n - 1} (abutments 0 and {n - 1}); got --support {support}"
        )
    limit = float(res.limit_pga_g[i, j, k])
    # the motions are for a unit PGA of the record [m/s² per g]: scaled as the search scaled them
    accel = np.ascontiguousarray(motions.accel[support] * limit)
    vel, disp = ground_velocity_displacement(accel, motions.dt_s)
    return SupportMotion(
        support=support,
        n_supports=n,
        reference=int(motions.reference),
        x_m=float(case.bridge.support_x_m[support]),
        delay_s=float(motions.delays_s[support]),
        t0_s=float(motions.t0_s),
        dt_s=float(motions.dt_s),
        accel_mps2=accel,
        velocity_mps=vel,
        displacement_m=disp,
        limit_pga_g=limit,
    )


def write_support_motion(
    motion: SupportMotion,
    res_name: str,
    record_id: str,
    speed_kmh: float,
    period_s: float,
    output: str | Path,
    velocity_out: str | Path | None = None,
    displacement_out: str | Path | None = None,
) -> dict[str, str]:
    """Write the support's acceleration (AT2, g), and on request its velocity (VT2, cm/s) and
    displacement (DT2, cm), all together (a failure leaves every existing file as it was).
    The files' first sample is at record time ``motion.t0_s``, which their title states."""
    from railquake_cli import G_MPS2
    from railquake_cli.files import text_writer, write_all_atomically
    from railquake_cli.records import peer_series_text

    title = (
        f"railquake support {motion.support} of {motion.n_supports} ground lateral acceleration "
        f"(x = {motion.x_m:g} m, wave delay {motion.delay_s:+.4f} s behind support "
        f"{motion.reference}, first sample at record time {motion.t0_s:+.4f} s), study "
        f"{res_name}, record {record_id}, {speed_kmh:g} km/h, T1 {period_s:g} s, limit PGA "
        f"{motion.limit_pga_g:.6g} g"
    )
    series = [
        (output, "acceleration", motion.accel_mps2 / G_MPS2),
        (velocity_out, "velocity", motion.velocity_mps * 100.0),
        (displacement_out, "displacement", motion.displacement_m * 100.0),
    ]
    texts = []
    written: dict[str, str] = {}
    for target, kind, values in series:
        if target is None:
            continue
        title_k = title.replace("lateral acceleration", f"lateral {kind}", 1)
        texts.append(
            (Path(target), peer_series_text(values, motion.dt_s, kind, title_k, str(target)))
        )
        written[kind] = str(target)
    write_all_atomically([(p, text_writer(text)) for p, text in texts])
    return written
