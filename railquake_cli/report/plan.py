"""What ``rq plan`` prints (a study's expected cost before it runs) and the time left that
``rq status`` adds, both from the cost model of :mod:`railquake_cli.study.cost`.

:func:`plan_document` is ``rq plan --json`` (CLI.md's shape and more keys), :func:`plan_blocks`
its text; :func:`remaining_data` the keys ``rq status --json`` gains. Nothing here prints or
runs a simulation.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from railquake_cli.errors import RailquakeError
from railquake_cli.report.tables import Table
from railquake_cli.results import CASE_CENSORED, CASE_DONE, CASE_PENDING, CASE_UNSAFE_AT_ZERO
from railquake_cli.study.cost import StudyEstimate, expected_runs


def _hours(h: float) -> str:
    """``3.8 h``, ``25 min``, ``40 s``."""
    if not math.isfinite(h):
        return "-"
    if h >= 1.0:
        return f"{h:.1f} h"
    if h * 60.0 >= 1.0:
        return f"{h * 60.0:.0f} min"
    return f"{h * 3600.0:.0f} s"


def _machine(est: StudyEstimate, standard_run_s: float | None) -> dict[str, Any]:
    cal = est.calibration
    out: dict[str, Any] = {
        "source": est.machine_source,
        "factor": est.machine_factor,
        "calibration_machine": cal.machine,
        "calibration_date": cal.date,
    }
    if standard_run_s is not None:
        out["standard_run_s"] = standard_run_s
        out["reference_standard_run_s"] = cal.reference_standard_run_s
    return out


def _stop_on(plan: Any) -> bool:
    return any(t.safe_stop is not None for t in plan.tasks.values())


def plan_document(
    plan: Any,
    est: StudyEstimate,
    standard_run_s: float | None = None,
    other_stop: StudyEstimate | None = None,
) -> dict[str, Any]:
    """``rq plan --json``: CLI.md's keys (cases, runs_expected, coupled_seconds, core_hours,
    wall_hours {workers, hours}, slices) and what they were made from; ``safe_run_stop``: whether
    the study's safe runs stop early and, from ``other_stop``
    (:func:`~railquake_cli.study.cost.estimate_other_stop`), the estimate the other way."""
    settings = plan.settings
    mix = expected_runs(settings, est.calibration)
    n_rec, n_v, n_t = plan.shape
    return {
        "study": plan.name,
        "file": str(plan.study.path),
        "cases": est.cases,
        "records": n_rec,
        "speeds_kmh": [float(v) for v in plan.study.speeds_kmh],
        "periods_s": [float(t) for t in plan.study.periods_s],
        "realizations": est.realizations,
        "runs_expected": round(est.runs_expected, 1),
        "runs_per_case": round(est.runs_expected / est.cases, 3) if est.cases else math.nan,
        "runs_max": est.runs_max,
        "search": {
            "method": settings.method,
            "steps": settings.steps,
            "check_zero": settings.check_zero,
            "on_safe_at_bound": settings.on_safe_at_bound,
            "relative_tolerance": settings.relative_tolerance,
            "safe_runs_per_search": round(mix.safe, 3),
            "unsafe_runs_per_search": round(mix.unsafe, 3),
            "unsafe_runs_stop": mix.stop_unsafe,
        },
        "coupled_seconds": round(est.coupled_seconds, 1),
        "coupled_seconds_every_run_whole": round(est.coupled_seconds_whole, 1),
        "steps": round(est.steps),
        "core_hours": round(est.core_hours, 6),
        "wall_hours": {"workers": est.workers, "hours": round(est.wall_hours, 6)},
        "parallel_efficiency": round(est.parallel_efficiency, 3),
        "max_time_s": est.max_time_s,
        "slices": est.slices,
        "case_mean_s": round(est.case_mean_s, 3),
        "case_max_s": round(est.case_max_s, 3),
        "by_speed": [
            {
                "speed_kmh": s.speed_kmh,
                "cases": s.cases,
                "runs_expected": round(s.runs, 1),
                "coupled_seconds": round(s.coupled_s, 1),
                "core_hours": round(s.core_hours, 6),
            }
            for s in est.by_speed
        ],
        "safe_run_stop": {
            "on": _stop_on(plan),
            "other_way": None
            if other_stop is None
            else {
                "on": not _stop_on(plan),
                "core_hours": round(other_stop.core_hours, 6),
                "wall_hours": round(other_stop.wall_hours, 6),
                "coupled_seconds": round(other_stop.coupled_seconds, 1),
            },
        },
        "machine": _machine(est, standard_run_s),
        "calibration": est.calibration.as_dict(),
    }


def plan_blocks(
    plan: Any,
    est: StudyEstimate,
    standard_run_s: float | None = None,
    other_stop: StudyEstimate | None = None,
) -> list[Table | str]:
    """``rq plan``'s text: the summary table (with the estimate the safe-run stop's other way
    gives, ``other_stop``), the cost per speed, where the machine's speed comes from."""
    n_rec, n_v, n_t = plan.shape
    grid = f"{n_rec} records × {n_v} speeds × {n_t} periods"
    if est.realizations > 1:
        grid += f", {est.realizations} realizations each"
    s = plan.settings
    search = f"{s.method}, {s.steps} halvings, check_zero {str(s.check_zero).lower()}"
    if s.on_safe_at_bound == "extend":
        search += f", extend ×{s.extend_factor:g} up to {s.max_extensions}×"
    per_case = est.runs_expected / est.cases if est.cases else math.nan
    if est.max_time_s is None:
        slices = "1 (no --max-time)"
    elif est.slices is None:
        slices = "none: --max-time is shorter than rq run's start-up"
    else:
        slices = f"{est.slices} of --max-time {_hours(est.max_time_s / 3600.0)}"
    rows = [
        ["cases", f"{est.cases} ({grid})"],
        ["search", search],
        [
            "runs expected",
            f"{est.runs_expected:.0f} ({per_case:.2f} per case; at most {est.runs_max})",
        ],
        [
            "simulated coupled time",
            f"{est.coupled_seconds:.4g} s = {_hours(est.coupled_seconds / 3600.0)} "
            f"(every run to its window's end: {_hours(est.coupled_seconds_whole / 3600.0)}); "
            f"{est.steps:.3g} steps",
        ],
        ["core-hours", f"{est.core_hours:.3g} (a case {est.case_mean_s:.1f} s on average)"],
        [
            f"wall-clock at -j {est.workers}",
            f"{_hours(est.wall_hours)} (parallel efficiency {est.parallel_efficiency:.2f})",
        ],
        ["rq run slices", slices],
    ]
    if other_stop is not None:
        on = _stop_on(plan)
        label = "without the safe-run stop" if on else "with search.safe_run_stop: on"
        where = "" if on else " (the default rule, within the train's running range)"
        rows.append(
            [
                label,
                f"{other_stop.core_hours:.3g} core-hours, {_hours(other_stop.wall_hours)} at "
                f"-j {other_stop.workers}{where}",
            ]
        )
    speeds = Table(
        ["speed km/h", "cases", "runs", "coupled h", "core-hours"],
        [
            [f"{v.speed_kmh:g}", v.cases, round(v.runs), v.coupled_s / 3600.0, v.core_hours]
            for v in est.by_speed
        ],
        title="per speed",
    )
    cal = est.calibration
    if est.machine_source == "measured":
        machine = (
            f"machine: measured here (--calibrate): the standard run {standard_run_s:.3f} s "
            f"against {cal.reference_standard_run_s:.3f} s on the calibration machine, "
            f"factor {est.machine_factor:.2f}"
        )
    elif est.machine_source == "given":
        machine = f"machine: factor {est.machine_factor:.2f} given (--machine-factor)"
    else:
        machine = (
            f"machine: the calibration's ({cal.machine}; {cal.date}); --calibrate times this one"
        )
    return [
        Table(["", ""], rows, title=f"plan of {plan.name} ({plan.study.path})"),
        speeds,
        machine,
        'An estimate (docs/performance.md, "The cost model"): limits the search finds early '
        "or censored cases make a study cheaper; `rq status` re-estimates from the finished "
        "cases.",
    ]


