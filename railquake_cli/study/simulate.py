"""Set up and run one case for ``rq simulate`` (study file or defaults plus options)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from railquake_cli.errors import ParameterError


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
) -> tuple[Any, Any, dict[str, Any]]:
    """Return (PreparedCase, RunResult, meta) of one run."""
    from railquake_cli.model.params import ModelParams
    from railquake_cli.model.run import prepare_case
    from railquake_cli.records import load_record

    params = ModelParams()
    window_cfg = None
    base_dir = None
    if study_path:
        from railquake_cli.study.config import load_study

        study = load_study(study_path, resolve_records=False)
        params = study.params
        window_cfg = study.config.window
        base_dir = str(study.path.parent)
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
    if study_path and "/" not in record_name and not record_name.lower().endswith(".at2"):
        # a bare ID: one of the study's own records
        resolved = load_study(study_path)
        for r in resolved.records:
            if r.meta.id == record_name:
                from railquake_cli.records import open_source

                rec = open_source(r.source, catalogue=r.catalogue, base_dir=r.base_dir).load(
                    record_name
                )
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
    total = (acc.size - 1) * dt
    if window_start_s is None:
        from railquake_cli.study.config import WindowConfig
        from railquake_cli.study.engine import criterion_window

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
    case = prepare_case(params, acc, dt, speed_kmh, period_s, (t0, t1))
    result = case.run(pga_g, stop_on_exceed=stop_on_exceed, histories=histories)
    meta = {
        "record": f"{rec.meta.source}/{rec.meta.id}",
        "speed_kmh": float(speed_kmh),
        "period_s": float(period_s),
        "pga_g": float(pga_g),
        "window_s": (float(t0), float(t1)),
        "dt_s": case.dt_s,
        "cars": params.train.cars,
    }
    return case, result, meta
