"""Set up and run one case for ``rq simulate`` (study file or defaults plus options)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from railquake_cli.errors import ParameterError, RecordError


def simulate_one(
    study_path: str | None,
    record_name: str,
    speed_kmh: float,
    period_s: float,
    pga_g: float,
    cars: int | None = None,
    window_start_s: float | None = None,
    duration_s: float | None = None,
    kernel: str | None = None,
    stop_on_exceed: bool = False,
    histories: bool = True,
    vertical_name: str | None = None,
) -> tuple[Any, Any, dict[str, Any]]:
    """Return (PreparedCase, RunResult, meta) of one run. ``vertical_name`` names the vertical
    component of the record's recording (SOURCE/ID or an .AT2 path), scaled by the horizontal's
    factor; with a study whose ``ground.vertical`` is ``record`` and a bare record ID, the
    study's paired vertical is used when none is named."""
    from railquake_cli.model.params import ModelParams
    from railquake_cli.model.run import prepare_case
    from railquake_cli.records import load_record
    from railquake_cli.study.config import PERIOD_BOUNDS_S, SPEED_BOUNDS_KMH

    for option, value, (lo, hi), unit in (
        ("--speed", speed_kmh, SPEED_BOUNDS_KMH, "km/h"),
        ("--period", period_s, PERIOD_BOUNDS_S, "s"),
    ):
        if not (np.isfinite(value) and lo <= value <= hi):
            raise ParameterError(
                f"{option} {value:g}: outside {lo:g} to {hi:g} {unit}; expected a value in that "
                "range (docs/config.md, Bounds)"
            )
    if not (np.isfinite(pga_g) and 0 <= pga_g <= 20):
        raise ParameterError(f"--pga {pga_g:g}: expected a PGA from 0 to 20 g")

    params = ModelParams()
    window_cfg = None
    base_dir = None
    spatial_cfg = None
    if study_path:
        from railquake_cli.study.config import load_study

        study = load_study(study_path, resolve_records=False)
        params = study.params
        window_cfg = study.config.window
        base_dir = str(study.path.parent)
        if not study.config.ground.spatial.uniform:
            spatial_cfg = study.config.ground.spatial
    if cars is not None:
        params = dataclasses.replace(params, train=params.train.with_overrides({"cars": cars}))
    if kernel is not None:
        params = dataclasses.replace(
            params, solver=params.solver.with_overrides({"kernel": kernel})
        )
    if window_cfg is not None and window_cfg.preroll_s is not None:
        params = dataclasses.replace(
            params, solver=params.solver.with_overrides({"preroll_s": window_cfg.preroll_s})
        )
    rec = None
    vertical = None
    support_files = None
    if study_path and "/" not in record_name and not record_name.lower().endswith(".at2"):
        # a bare ID: one of the study's own records
        resolved = load_study(study_path)
        for r in resolved.records:
            if r.meta.id == record_name:
                from railquake_cli.records import open_source

                src = open_source(r.source, catalogue=r.catalogue, base_dir=r.base_dir)
                rec = src.load(record_name)
                if vertical_name is None and r.vertical_id is not None:
                    vertical = src.load(r.vertical_id)
                support_files = r.support_files
                break
        if rec is None:
            ids = ", ".join(r.meta.id for r in resolved.records[:8])
            raise ParameterError(
                f"--record {record_name}: not a record of {study_path} (its records: {ids}"
                f"{', ...' if len(resolved.records) > 8 else ''}); or give SOURCE/ID or an .AT2 path"
            )
    if rec is None:
        rec = load_record(record_name, base_dir=base_dir) if base_dir else load_record(record_name)
    acc = np.asarray(rec.accel_g, dtype=float)
    dt = rec.meta.dt_s
    where = rec.meta.path or record_name
    if vertical_name is not None:
        vertical = (
            load_record(vertical_name, base_dir=base_dir)
            if base_dir
            else load_record(vertical_name)
        )
    if vertical is not None and not np.isclose(vertical.meta.dt_s, dt, rtol=1e-9, atol=0.0):
        raise RecordError(
            f"--vertical {vertical.meta.path or vertical_name}: dt = {vertical.meta.dt_s} s, the "
            f"record's is {dt} s; expected the vertical of the same recording, at the same step"
        )
    if acc.size < 2:
        raise RecordError(f"{where}: NPTS = {acc.size}; expected at least 2 samples")
    if not np.any(acc):
        raise RecordError(
            f"{where}: all {acc.size} samples are zero; expected a ground motion (one that can "
            "be scaled to --pga)"
        )
    total = (acc.size - 1) * dt
    if window_start_s is None:
        from railquake_cli.study.config import WindowConfig
        from railquake_cli.study.plan import criterion_window

        w = window_cfg if window_cfg is not None else WindowConfig()
        if duration_s is not None and w.start_s is not None:
            w = w.model_copy(update={"start_s": None, "duration_s": None})
        t0, t1 = criterion_window(acc, dt, w, duration_s)
    else:
        t0 = window_start_s
        t1 = total if duration_s is None else t0 + duration_s
    if t1 > total + 1e-9:
        raise ParameterError(
            f"window: ends at {t1:.3f} s, after the end of record {rec.meta.id} ({total:.3f} s)"
        )
    spatial = None
    supports = None
    if spatial_cfg is not None:
        from railquake_cli.model.spatial_input import SpatialInput

        given = spatial_cfg.support_records is not None
        if given:
            if support_files is None:
                raise ParameterError(
                    f"--record {record_name}: {study_path} gives its supports' motions "
                    "(ground.spatial.support_records); expected the ID of one of its records"
                )
            from railquake_cli.study.ground import support_accelerations

            supports = support_accelerations(
                rec, support_files, SpatialInput.reference_support(len(support_files) - 1), where
            )
        spatial = spatial_cfg.spatial_input()
    case = prepare_case(
        params,
        acc,
        dt,
        speed_kmh,
        period_s,
        (t0, t1),
        vertical_accel_g=None if vertical is None else np.asarray(vertical.accel_g, dtype=float),
        spatial=spatial,
        support_accel_g=supports,
    )
    t0, t1 = case.window_s
    result = case.run(pga_g, stop_on_exceed=stop_on_exceed, histories=histories)
    meta = {
        "record": f"{rec.meta.source}/{rec.meta.id}",
        "speed_kmh": float(speed_kmh),
        "period_s": float(period_s),
        "pga_g": float(pga_g),
        "window_s": (float(t0), float(t1)),
        "dt_s": case.dt_s,
        "cars": params.train.cars,
        "vertical": None if vertical is None else f"{vertical.meta.source}/{vertical.meta.id}",
        "vertical_pga_g": (
            None if vertical is None else float(pga_g * vertical.pga_g / max(rec.pga_g, 1e-300))
        ),
        "ground_spatial": None if spatial_cfg is None else spatial_cfg.model_dump(mode="json"),
    }
    return case, result, meta


