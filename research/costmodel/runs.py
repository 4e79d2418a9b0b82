"""Where a case's time goes, run by run, with and without the safe-run stop.

For every case of a study (or of ``rq bench study``'s study), in one process, the limit search
is run twice, without and with ``search.safe_run_stop`` (alternated case by case, so the
machine's drift falls on both alike); each run's coupled integration steps (deterministic: the
same on any machine) and kernel wall time are kept. It gives, with no timing noise in the step
counts:

- the split of a case's steps between safe runs and unsafe runs (the cost model's fitted
  unsafe-run share is the mean steps of an unsafe run over a whole run's);
- what the stop saves in steps, per case and in all, and what it saves in kernel and case wall
  time (timed, so noisy);
- that the limits are the same with and without the stop.

    python -m research.costmodel.runs [STUDY.yaml|-] [OUT.json] [I/N]

``-`` is ``rq bench study``'s study; ``I/N`` takes every N-th case from the I-th (0-based), so N
processes on N cores share a study (``merge`` sums their files:
``python -m research.costmodel.runs merge OUT.json PART.json...``).
"""

from __future__ import annotations

import dataclasses
import json
import statistics
import sys
import tempfile
import time
from typing import Any


def _search(task: Any) -> dict[str, Any]:
    from railquake_cli.study.search import find_limit

    t0 = time.perf_counter()
    case = task.prepare()
    runs: list[dict[str, Any]] = []

    def evaluate(pga: float) -> tuple[bool, float, Any]:
        run = case.run(pga, stop_on_exceed=task.stop_on_exceed)
        runs.append(
            {
                "pga_g": pga,
                "unsafe": bool(run.criterion_exceeded),
                "steps": int(run.steps),
                "kernel_s": float(run.wall_s),
                "safe_stopped": bool(run.safe_stopped),
            }
        )
        return run.criterion_exceeded, run.max_qp, run

    outcome = find_limit(evaluate, task.settings)
    return {
        "limit_pga_g": outcome.limit_pga_g,
        "status": str(outcome.status),
        "runs": runs,
        "case_s": time.perf_counter() - t0,
    }


def measure(study_path: str | None = None, shard: tuple[int, int] = (0, 1)) -> dict[str, Any]:
    from railquake_cli.bench.study import bench_study_text
    from railquake_cli.study.config import load_study
    from railquake_cli.study.plan import build_tasks, load_records, task_order

    if study_path is None:
        with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as fh:
            fh.write(bench_study_text(safe_run_stop=True))
        study_path = fh.name
    study = load_study(study_path)
    tasks = build_tasks(study, load_records(study))
    cases = []
    _search(tasks[task_order(study.shape)[0]])  # warm-up: compilation, caches
    for n, idx in enumerate(task_order(study.shape)):
        if n % shard[1] != shard[0]:
            continue
        t_on = tasks[idx]
        if t_on.safe_stop is None:
            continue  # beyond the running range or the stop off: nothing to compare
        t_off = dataclasses.replace(t_on, safe_stop=None)
        off, on = _search(t_off), _search(t_on)
        whole = max(r["steps"] for r in off["runs"])  # a safe run without the stop: the segment
        cases.append(
            {
                "index": list(idx),
                "record": t_on.record_id,
                "speed_kmh": float(t_on.speed_kmh),
                "period_s": float(t_on.period_s),
                "limit_same": off["limit_pga_g"] == on["limit_pga_g"]
                and off["status"] == on["status"],
                "whole_run_steps": whole,
                "without": off,
                "with": on,
            }
        )
    return summarize(study_path, cases)


def summarize(study_path: str, cases: list[dict[str, Any]]) -> dict[str, Any]:
    """The totals over ``cases`` (:func:`measure`'s per-case entries)."""

    def tot(key: str, variant: str, unsafe: bool | None = None) -> float:
        return float(
            sum(
                r[key]
                for c in cases
                for r in c[variant]["runs"]
                if unsafe is None or r["unsafe"] == unsafe
            )
        )

    unsafe_shares = [
        r["steps"] / c["whole_run_steps"]
        for c in cases
        for r in c["without"]["runs"]
        if r["unsafe"]
    ]
    steps_off, steps_on = tot("steps", "without"), tot("steps", "with")
    case_off = sum(c["without"]["case_s"] for c in cases)
    case_on = sum(c["with"]["case_s"] for c in cases)
    return {
        "study": study_path,
        "cases": len(cases),
        "limits_same": sum(c["limit_same"] for c in cases),
        "runs": sum(len(c["without"]["runs"]) for c in cases),
        "safe_runs": sum(not r["unsafe"] for c in cases for r in c["without"]["runs"]),
        "safe_share_of_steps_without": tot("steps", "without", False) / steps_off,
        "unsafe_run_share_mean": statistics.fmean(unsafe_shares) if unsafe_shares else None,
        "unsafe_run_share_median": statistics.median(unsafe_shares) if unsafe_shares else None,
        "steps_ratio": steps_off / steps_on,
        "safe_steps_ratio": tot("steps", "without", False) / tot("steps", "with", False),
        "kernel_ratio": tot("kernel_s", "without") / tot("kernel_s", "with"),
        "case_wall_ratio": case_off / case_on,
        "case_wall_s_without": case_off,
        "case_wall_s_with": case_on,
        "per_case": cases,
    }


def main(argv: list[str]) -> int:
    if argv[1:2] == ["merge"]:
        parts = [json.load(open(f)) for f in argv[3:]]
        res = summarize(parts[0]["study"], [c for p in parts for c in p["per_case"]])
        argv = [argv[0], "-", argv[2]]
    else:
        study = argv[1] if len(argv) > 1 and argv[1] != "-" else None
        i, n = (int(x) for x in argv[3].split("/")) if len(argv) > 3 else (0, 1)
        res = measure(study, (i, n))
    if len(argv) > 2:
        with open(argv[2], "w") as fh:
            json.dump(res, fh, indent=1 if len(res["per_case"]) <= 32 else None)
            fh.write("\n")
    print(json.dumps({k: v for k, v in res.items() if k != "per_case"}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
