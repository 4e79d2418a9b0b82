"""Benchmarks of the study engine (docs/performance.md, "Study engine").

:func:`overhead` times the parts of a few cases of a study in this process: the set-up
(``prepare_case``), every model run (the kernel's own wall time ``RunResult.wall_s`` and the
whole ``PreparedCase.run`` call), the search bookkeeping, the conditioning + 15 measures, and the
results-file write. :func:`methods` runs the same cases with bisection and with Illinois (same
``steps``, so the same final bracket width) and reports evaluations per case and wall times.
Both return plain dicts (JSON-ready); nothing is printed here::

    python -c "import json; from railquake_cli.study.bench import overhead; \
               print(json.dumps(overhead('configs/example.yaml', 6), indent=2))"
"""

from __future__ import annotations

import dataclasses
import math
import platform
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np


def _tasks(study_path: str, n_cases: int, method: str | None = None) -> list[Any]:
    from railquake_cli.study.config import load_study
    from railquake_cli.study.engine import _load_records, build_tasks, task_order

    study = load_study(study_path)
    tasks = build_tasks(study, _load_records(study))
    order = task_order(study.shape)
    picked = [tasks[idx] for idx in order[:: max(1, len(order) // n_cases)][:n_cases]]
    if method is not None:
        picked = [
            dataclasses.replace(
                t,
                settings=dataclasses.replace(t.settings, method=method),
                stop_on_exceed=method == "bisection",
            )
            for t in picked
        ]
    return picked


def overhead(study_path: str, n_cases: int = 6) -> dict[str, Any]:
    """Where the time of a case goes (one process, no pool)."""
    from railquake_cli.measures import MEASURE_NAMES, MEASURE_UNITS, intensity_measures
    from railquake_cli.study.engine import condition_motion, run_case
    from railquake_cli.study.results import ResultsWriter
    from railquake_cli.study.search import find_limit

    tasks = _tasks(study_path, n_cases)
    run_case(tasks[0])  # warm-up: numba cache load, lru caches
    totals = dict(case_s=0.0, prepare_s=0.0, kernel_s=0.0, run_call_s=0.0, measures_s=0.0)
    evaluations = 0
    results = []
    for task in tasks:
        t0 = time.perf_counter()
        case = task.prepare()
        t1 = time.perf_counter()
        kernel = [0.0]
        call = [0.0]

        def evaluate(
            pga: float,
            case: Any = case,
            stop: bool = task.stop_on_exceed,
            call: list[float] = call,
            kernel: list[float] = kernel,
        ) -> tuple[bool, float, Any]:
            c0 = time.perf_counter()
            run = case.run(pga, stop_on_exceed=stop)
            call[0] += time.perf_counter() - c0
            kernel[0] += run.wall_s
            return run.criterion_exceeded, run.max_qp, run

        outcome = find_limit(evaluate, task.settings)
        t2 = time.perf_counter()
        run = outcome.payload
        tr = case.track_record(run)
        (accel, vel, disp), dt = condition_motion(
            (tr.accel_mps2, tr.velocity_mps, tr.displacement_m), tr.dt_s, task.conditioning
        )
        intensity_measures(
            accel, dt, task.period_s, task.measure_options, velocity_mps=vel, displacement_m=disp
        )
        t3 = time.perf_counter()
        totals["case_s"] += t3 - t0
        totals["prepare_s"] += t1 - t0
        totals["kernel_s"] += kernel[0]
        totals["run_call_s"] += call[0]
        totals["measures_s"] += t3 - t2
        evaluations += outcome.n_evaluations
        results.append(run_case(task))
    # the writer: one file, every case written and flushed as rq run does
    with tempfile.TemporaryDirectory() as tmp:
        from railquake_cli.records import RecordMeta

        metas = [
            RecordMeta(id=f"r{i}", source="bench", dt_s=0.01, npts=10) for i in range(len(results))
        ]
        w = ResultsWriter.create(
            Path(tmp) / "bench.h5",
            "bench",
            metas,
            [300.0],
            [0.7],
            MEASURE_NAMES,
            MEASURE_UNITS,
            "",
            "0" * 64,
            max_evaluations=tasks[0].settings.max_evaluations,
        )
        t0 = time.perf_counter()
        for n, (_, res) in enumerate(results):
            w.write_case(n, 0, 0, res)
        write_s = time.perf_counter() - t0
        w.close()
    k = totals["kernel_s"]
    search_s = totals["case_s"] - totals["prepare_s"] - totals["run_call_s"] - totals["measures_s"]
    per_case_extra = totals["case_s"] - k + write_s
    return {
        "study": study_path,
        "cases": len(tasks),
        "evaluations": evaluations,
        "case_s": totals["case_s"],
        "kernel_s": k,
        "prepare_s": totals["prepare_s"],
        "run_call_overhead_s": totals["run_call_s"] - k,
        "search_bookkeeping_s": search_s,
        "measures_s": totals["measures_s"],
        "write_s": write_s,
        "per_evaluation_overhead": (totals["run_call_s"] - k + search_s) / k,
        "engine_overhead": per_case_extra / k,
        "machine": f"{platform.node()} {platform.processor() or platform.machine()}",
    }


def methods(study_path: str, n_cases: int = 8) -> dict[str, Any]:
    """Bisection vs Illinois on the same cases and final bracket width."""
    from railquake_cli.study.engine import run_case
    from railquake_cli.study.results import CASE_CENSORED, CASE_DONE

    out: dict[str, Any] = {"study": study_path}
    limits: dict[str, list[float]] = {}
    for method in ("bisection", "illinois"):
        tasks = _tasks(study_path, n_cases, method)
        run_case(tasks[0])
        t0 = time.perf_counter()
        res = [run_case(t)[1] for t in tasks]
        wall = time.perf_counter() - t0
        ok = [r for r in res if r.state in (CASE_DONE, CASE_CENSORED)]
        limits[method] = [r.limit_pga_g for r in res]
        out[method] = {
            "cases": len(res),
            "evaluations_mean": float(np.mean([r.n_evaluations for r in ok])) if ok else math.nan,
            "evaluations": [r.n_evaluations for r in res],
            "wall_s": wall,
            "wall_per_case_s": wall / len(res),
        }
    diff = np.abs(np.array(limits["bisection"]) - np.array(limits["illinois"]))
    out["max_limit_difference_g"] = float(np.nanmax(diff)) if diff.size else math.nan
    return out
