"""``rq plan`` (CLI.md's JSON shape, bad input, no simulation) and the cost model's time left in
``rq status`` (report/plan.py)."""

from __future__ import annotations

import json
import math

import pytest
from test_engine import TINY, CaseCounter, write_study

from railquake_cli.cli.main import cli
from railquake_cli.results import CASE_PENDING, read_results
from railquake_cli.study.config import load_study
from railquake_cli.study.cost import estimate_plan
from railquake_cli.study.cost_calibration import CALIBRATION
from railquake_cli.study.engine import RunOptions, run_study
from railquake_cli.study.plan import plan_study

CONTRACT_KEYS = ("cases", "runs_expected", "coupled_seconds", "core_hours", "wall_hours", "slices")


@pytest.fixture
def no_simulation(monkeypatch):
    """Make any model run or case set-up fail: ``rq plan`` must not need one."""
    from railquake_cli.model import run as model_run

    def refuse(*args, **kwargs):
        raise AssertionError("rq plan ran a simulation")

    monkeypatch.setattr(model_run, "prepare_case", refuse)
    monkeypatch.setattr(model_run.PreparedCase, "run", refuse)


def _plan(runner, args, code=0):
    result = runner.invoke(cli, ["plan", *[str(a) for a in args]])
    assert result.exit_code == code, result.output
    return result


def test_plan_json_has_the_contract_shape(runner, tmp_path, no_simulation):
    study = write_study(tmp_path)
    data = json.loads(_plan(runner, [study, "-j", "2", "--json"]).stdout)
    for key in CONTRACT_KEYS:
        assert key in data, key
    assert data["cases"] == 8 and isinstance(data["cases"], int)
    assert set(data["wall_hours"]) == {"workers", "hours"}
    assert data["wall_hours"]["workers"] == 2 and data["wall_hours"]["hours"] > 0
    assert data["slices"] == 1 and data["max_time_s"] is None
    # TINY: 3 halvings, check_zero (the default): at most bound + zero + 3 = 5 runs per case
    assert 8 * 2 < data["runs_expected"] <= data["runs_max"] == 8 * 5
    # coupled seconds: the 2 s window plus the 1 s pre-roll, unsafe runs stopped early
    assert 0 < data["coupled_seconds"] < data["coupled_seconds_every_run_whole"]
    assert data["coupled_seconds_every_run_whole"] == pytest.approx(data["runs_expected"] * 3.0)
    assert data["core_hours"] > 0 and data["records"] == 2
    assert data["machine"]["source"] == "stored" and data["machine"]["factor"] == 1.0
    assert sum(s["cases"] for s in data["by_speed"]) == 8
    assert data["calibration"]["scale"] == CALIBRATION.scale
    one = json.loads(_plan(runner, [study, "-j", "1", "--json"]).stdout)
    assert one["core_hours"] == data["core_hours"]
    assert one["wall_hours"]["hours"] > data["wall_hours"]["hours"]


def test_plan_counts_the_max_time_slices(runner, tmp_path, no_simulation):
    big = TINY.replace("periods_s: [0.3, 0.9]", "periods_s: {from: 0.1, to: 1.9, step: 0.2}")
    study = write_study(tmp_path, big.replace("window: {start_s: 5, duration_s: 2}", ""))
    est = estimate_plan(plan_study(load_study(study)), 2, 8.0)
    data = json.loads(_plan(runner, [study, "-j", "2", "--max-time", "8s", "--json"]).stdout)
    assert data["max_time_s"] == 8.0 and data["slices"] == est.slices
    # each slice: 2 workers × (8 s − the start-up + half a case)
    per_slice = 2 * (8.0 - CALIBRATION.startup_s + 0.5 * data["case_mean_s"])
    assert data["slices"] == math.ceil(data["core_hours"] * 3600 / per_slice - 1e-9) > 1
    assert data["wall_hours"]["hours"] * 3600 > 8.0
    text = _plan(runner, [study, "-j", "2", "--max-time", "8s"]).stdout
    assert f"{est.slices} of --max-time" in text and "core-hours" in text


def test_plan_text_names_the_machine_and_the_cases(runner, tmp_path, no_simulation):
    out = _plan(runner, [write_study(tmp_path)]).stdout
    assert "8 (2 records × 2 speeds × 2 periods)" in out
    assert "wall-clock at -j 1" in out and "the calibration's" in out


def test_plan_machine_factor_and_calibrate(runner, tmp_path, monkeypatch, no_simulation):
    study = write_study(tmp_path)
    base = json.loads(_plan(runner, [study, "--json"]).stdout)
    given = json.loads(_plan(runner, [study, "--machine-factor", "2", "--json"]).stdout)
    assert given["core_hours"] == pytest.approx(2 * base["core_hours"], rel=1e-3)
    assert given["machine"] == {**given["machine"], "source": "given", "factor": 2.0}
    from railquake_cli.bench import standard

    monkeypatch.setattr(standard, "time_standard_run", lambda repeats=2: 1.5)
    measured = json.loads(_plan(runner, [study, "--calibrate", "--json"]).stdout)
    factor = 1.5 / CALIBRATION.reference_standard_run_s
    assert measured["machine"]["source"] == "measured"
    assert measured["machine"]["factor"] == pytest.approx(factor)
    assert measured["machine"]["standard_run_s"] == 1.5
    assert measured["core_hours"] == pytest.approx(factor * base["core_hours"], rel=1e-3)


