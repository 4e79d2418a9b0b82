"""The cost model against measured studies: every study whose wall time at ``-j 2`` is recorded
in docs/ (and, where its export is committed, its Σ case wall time), beside the model's
prediction (``railquake_cli.study.cost``, the stored calibration).

    python -m research.costmodel validate

The committed exports and most of the recorded wall times were measured with the kernel of
f43d54a (2026-12-15 to 12-18, before the seventh session's kernel changes): those are
predicted with the machine factor 1 / ``KERNEL_SPEEDUP`` (the older kernel's speed on the same
machine); the studies run with this kernel, at factor 1. Nothing here times anything.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from railquake_cli.study.config import load_study, parse_study
from railquake_cli.study.cost import (
    CaseInput,
    StudyEstimate,
    estimate_cases,
    estimate_plan,
    expected_runs,
    run_shape,
)
from railquake_cli.study.cost_calibration import KERNEL_SPEEDUP
from railquake_cli.study.plan import plan_study, search_settings
from research.costmodel.calibrate import ROOT, read_export

OLD = "f43d54a"
"""The kernel of the committed exports (2026-12-15 to 2026-12-18 19:09 UTC)."""
CURRENT = "current"


@dataclass(frozen=True)
class Measured:
    """A study run at ``-j workers`` whose wall time is recorded in docs/.

    ``study``: a study file under the repository, ``slice:T`` (the reference grid's slice at
    T1 = T, ``research.reproduction.paper.slice_study_text``) or ``bench`` (``rq bench
    study``'s study); ``export``: its committed ``rq export --csv`` folder (per-case wall
    times), or None; ``quiet``: the two cores were not shared with other work while it ran."""

    name: str
    study: str
    export: str | None
    cases: int
    wall_min: float
    workers: int
    kernel: str
    when: str
    source: str
    quiet: bool = True


_R = "docs/reproduction.md"
_P = "docs/performance.md"
_SLICE_TIMES = (  # docs/reproduction.md, "What has been run": T1, minutes, UTC, quiet
    (0.3, 28.1, "2026-12-15 16:04-16:32", True),
    (0.9, 30.6, "2026-12-15 16:32-17:03", True),
    (1.5, 29.7, "2026-12-15 17:03-17:33", True),
    (0.1, 26.5, "2026-12-15 17:33-17:59", True),
    (1.9, 29.7, "2026-12-15 18:21-18:51", True),
    (0.5, 26.7, "2026-12-15 18:51-19:18", True),
    (1.3, 41.5, "2026-12-15 21:03-21:44 (cores shared with other studies and tests)", False),
    (0.7, 28.8, "2026-12-15 21:44-22:13", True),
    (1.1, 30.8, "2026-12-15 22:13-22:44", True),
    (1.7, 26.1, "2026-12-15 22:44-23:10", True),
)

MEASURED: tuple[Measured, ...] = tuple(
    Measured(
        f"reference grid, T1 = {t:g} s slice",
        f"slice:{t:g}",
        f"docs/reproduction/cases/T{t:g}",
        308,
        minutes,
        2,
        OLD,
        when,
        _R + ', "What has been run"',
        quiet,
    )
    for t, minutes, when, quiet in _SLICE_TIMES
) + (
    Measured(
        "window-arias (Arias 5-95 % windows)",
        "configs/reproduce-window.yaml",
        "docs/reproduction/sensitivity/window-arias",
        924,
        25.0,
        2,
        OLD,
        "2026-12-15 19:19-19:44",
        _R + ", the sensitivity studies' table",
    ),
    Measured(
        "small-magnitude (52 PEER components)",
        "configs/reproduce-small-magnitude.yaml",
        "docs/reproduction/sensitivity/small-magnitude",
        468,
        25.0,
        2,
        OLD,
        "2026-12-15 19:44-20:09",
        _R + ", the sensitivity studies' table",
    ),
    Measured(
        "realizations (K = 3)",
        "configs/reproduce-realizations.yaml",
        "docs/reproduction/sensitivity/realizations",
        110,
        30.0,
        2,
        OLD,
        "2026-12-15 20:09-20:40",
        _R + ", the sensitivity studies' table",
    ),
    Measured(
        "nearfield (28 near-field components)",
        "configs/reproduce-nearfield.yaml",
        "docs/reproduction/sensitivity/nearfield",
        840,
        81.0,
        2,
        OLD,
        "2026-12-18 15:48-17:10",
        _P + ', "1/10-sample check" (issue 12)',
    ),
    Measured(
        "bumpstops (lateral bump stops)",
        "configs/reproduce-bumpstops.yaml",
        "docs/reproduction/sensitivity/bumpstops",
        396,
        40.6,
        2,
        OLD,
        "2026-12-18 17:10-17:51",
        _R + ", the sensitivity studies' table",
    ),
    Measured(
        "reference grid, T1 = 0.3 s slice, this kernel",
        "slice:0.3",
        None,
        308,
        22.8,
        2,
        CURRENT,
        "2026-12-18 19:28-19:51",
        _P + ', "The kernel after the seventh session"',
    ),
    Measured(
        "reference grid, T1 = 0.3 s slice, this kernel",
        "slice:0.3",
        None,
        308,
        25.7,
        2,
        CURRENT,
        "2026-12-21 21:50-22:16",
        _P + ', "The geometry table"',
    ),
    Measured(
        "rq bench study (16 cases)",
        "bench",
        None,
        16,
        72.6 / 60.0,
        2,
        CURRENT,
        "2026-12-18 19:09-19:22",
        _P + ', "The kernel after the seventh session"',
    ),
    Measured(
        "example study (configs/example.yaml)",
        "configs/example.yaml",
        None,
        48,
        75.0 / 60.0,
        2,
        CURRENT,
        "2026-12-19 01:38-01:43",
        _P + ', "The house redesign"',
    ),
    Measured(
        "vehicle-sourced (crh2-liu2021-sourced preset)",
        "configs/reproduce-vehicle-sourced.yaml",
        None,
        264,
        31.0,
        2,
        CURRENT,
        "2026-12-21 (a study ran beside it)",
        _P + ', "Train presets"',
        quiet=False,
    ),
    Measured(
        "noise (K = 3, 44 records)",
        "configs/reproduce-noise.yaml",
        None,
        396,
        2.3 * 60.0,
        2,
        CURRENT,
        "2026-12-21 (the test suite and issue 22's work beside it)",
        _R + ', "noise"',
        quiet=False,
    ),
)
"""Every study with a wall time recorded in docs/ that the model can be run on."""


def machine_factor(kernel: str) -> float:
    """The machine factor of a measurement on the calibration machine with ``kernel``."""
    return 1.0 / KERNEL_SPEEDUP if kernel == OLD else 1.0


def _study(m: Measured) -> Any:
    if m.study.startswith("slice:"):
        from research.reproduction.paper import slice_study_text

        text = slice_study_text(
            (ROOT / "configs" / "reference.yaml").read_text(), float(m.study[6:])
        )
        return parse_study(text, "reference-slice.yaml", ROOT / "configs", resolve_records=True)
    if m.study == "bench":
        from railquake_cli.bench.study import bench_study_text

        return parse_study(bench_study_text(), "bench-study.yaml", ROOT)
    return load_study(ROOT / m.study)


def _whole_record(study: Any) -> bool:
    w = study.config.window
    return w.start_s is None and w.arias_from == 0 and w.arias_to == 1 and w.max_duration_s is None


def inputs_from_export(study: Any, folder: Path) -> list[CaseInput]:
    """The cost inputs of a whole-record-window study from its export's records table (its
    records need not be at hand)."""
    mix = expected_runs(search_settings(study))
    k = int(study.config.search.realizations)
    speeds = sorted({c.speed_kmh for c in read_export(folder)})
    out = []
    for n, c in enumerate(read_export(folder)):
        shape = run_shape(study.params, c.dt_s, (0.0, (c.npts - 1) * c.dt_s), c.speed_kmh)
        out.append(CaseInput((n, speeds.index(c.speed_kmh), 0), c.speed_kmh, shape, mix, k))
    return out


def predict(m: Measured) -> StudyEstimate:
    """The model's estimate of study ``m`` at its workers and kernel."""
    factor = machine_factor(m.kernel)
    if m.study == "configs/reproduce-small-magnitude.yaml":  # its PEER records are not shipped
        study = load_study(ROOT / m.study, resolve_records=False)
        assert m.export is not None and _whole_record(study)
        return estimate_cases(
            inputs_from_export(study, ROOT / m.export), m.workers, None, None, factor, "given"
        )
    return estimate_plan(plan_study(_study(m)), m.workers, None, None, factor, "given")


