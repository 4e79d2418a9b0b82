"""The cost model of ``rq plan`` (study/cost.py, its constants in study/cost_calibration.py): its arithmetic against the model it stands
for, its constants against the committed exports they were fitted to, and its predictions
against the measured wall times recorded in docs/ (research/costmodel) — figures, not timings
of this test."""

from __future__ import annotations

import math

import numpy as np
import pytest

from railquake_cli.study.cost import (
    CaseInput,
    RunMix,
    RunShape,
    case_cost,
    expected_runs,
    remaining_estimate,
    run_shape,
    slices_needed,
    wall_seconds,
)
from railquake_cli.study.cost_calibration import CALIBRATION, fit_scale, history_runs
from railquake_cli.study.search import SearchSettings
from research.costmodel.calibrate import calibrate
from research.costmodel.validate import MEASURED, Measured, predict, validate

TOLERANCE = 0.25
"""The validation's bound on |predicted / measured − 1| (the issue's ±25 %)."""

KNOWN_GAPS = {
    "example study (configs/example.yaml)": "48 short cases: measured 75 s on a day whose "
    "throughput is not otherwise known, predicted 52 s",
    "small-magnitude (52 PEER components)": "20 % of its cases censored against the reference "
    "grid's 6.5 % (the a-priori outcome mix), and +27 % even with its own histories",
}
"""Quiet measurements the model misses by more than the tolerance (docs/performance.md)."""


# --- the arithmetic ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "speed,window,dt_record",
    [(300.0, (3.0, 5.0), 0.01), (150.0, (0.0, 1.5), 0.005), (350.0, (10.0, 11.2), 0.02)],
)
def test_run_shape_is_what_the_prepared_case_integrates(speed, window, dt_record):
    """Steps, step, spans and lateral modes as ``prepare_case`` sets them up."""
    from railquake_cli.model.params import ModelParams, TrainParams
    from railquake_cli.model.run import prepare_case

    params = ModelParams(train=TrainParams(cars=2))
    n = int(round(20.0 / dt_record)) + 1
    accel = 0.1 * np.sin(np.arange(n) * dt_record * 2 * np.pi * 1.3)
    case = prepare_case(params, accel, dt_record, speed, 0.7, window, tail_s=0.0)
    shape = run_shape(params, dt_record, window, speed)
    assert shape.steps == case.n_steps
    assert shape.dt_s == pytest.approx(case.dt_s, rel=1e-12)
    assert shape.spans == case.bridge.n_spans
    assert shape.lateral_modes == case.bridge.n_lat_modes
    assert shape.coupled_s == pytest.approx(case.coupled_s[1] - case.coupled_s[0], rel=1e-12)
    assert shape.cars == 2


def test_expected_runs_follow_the_search_settings():
    cal = CALIBRATION
    p_c, p_z = cal.p_censored, cal.p_unsafe_at_zero
    p_d = 1 - p_c - p_z
    base = SearchSettings(steps=8, check_zero=False)
    mix = expected_runs(base)
    assert mix.total == pytest.approx(p_c + p_z * 10 + p_d * 9)
    assert mix.stop_unsafe and mix.maximum == base.max_evaluations
    assert mix.total <= mix.maximum
    zero = expected_runs(SearchSettings(steps=8, check_zero=True))
    assert zero.total == pytest.approx(p_c + p_z * 2 + p_d * 10)
    assert zero.safe == pytest.approx(mix.safe + p_d)  # the zero run is whole
    more = expected_runs(SearchSettings(steps=10, check_zero=False))
    assert more.total - mix.total == pytest.approx(2 * (p_d + p_z))
    ext = expected_runs(SearchSettings(steps=8, on_safe_at_bound="extend"))
    assert ext.total > zero.total and ext.total <= ext.maximum
    illinois = expected_runs(SearchSettings(method="illinois", steps=8))
    assert not illinois.stop_unsafe and illinois.total > zero.total
    rel = expected_runs(SearchSettings(steps=8, relative_tolerance=0.02))
    assert rel.total <= rel.maximum


