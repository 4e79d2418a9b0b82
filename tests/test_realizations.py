"""Realizations (issue 9): K track-irregularity samples (and optionally train entry phases) per
case, the record's limit state at a quantile of their limits, every realization kept.

A study with one realization is the single-sample study (realization 0 uses the study's own
seed and entry position), so its results do not change; realization seeds are reproducible;
an interrupted K = 3 study resumes to the results of an uninterrupted one."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from test_engine import TINY, CaseCounter, assert_same_results, write_study

from railquake_cli.cli.main import cli
from railquake_cli.results import CASE_DONE, CASE_PENDING, read_results
from railquake_cli.study.case import realization_seed, realization_setup
from railquake_cli.study.config import load_study
from railquake_cli.study.engine import RunOptions, run_study

K3 = TINY.replace("search: {steps: 3}", "search: {steps: 3, realizations: 3}")
PER_REALIZATION = ("realization_limit_pga_g", "realization_state", "realization_measures")


def test_realization_seeds_are_reproducible_and_distinct():
    assert realization_seed(2021, 0) == 2021
    seeds = [realization_seed(2021, k) for k in range(1, 6)]
    assert seeds == [realization_seed(2021, k) for k in range(1, 6)]
    assert len(set(seeds)) == 5 and 2021 not in seeds
    assert realization_seed(7, 1) != realization_seed(2021, 1)


def test_entry_phase_moves_the_train_by_a_fraction_of_a_span():
    from railquake_cli.model.params import ModelParams

    p = ModelParams()
    same, off0 = realization_setup(p, 0, 4, ("irregularity", "entry_phase"))
    assert same is p and off0 == 0.0
    p2, off = realization_setup(p, 2, 4, ("entry_phase",))
    assert off == pytest.approx(0.5 * p.bridge.span_m) and p2.track.seed == p.track.seed
    p3, off3 = realization_setup(p, 1, 4, ("irregularity",))
    assert off3 == 0.0 and p3.track.seed == realization_seed(p.track.seed, 1)


@pytest.fixture(scope="module")
def k3_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("k3")
    one = run_study(load_study(write_study(d, TINY, "one.yaml")), d / "one.h5", RunOptions())
    three = run_study(load_study(write_study(d, K3, "three.yaml")), d / "three.h5", RunOptions())
    assert one.status == three.status == "complete"
    return d / "one.h5", d / "three.h5", d


def test_one_realization_is_the_single_sample_study_and_the_median_is_chosen(k3_run):
    one_path, three_path, _ = k3_run
    one, three = read_results(one_path), read_results(three_path)
    assert one.realizations == 1 and one.realization_limit_pga_g is None
    assert three.realizations == 3
    lim = three.realization_limit_pga_g
    assert lim is not None and lim.shape == one.limit_pga_g.shape + (3,)
    # realization 0 is the single-sample study, bit for bit
    np.testing.assert_array_equal(lim[..., 0], one.limit_pga_g)
    assert three.realization_measures is not None
    np.testing.assert_array_equal(three.realization_measures[..., 0, :], one.measure_values)
    # the case's limit state is the median realization's: its limit, its measures
    assert np.all(three.state == CASE_DONE)
    np.testing.assert_array_equal(three.limit_pga_g, np.median(lim, axis=-1))
    chosen = three.realization_chosen
    assert chosen is not None
    picked = np.take_along_axis(three.realization_measures, chosen[..., None, None], axis=3)
    np.testing.assert_array_equal(picked[..., 0, :], three.measure_values)
    # the irregularity sample matters: some realization differs from realization 0
    assert np.any(lim[..., 1:] != lim[..., :1])


def test_status_and_rank_report_the_realizations(k3_run):
    _, three_path, _ = k3_run
    runner = CliRunner()
    st = json.loads(runner.invoke(cli, ["status", str(three_path), "--json"]).stdout)
    assert st["realizations"] == 3
    out = runner.invoke(cli, ["rank", str(three_path), "--json", "--bootstrap", "100"])
    doc = json.loads(out.stdout)
    wc = np.asarray(doc["within_record_cov"]["PA"], dtype=float)
    assert wc.shape == (2, 2) and np.all(np.isfinite(wc)) and np.all(wc >= 0)
    assert set(doc["noise_dominated"]) == {"200", "300"}
    text = runner.invoke(cli, ["rank", str(three_path), "--bootstrap", "0"]).stdout
    assert "within-record COV over 3 realizations" in text


def test_interrupted_k3_study_resumes_to_the_same_results(k3_run):
    """An interrupted K = 3 study resumes to the uninterrupted run's results and realizations,
    bit for bit (one machine, one build: docs/results-format.md, "Reproducibility")."""
    _, three_path, d = k3_run
    study = load_study(d / "three.yaml")
    path = d / "resumed.h5"
    counter = CaseCounter()
    first = run_study(study, path, RunOptions(), counter, should_stop=lambda: counter.n >= 3)
    assert first.status == "partial"
    assert read_results(path).count(CASE_PENDING) == 5
    assert run_study(study, path, RunOptions()).status == "complete"
    assert_same_results(three_path, path)
    a, b = read_results(three_path), read_results(path)
    for name in PER_REALIZATION:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_kill_9_mid_k3_study_then_resume(k3_run):
    """kill -9 a real `rq run` of the K = 3 study after some cases, then resume: the realization
    datasets survive the rebuild and the results equal the uninterrupted run's."""
    import signal
    import subprocess
    import sys
    import time

    _, three_path, d = k3_run
    out, log = d / "killed.h5", d / "killed.log"
    proc = subprocess.Popen(
        [sys.executable, "-m", "railquake_cli", "run", str(d / "three.yaml"), "-o", str(out)]
        + ["-q", "--log", str(log)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if log.exists() and log.read_text().count(": done") >= 2:
            break
        time.sleep(0.05)
    killed = proc.poll() is None
    if killed:
        proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert killed, "the study finished before it could be killed"
    partial = read_results(out)
    assert 0 < int(np.count_nonzero(partial.state != CASE_PENDING)) < partial.state.size
    resumed = subprocess.run(
        [sys.executable, "-m", "railquake_cli", "run", str(d / "three.yaml"), "-o", str(out)]
        + ["-q"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert resumed.returncode == 0, resumed.stderr
    assert_same_results(three_path, out)
    a, b = read_results(three_path), read_results(out)
    for name in PER_REALIZATION:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_the_limit_mode_is_recorded_and_reported(k3_run):
    """How the criterion fired just above each limit (issue 9 item 7) is stored per case and
    `rq status` shows the mix."""
    _, three_path, _ = k3_run
    res = read_results(three_path)
    assert res.limit_mode is not None
    allowed = {"wheel_lift", "flange_climb", "lateral_force", "unloading", "wheelset_force"}
    assert set(res.limit_mode[res.state == CASE_DONE].ravel()) <= allowed
    st = json.loads(CliRunner().invoke(cli, ["status", str(three_path), "--json"]).stdout)
    assert sum(st["limit_modes"].values()) == st["cases_done"]