def export_case_seconds(m: Measured) -> float:
    """Σ case wall time of the study's committed export [s] (NaN without one)."""
    if m.export is None:
        return math.nan
    return float(sum(c.wall_s for c in read_export(ROOT / m.export) if math.isfinite(c.wall_s)))


def validate(items: Sequence[Measured] = MEASURED) -> dict[str, Any]:
    """Predicted against measured for every item: wall-clock, and Σ case time where an export
    holds it."""
    rows = []
    for m in items:
        est = predict(m)
        if est.cases != m.cases:
            raise ValueError(f"{m.name}: {est.cases} cases planned, {m.cases} measured")
        case_s = export_case_seconds(m)
        rows.append(
            {
                "study": m.name,
                "cases": m.cases,
                "kernel": m.kernel,
                "when": m.when,
                "source": m.source,
                "quiet": m.quiet,
                "measured_wall_min": m.wall_min,
                "predicted_wall_min": est.wall_hours * 60.0,
                "wall_ratio": est.wall_hours * 60.0 / m.wall_min,
                "measured_core_h": case_s / 3600.0,
                "predicted_core_h": est.core_hours,
                "core_ratio": est.core_hours * 3600.0 / case_s if case_s else math.nan,
                "runs_expected": est.runs_expected,
            }
        )
    return {"rows": rows}