@pytest.mark.parametrize(
    "args",
    [
        ["no-such-study.yaml"],
        ["STUDY", "--max-time", "soon"],
        ["STUDY", "--max-time", "-5"],
        ["STUDY", "-j", "-1"],
        ["STUDY", "--machine-factor", "0"],
        ["STUDY", "--machine-factor", "2", "--calibrate"],
        ["BAD"],
    ],
)
def test_plan_refuses_bad_input_with_one_line(runner, tmp_path, args, no_simulation):
    study = write_study(tmp_path)
    bad = write_study(tmp_path, TINY.replace("speeds_kmh:", "speed_kmh:"), "bad.yaml")
    argv = [
        str(study) if a == "STUDY" else str(bad) if a == "BAD" else
        str(tmp_path / a) if a.endswith(".yaml") else a
        for a in args
    ]  # fmt: skip
    result = runner.invoke(cli, ["plan", *argv])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    errors = [line for line in result.output.splitlines() if line.startswith("rq: error")]
    assert len(errors) == 1, result.output
    assert result.stdout == "" or result.stdout.startswith("rq: error")


def test_status_adds_the_cost_models_time_left(runner, tmp_path):
    """A partial study: `rq status --json` keeps its keys and adds the model's time left,
    scaled to the finished cases; a complete one has none left."""
    out = tmp_path / "tiny.h5"
    counter = CaseCounter()
    run_study(load_study(write_study(tmp_path)), out, RunOptions(), counter, lambda: counter.n >= 3)
    res = read_results(out)
    pending = res.count(CASE_PENDING)
    assert 0 < pending < 8
    data = json.loads(runner.invoke(cli, ["status", str(out), "--json"]).stdout)
    for key in (
        "cases_total", "cases_done", "cases_failed", "cases_censored", "config_sha256",
        "version", "realizations", "train_preset", "eta_s", "eta_workers",
    ):  # fmt: skip
        assert key in data, key
    model = data["remaining_model"]
    assert model["cases_pending"] == pending and model["cases_measured"] == 8 - pending
    assert model["windows_exact"] is True and model["workers"] == 1
    assert data["remaining_core_hours"] > 0 and data["remaining_wall_hours"] > 0
    assert data["remaining_eta_s"] == pytest.approx(data["remaining_wall_hours"] * 3600)
    text = runner.invoke(cli, ["status", str(out)]).stdout
    assert "time left (cost model)" in text and "finished cases" in text
    run_study(load_study(tmp_path / "tiny.yaml"), out, RunOptions())
    done = json.loads(runner.invoke(cli, ["status", str(out), "--json"]).stdout)
    assert done["remaining_core_hours"] == 0.0 and done["remaining_model"]["cases_pending"] == 0


def test_plan_gives_the_estimate_with_the_safe_run_stop_the_other_way(
    runner, tmp_path, no_simulation
):
    """``rq plan`` of a study without the safe-run stop also says what the default rule would
    cost (and of one with it, what it costs without): the other way's estimate is the estimate of
    the same study written the other way, and the rule makes whole-record safe runs cheaper."""
    from railquake_cli.bench.study import bench_study_text
    from railquake_cli.study.cost import estimate_other_stop

    off_file, on_file = tmp_path / "off.yaml", tmp_path / "on.yaml"
    off_file.write_text(bench_study_text(safe_run_stop=False))
    on_file.write_text(bench_study_text(safe_run_stop=True))
    off_plan, on_plan = plan_study(load_study(off_file)), plan_study(load_study(on_file))
    off_est, on_est = estimate_plan(off_plan, 2), estimate_plan(on_plan, 2)
    assert on_est.core_hours < off_est.core_hours
    other_of_off, other_of_on = estimate_other_stop(off_plan, 2), estimate_other_stop(on_plan, 2)
    assert other_of_off.core_hours == pytest.approx(on_est.core_hours, rel=1e-12)
    assert other_of_on.core_hours == pytest.approx(off_est.core_hours, rel=1e-12)
    data = json.loads(_plan(runner, [off_file, "-j", "2", "--json"]).stdout)
    assert data["safe_run_stop"]["on"] is False
    assert data["safe_run_stop"]["other_way"]["on"] is True
    assert data["safe_run_stop"]["other_way"]["core_hours"] == pytest.approx(
        on_est.core_hours, rel=1e-5
    )
    text = _plan(runner, [off_file, "-j", "2"]).stdout
    assert "with search.safe_run_stop: on" in text
    text_on = _plan(runner, [on_file, "-j", "2"]).stdout
    assert "without the safe-run stop" in text_on