def _shape(steps: int = 20000, cars: int = 8, modes: int = 150) -> RunShape:
    return RunShape(steps * 5e-4, steps, 5e-4, cars, (modes + 1) // 2, modes)


def test_case_cost_is_runs_times_steps_times_the_per_step_cost():
    cal = CALIBRATION
    mix = RunMix(safe=3.0, unsafe=5.0, maximum=9, stop_unsafe=True)
    shape = _shape()
    c = case_cost(CaseInput((0, 0, 0), 300.0, shape, mix), cal)
    per_step_us = cal.us_per_car_step * 8 + cal.us_per_mode_step * 150
    run_s = cal.scale * 20000 * per_step_us * 1e-6
    whole = 3.0 + cal.unsafe_fraction * 5.0
    assert c.cost_s == pytest.approx(cal.case_overhead_s + whole * run_s)
    assert c.coupled_s == pytest.approx(whole * 10.0) and c.runs == 8.0
    k3 = case_cost(CaseInput((0, 0, 0), 300.0, shape, mix, realizations=3), cal)
    assert k3.cost_s == pytest.approx(3 * c.cost_s) and k3.runs == 24.0
    slow = case_cost(CaseInput((0, 0, 0), 300.0, shape, mix), cal, machine_factor=2.0)
    assert slow.cost_s == pytest.approx(2 * c.cost_s)
    to_end = case_cost(
        CaseInput((0, 0, 0), 300.0, shape, RunMix(3.0, 5.0, 9, stop_unsafe=False)), cal
    )
    assert to_end.coupled_s == pytest.approx(8 * 10.0)
    more_cars = case_cost(CaseInput((0, 0, 0), 300.0, _shape(cars=16), mix), cal)
    assert more_cars.cost_s > 1.8 * c.cost_s - cal.case_overhead_s


def test_wall_clock_and_slices():
    costs = [10.0] * 100
    assert wall_seconds(costs, 1, 3.0) == pytest.approx(1003.0)
    assert wall_seconds(costs, 2, 3.0) == pytest.approx(3.0 + 500 + 10 * (2 / 3 - 0.5))
    assert wall_seconds(costs, 1000, 3.0) == pytest.approx(13.0)  # no more workers than cases
    assert wall_seconds([1.0, 1.0, 50.0], 3, 0.0) == pytest.approx(50.0)  # the longest case
    assert wall_seconds([], 4, 3.0) == 0.0
    assert slices_needed(costs, 2, None, 3.0) == 1
    assert slices_needed(costs, 2, 1e6, 3.0) == 1
    # each slice: 2 workers × (100 − 3 + 5) s of cases
    assert slices_needed(costs, 2, 100.0, 3.0) == math.ceil(1000 / (2 * 102))
    assert slices_needed(costs, 2, 2.0, 3.0) is None  # shorter than the start-up


def test_fit_scale_recovers_known_constants():
    from railquake_cli.study.cost_calibration import CalibrationSample

    rng = np.random.default_rng(3)
    rows = []
    for _ in range(200):
        u, s, n = rng.uniform(0.2, 2.0), int(rng.integers(0, 9)), int(rng.integers(1, 9))
        rows.append(CalibrationSample(u, s, n, 0.3 + 1.25 * u * (s + 0.4 * n)))
    fit = fit_scale(rows, 0.3)
    assert fit.scale == pytest.approx(1.25) and fit.unsafe_fraction == pytest.approx(0.4)
    assert fit.rms_relative < 1e-9
    assert history_runs(np.array([[1.0, 0.9, 1.0], [0.5, 0.6, 0.0], [0.75, 0.7, 0.0]])) == (2, 1)


def test_remaining_scales_the_model_to_the_finished_cases():
    mix = RunMix(3.0, 5.0, 9, True)
    cases = [CaseInput((i, 0, 0), 300.0, _shape(), mix) for i in range(20)]
    model = case_cost(cases[0]).cost_s
    pending = np.zeros((20, 1, 1), dtype=bool)
    pending[10:] = True
    measured = np.where(pending, np.nan, 3.0 * model)
    left = remaining_estimate(cases, pending, measured, workers=2)
    n0 = 8.0  # study.cost.PRIOR_CASES
    ratio = (10 * 3 * model + n0 * model) / (10 * model + n0 * model)
    assert left.ratio == pytest.approx(ratio) and left.cases_measured == 10
    assert left.core_hours == pytest.approx(10 * model * ratio / 3600)
    assert left.cases_pending == 10 and left.workers == 2
    none_done = remaining_estimate(cases, np.ones((20, 1, 1), bool), np.full((20, 1, 1), np.nan), 1)
    assert none_done.ratio == 1.0 and none_done.core_hours == pytest.approx(20 * model / 3600)
    all_done = remaining_estimate(cases, np.zeros((20, 1, 1), bool), np.full((20, 1, 1), 1.0), 1)
    assert all_done.core_hours == 0.0 and all_done.wall_hours == 0.0


# --- the calibration and its validation ----------------------------------------------------


def test_the_constants_are_the_fit_to_the_committed_exports():
    """``CALIBRATION`` is what ``python -m research.costmodel calibrate`` fits to the committed
    reference-grid slices (per-case wall times of the kernel of f43d54a)."""
    from railquake_cli.study.cost_calibration import FITTED_SCALE_F43D54A

    fit = calibrate()
    assert fit["cases_fitted"] == 2772 and fit["cases_outcomes"] == 3080
    assert FITTED_SCALE_F43D54A == pytest.approx(fit["scale_f43d54a"], rel=1e-3)
    assert CALIBRATION.unsafe_fraction == pytest.approx(fit["unsafe_fraction"], rel=1e-9)
    assert CALIBRATION.p_censored == pytest.approx(fit["p_censored"], rel=1e-9)
    assert CALIBRATION.p_unsafe_at_zero == pytest.approx(fit["p_unsafe_at_zero"], rel=1e-9)
    assert CALIBRATION.p_safe_refinement == pytest.approx(fit["p_safe_refinement"], rel=1e-3)
    # the fit reproduces the slices' Σ case time; unsafe runs stop within the record
    assert fit["predicted_s"] == pytest.approx(fit["measured_s"], rel=0.02)
    assert 0.1 < fit["unsafe_fraction"] < 0.6


def _checked(m: Measured) -> bool:
    return m.quiet and m.name not in KNOWN_GAPS


@pytest.fixture(scope="module")
def validation() -> dict[str, dict]:
    return {f"{r['study']} {r['when']}": r for r in validate(MEASURED)["rows"]}


@pytest.mark.parametrize(
    "m", [m for m in MEASURED if _checked(m)], ids=lambda m: f"{m.name} {m.when[:10]}"
)
def test_the_estimate_is_within_25_percent_of_the_measured_studies(m, validation):
    """Every quiet measurement recorded in docs/ (the ten committed slices but the one whose
    cores were shared, the sensitivity studies, this kernel's slice and bench study): the
    wall-clock at -j 2 within ±25 %, and the core time within ±25 % of the export's Σ case
    wall time where the export is committed."""
    r = validation[f"{m.name} {m.when}"]
    assert abs(r["wall_ratio"] - 1) <= TOLERANCE, r
    if math.isfinite(r["core_ratio"]):
        assert abs(r["core_ratio"] - 1) <= TOLERANCE, r


def test_every_committed_slice_is_validated(validation):
    slices = [m for m in MEASURED if m.study.startswith("slice:") and m.kernel == "f43d54a"]
    assert len(slices) == 10 and sum(_checked(m) for m in slices) == 9
    ratios = [validation[f"{m.name} {m.when}"]["wall_ratio"] for m in slices if _checked(m)]
    assert 0.9 < float(np.mean(ratios)) < 1.1  # the grid as a whole, not just each tenth


@pytest.mark.xfail(strict=True, reason="known gaps of the a-priori model (KNOWN_GAPS)")
@pytest.mark.parametrize("name", sorted(KNOWN_GAPS))
def test_known_gaps_stay_outside_25_percent(name):
    m = next(x for x in MEASURED if x.name == name)
    ratio = predict(m).wall_hours * 60.0 / m.wall_min
    assert abs(ratio - 1) <= TOLERANCE, ratio


@pytest.mark.parametrize(
    ("velocity", "direction"),
    [(500.0, "with_train"), (500.0, "against_train"), (250.0, "with_train")],
)
def test_run_shape_under_a_travelling_wave_is_what_the_case_integrates(velocity, direction):
    """With the criterion window following the train the run's steps and bridge follow it too
    (the window is longer with the wave, shorter against it), as ``prepare_case`` sets them up."""
    from railquake_cli.model.params import ModelParams, TrainParams
    from railquake_cli.model.run import prepare_case
    from railquake_cli.model.spatial_input import SpatialInput

    params = ModelParams(train=TrainParams(cars=2))
    dt_record = 0.01
    n = int(round(30.0 / dt_record)) + 1
    accel = 0.1 * np.sin(np.arange(n) * dt_record * 2 * np.pi * 1.3)
    sp = SpatialInput(velocity, direction)
    case = prepare_case(params, accel, dt_record, 350.0, 0.7, (8.0, 18.0), tail_s=0.0, spatial=sp)
    shape = run_shape(params, dt_record, (8.0, 18.0), 350.0, spatial=sp, duration_s=30.0)
    assert shape.steps == case.n_steps
    assert shape.spans == case.bridge.n_spans
    plain = run_shape(params, dt_record, (8.0, 18.0), 350.0)
    assert (shape.steps > plain.steps) is (direction == "with_train")


def test_the_unsafe_run_share_is_the_counted_one():
    """``MEASURED_UNSAFE_FRACTION`` is the mean share of a whole run's integration steps of the
    unsafe runs counted run by run in docs/safe-run-stop/bench-runs.json
    (``python -m research.costmodel.runs``), and every limit there was the same with and
    without the safe-run stop."""
    import json
    from pathlib import Path

    from railquake_cli.study.cost_calibration import MEASURED_UNSAFE_FRACTION

    path = Path(__file__).resolve().parents[1] / "docs/safe-run-stop/bench-runs.json"
    data = json.loads(path.read_text())
    shares = [
        r["steps"] / c["whole_run_steps"]
        for c in data["per_case"]
        for r in c["without"]["runs"]
        if r["unsafe"]
    ]
    assert len(shares) == 74
    assert MEASURED_UNSAFE_FRACTION == pytest.approx(sum(shares) / len(shares), abs=1e-4)
    assert data["limits_same"] == data["cases"] == 16
    # a safe run is the whole segment without the stop: the share is below 1 run by run
    assert all(0.0 < s < 1.0 for s in shares)