MAX_MODES = ("wheel_lift", "flange_climb", "lateral_force")
"""What the maximum Q/P of a run is made of (``rq simulate``'s ``mode_of_max``)."""


def mode_of_max(result: Any, flange_clearance_m: float) -> dict[str, Any]:
    """Classify a run's maximum Q/P (issue 10): ``wheel_lift`` (the wheel had lifted, P < the
    lifted-wheel load, while pushing outward: Q/P = QP_LIFTED), ``flange_climb`` (the wheel's
    flange was in contact with its rail, |Δy| beyond the clearance toward that wheel) or
    ``lateral_force`` (tread forces only: creep and the cone's normal-force component).

    Needs the run's histories for the flange test (the wheel–rail displacement at the history
    sample nearest the time of the maximum); without them the mode is ``None`` unless lifted.
    Returns ``{"mode_of_max", "flange_contact_at_max", "wheel_rail_dy_at_max_m"}``."""
    from railquake_cli.model.contact import QP_LIFTED

    out: dict[str, Any] = {
        "mode_of_max": None,
        "flange_contact_at_max": None,
        "wheel_rail_dy_at_max_m": None,
    }
    name = str(result.wheel_of_max)
    hist = result.histories
    if hist is not None and "/" in name and hist.get("wheel_rail_dy_m") is not None:
        car_s, ws_s, side = name.split("/")
        column = (int(car_s.removeprefix("car")) - 1) * 4 + int(ws_s.removeprefix("ws")) - 1
        times = np.asarray(hist["time_s"], dtype=float)
        dy_all = np.asarray(hist["wheel_rail_dy_m"], dtype=float)
        if times.size and 0 <= column < dy_all.shape[1]:
            k = int(np.argmin(np.abs(times - float(result.time_of_max_s))))
            dy = float(dy_all[k, column])
            outward = dy if side == "L" else -dy  # y to the left: the left wheel flanges at +Δy
            out["wheel_rail_dy_at_max_m"] = dy
            out["flange_contact_at_max"] = bool(outward > flange_clearance_m)
    if result.max_qp >= QP_LIFTED:
        out["mode_of_max"] = "wheel_lift"
    elif out["flange_contact_at_max"] is not None:
        out["mode_of_max"] = "flange_climb" if out["flange_contact_at_max"] else "lateral_force"
    return out
