"""Refit the cost model's constants (``railquake_cli.study.cost_calibration.CALIBRATION``) from committed
exports: every case's measured wall time (``wall_s``) beside its search's safe and unsafe runs
(replayed from its limit and bracket: the bisection's verdicts follow from them) and the
run's steps and bridge (``run_shape``).

    python -m research.costmodel calibrate [EXPORT_DIR ...]

Default: the reference grid's ten slices, docs/reproduction/cases/T*/ (the T1 = 1.3 s slice
left out of the machine fit: it ran while the two cores were shared; its outcomes count).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from railquake_cli.study.config import load_study
from railquake_cli.study.cost import run_shape
from railquake_cli.study.cost_calibration import (
    CALIBRATION,
    MEASURED_UNSAFE_FRACTION,
    CalibrationSample,
    ScaleFit,
    fit_scale,
)
from railquake_cli.study.plan import search_settings
from railquake_cli.study.search import SearchSettings

ROOT = Path(__file__).resolve().parents[2]
SLICES = ROOT / "docs" / "reproduction" / "cases"
REFERENCE = ROOT / "configs" / "reference.yaml"
SHARED_SLICES = ("T1.3",)
"""Slices whose cores were shared with other work while they ran (docs/reproduction.md)."""


@dataclass(frozen=True)
class ExportCase:
    """One case of an ``rq export --csv`` folder with its record's sampling."""

    record: str
    speed_kmh: float
    period_s: float
    state: str
    limit_pga_g: float
    n_evaluations: int
    wall_s: float
    dt_s: float
    npts: int


def read_export(folder: Path) -> list[ExportCase]:
    """The cases of an export folder (``cases.csv`` joined with ``records.csv``)."""
    recs = {r["record"]: r for r in csv.DictReader((folder / "records.csv").open())}
    out = []
    for r in csv.DictReader((folder / "cases.csv").open()):
        rec = recs[r["record"]]
        out.append(
            ExportCase(
                record=r["record"],
                speed_kmh=float(r["speed_kmh"]),
                period_s=float(r["period_s"]),
                state=r["state"],
                limit_pga_g=float(r["limit_pga_g"]) if r["limit_pga_g"] else math.nan,
                n_evaluations=int(r["n_evaluations"]),
                wall_s=float(r["wall_s"]) if r["wall_s"] else math.nan,
                dt_s=float(rec["dt_s"]),
                npts=int(rec["npts"]),
            )
        )
    return out


def replay_runs(case: ExportCase, s: SearchSettings) -> tuple[int, int] | None:
    """(safe, unsafe) runs of a finished bisection search (fixed halvings, ``censor``) from its
    state and limit: a halving's midpoint is safe exactly when it is at most the limit (the
    bracket's lower end is the largest amplitude found safe). None for a state without runs."""
    if s.method != "bisection" or s.relative_tolerance is not None:
        raise ValueError("replay_runs: fixed-step bisection only")
    if case.state == "censored":
        runs = (1, 0)
    elif case.state == "unsafe-at-zero":
        runs = (0, 2 if s.check_zero else s.steps + 2)
    elif case.state == "done":
        lo, hi = 0.0, s.pga_max_g
        safe, unsafe = (1 if s.check_zero else 0), 1
        for _ in range(s.steps):
            mid = 0.5 * (lo + hi)
            if mid <= case.limit_pga_g:
                lo, safe = mid, safe + 1
            else:
                hi, unsafe = mid, unsafe + 1
        if case.limit_pga_g == 0.0 and not s.check_zero:
            safe += 1  # the zero run at the end
        runs = (safe, unsafe)
    else:
        return None
    if sum(runs) != case.n_evaluations:
        raise ValueError(f"{case}: replayed {sum(runs)} runs, the export says {case.n_evaluations}")
    return runs


def samples(folder: Path, study: Any) -> Iterator[CalibrationSample]:
    """The calibration samples of an export of ``study`` (whole-record windows)."""
    s = search_settings(study)
    for c in read_export(folder):
        runs = replay_runs(c, s)
        if runs is None or not math.isfinite(c.wall_s):
            continue
        shape = run_shape(study.params, c.dt_s, (0.0, (c.npts - 1) * c.dt_s), c.speed_kmh)
        yield CalibrationSample(shape.unit_cost_s(CALIBRATION), runs[0], runs[1], c.wall_s)


@dataclass(frozen=True)
class OutcomeMix:
    """The outcome mix of a set of searches: the shares of censored and unsafe-at-zero cases
    and of safe refinement runs."""

    cases: int
    p_censored: float
    p_unsafe_at_zero: float
    p_safe_refinement: float


def outcome_mix(folders: list[Path], study: Any) -> OutcomeMix:
    s = search_settings(study)
    n = censored = at_zero = safe_refine = refine = 0
    for folder in folders:
        for c in read_export(folder):
            runs = replay_runs(c, s)
            if runs is None:
                continue
            n += 1
            censored += c.state == "censored"
            at_zero += c.state == "unsafe-at-zero"
            if c.state == "done":
                extra = 1 if (c.limit_pga_g == 0.0 and not s.check_zero) else 0
                safe_refine += runs[0] - (1 if s.check_zero else 0) - extra
                refine += s.steps
    return OutcomeMix(n, censored / n, at_zero / n, safe_refine / refine)


def calibrate(folders: list[Path] | None = None) -> dict[str, Any]:
    """The fit (:class:`ScaleFit`) and outcome mix of the reference grid's slices."""
    study = load_study(REFERENCE, resolve_records=False)
    all_folders = folders or sorted(p for p in SLICES.iterdir() if (p / "cases.csv").is_file())
    fit_folders = [p for p in all_folders if p.name not in SHARED_SLICES]
    rows = [x for p in fit_folders for x in samples(p, study)]
    fit: ScaleFit = fit_scale(rows, CALIBRATION.case_overhead_s, MEASURED_UNSAFE_FRACTION)
    free: ScaleFit = fit_scale(rows, CALIBRATION.case_overhead_s)
    mix = outcome_mix(all_folders, study)
    return {
        "free_fit": {
            "scale_f43d54a": free.scale,
            "unsafe_fraction": free.unsafe_fraction,
            "rms_relative": free.rms_relative,
        },
        "fit_folders": [str(p.relative_to(ROOT)) for p in fit_folders],
        "scale_f43d54a": fit.scale,
        "unsafe_fraction": fit.unsafe_fraction,
        "cases_fitted": fit.cases,
        "measured_s": fit.measured_s,
        "predicted_s": fit.predicted_s,
        "rms_relative": fit.rms_relative,
        "cases_outcomes": mix.cases,
        "p_censored": mix.p_censored,
        "p_unsafe_at_zero": mix.p_unsafe_at_zero,
        "p_safe_refinement": mix.p_safe_refinement,
    }