# --------------------------------------------------------------------------------------------
# rq status: the time left


def remaining_data(path: str | Path) -> dict[str, Any]:
    """The keys ``rq status --json`` gains from the cost model: ``remaining_core_hours``,
    ``remaining_wall_hours`` and ``remaining_eta_s`` (at the last run's workers) and
    ``remaining_model`` (how they were made). The model of every case (:mod:`study.cost`)
    is scaled by the finished cases' measured wall times over their model times; the values
    are None when the stored study cannot be read back."""
    from railquake_cli.results import read_results
    from railquake_cli.study.cost import case_inputs_from_stored, remaining_estimate
    from railquake_cli.study.stored import stored_study

    res = read_results(path, check_values=False)
    workers = max(res.sessions[-1].workers, 1) if res.sessions else 1
    empty: dict[str, Any] = {
        "remaining_core_hours": None,
        "remaining_wall_hours": None,
        "remaining_eta_s": None,
        "remaining_model": None,
    }
    try:
        study = stored_study(res)
    except RailquakeError as exc:
        empty["remaining_model"] = {"error": str(exc).splitlines()[0]}
        return empty
    if study is None:
        empty["remaining_model"] = {"error": "the results file holds no study configuration"}
        return empty
    try:
        cases, exact = case_inputs_from_stored(
            study, res.records, [float(v) for v in res.speeds_kmh], len(res.periods_s)
        )
    except (RailquakeError, ValueError) as exc:  # parameters this rq cannot model
        empty["remaining_model"] = {"error": str(exc).splitlines()[0]}
        return empty
    finished = np.isin(res.state, (CASE_DONE, CASE_CENSORED, CASE_UNSAFE_AT_ZERO))
    measured = np.where(finished, res.wall_s, np.nan)
    left = remaining_estimate(cases, res.state == CASE_PENDING, measured, workers, exact)
    return {
        "remaining_core_hours": left.core_hours,
        "remaining_wall_hours": left.wall_hours,
        "remaining_eta_s": left.wall_hours * 3600.0,
        "remaining_model": {
            "workers": left.workers,
            "cases_pending": left.cases_pending,
            "cases_measured": left.cases_measured,
            "ratio_measured_to_model": left.ratio,
            "windows_exact": left.windows_exact,
        },
    }


def remaining_text(data: dict[str, Any]) -> str:
    """``rq status``'s line for the cost model's time left."""
    if data.get("remaining_wall_hours") is None:
        return "-"
    model = data["remaining_model"]
    return (
        f"{_hours(data['remaining_wall_hours'])} at {model['workers']} worker(s), "
        f"{data['remaining_core_hours']:.3g} core-hours (the cost model × "
        f"{model['ratio_measured_to_model']:.2f} from {model['cases_measured']} finished cases)"
    )
