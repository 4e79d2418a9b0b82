"""`rq rank`, `rq limits`, `rq check`, `rq track` on constructed results files (real HDF5)."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from test_reduce_factory import (
    CONSISTENT_SCALES,
    KNOWN_PERIODS,
    KNOWN_SPEEDS,
    TRACK_DT_S,
    base_track_accel,
    build_consistent_results,
    build_known_results,
    known_centre,
    known_cov,
    known_limit,
    raw_track_accel,
)

from railquake_cli import G_MPS2
from railquake_cli.cli.main import cli
from railquake_cli.measures import MEASURE_NAMES, MeasureOptions, intensity_measures
from railquake_cli.records import read_at2, write_at2
from railquake_cli.study import results as study_results  # the one-release re-export

NAMES = list(MEASURE_NAMES)
HI, PSD, PD = NAMES.index("HI"), NAMES.index("PSD"), NAMES.index("PD")


@pytest.fixture(scope="module")
def known(tmp_path_factory):
    return build_known_results(tmp_path_factory.mktemp("known") / "known.h5")


@pytest.fixture(scope="module")
def consistent(tmp_path_factory):
    return build_consistent_results(tmp_path_factory.mktemp("consistent") / "consistent.h5")


def run(runner, args, code=0):
    result = runner.invoke(cli, args, catch_exceptions=False)
    assert result.exit_code == code, (result.exit_code, result.output, result.stderr)
    assert "Traceback" not in result.output + result.stderr
    return result


def run_json(runner, args, code=0):
    return json.loads(run(runner, args + ["--json"], code).stdout)


def test_the_old_results_module_re_exports_the_results_layer():
    """railquake_cli.study.results stays one release as a re-export of railquake_cli.results."""
    from railquake_cli import results

    assert study_results.__all__ == results.__all__
    for name in results.__all__:
        assert getattr(study_results, name) is getattr(results, name), name
    assert results.STATE_NAMES == {
        results.CASE_PENDING: "pending",
        results.CASE_DONE: "done",
        results.CASE_CENSORED: "censored",
        results.CASE_FAILED: "failed",
        results.CASE_UNSAFE_AT_ZERO: "unsafe-at-zero",
    }


# --- rq rank -------------------------------------------------------------------------------


def test_rank_json_closed_form(runner, known):
    doc = run_json(runner, ["rank", str(known)])
    assert doc["speeds_kmh"] == KNOWN_SPEEDS and doc["periods_s"] == KNOWN_PERIODS
    assert doc["measures"] == NAMES
    cov = known_cov()
    for i, m in enumerate(NAMES):
        np.testing.assert_allclose(np.array(doc["cov"][m]), cov[:, :, i], rtol=1e-9)
        assert len(doc["cov"][m]) == 2 and len(doc["cov"][m][0]) == 5
    # ranking per period by mean COV over speeds (= 1.05 x the base COV)
    assert doc["ranking"]["0.1"][:3] == ["HI", "PSD", "PD"]
    assert doc["ranking"]["0.7"][:2] == ["PD", "PSD"]
    assert doc["ranking"]["0.9"][:2] == ["PSD", "PD"]
    # PD and HI tie at 0.5 s (0.315): equal mean rank too, so the file's order decides
    assert doc["ranking"]["0.5"][:3] == ["PSD", "PD", "HI"]
    assert doc["per_period_best"] == {
        "0.1": "HI",
        "0.3": "HI",
        "0.5": "PSD",
        "0.7": "PD",
        "0.9": "PSD",
    }
    bands = [(b["from_s"], b["to_s"], b["measure"]) for b in doc["bands"]]
    assert bands == [(0.1, pytest.approx(0.4), "HI"), (pytest.approx(0.4), 0.9, "PSD")]
    assert doc["bands_cost"] == pytest.approx(4 + 0.20 / 0.19)
    assert np.all(np.array(doc["counts"]["n_used"]) == 3)
    assert np.all(np.array(doc["counts"]["n_censored"]) == 1)
    assert np.all(np.array(doc["counts"]["n_failed"]) == 1)


def test_rank_max_bands_one_and_single_speed(runner, known):
    doc = run_json(runner, ["rank", str(known), "--max-bands", "1"])
    # one band: J(HI) = 1 + 1 + 1.5 + 0.3/0.19 + 2 beats J(PSD) = 4 + 4 + 1 + 0.2/0.19 + 1
    assert [b["measure"] for b in doc["bands"]] == ["HI"]
    assert doc["bands_cost"] == pytest.approx(5.5 + 0.3 / 0.19)
    doc = run_json(runner, ["rank", str(known), "--speed", "300"])
    assert doc["speeds_kmh"] == [300.0]
    np.testing.assert_allclose(doc["cov"]["HI"], [known_cov()[1, :, HI]], rtol=1e-9)
    res = run(runner, ["rank", str(known), "--speed", "250"], code=2)
    assert "not a studied speed" in res.stderr


def test_rank_csv_and_table(runner, known):
    out = run(runner, ["rank", str(known), "--csv"]).stdout
    rows = list(csv.DictReader(io.StringIO(out)))
    assert len(rows) == 2 * 5 * 15
    row = next(
        r
        for r in rows
        if r["speed_kmh"] == "300.0" and r["period_s"] == "0.7" and r["measure"] == "PD"
    )
    assert float(row["cov"]) == pytest.approx(known_cov()[1, 3, PD])
    assert row["rank_at_period"] == "1" and row["n_censored"] == "1"
    text = run(runner, ["rank", str(known)]).stdout
    assert "Recommended measures per period band" in text and "0.1-0.4 s" in text
    assert "Per-period best" in text


# --- rq limits -----------------------------------------------------------------------------


def test_limits_json_at_studied_period(runner, known):
    doc = run_json(runner, ["limits", "--period", "0.7", "--results", str(known)])
    assert doc["measure"] == "PSD" and doc["unit"] == "m" and doc["period_s"] == 0.7
    assert doc["interpolated"] is False
    lim = known_limit()
    assert set(doc["limits"]) == {"200", "300"}
    for j, v in enumerate(("200", "300")):
        assert doc["limits"][v] == pytest.approx(lim[j, 3, PSD], rel=1e-12)
        assert doc["median"][v] == pytest.approx(known_centre()[j, 3, PSD], rel=1e-12)
        assert doc["n_records"][v] == 3
        assert doc["fragility"][v]["beta"] > 0
        assert doc["governing_record"][v] == ["REC0"]  # sigma = -1: the smallest value


def test_limits_interpolate_between_periods_and_refuse_outside(runner, known):
    doc = run_json(runner, ["limits", "--period", "0.2", "--results", str(known)])
    lim = known_limit()
    assert doc["measure"] == "HI" and doc["interpolated"] is True
    assert doc["between_periods_s"] == [0.1, 0.3]
    assert doc["governing_record"]["300"] == ["REC0"]
    assert doc["limits"]["200"] == pytest.approx(0.5 * (lim[0, 0, HI] + lim[0, 1, HI]))
    # 0.65 s: PSD band (0.4-0.9 s), three quarters of the way from 0.5 s to 0.7 s
    doc = run_json(runner, ["limits", "--period", "0.65", "--results", str(known)])
    assert doc["measure"] == "PSD"
    assert doc["limits"]["300"] == pytest.approx(0.25 * lim[1, 2, PSD] + 0.75 * lim[1, 3, PSD])
    # a band edge belongs to the upper band
    assert (
        run_json(runner, ["limits", "--period", "0.4", "--results", str(known)])["measure"] == "PSD"
    )
    for bad in ("0.05", "0.95"):
        res = run(runner, ["limits", "--period", bad, "--results", str(known)], code=2)
        assert "outside the studied periods" in res.stderr
    text = run(runner, ["limits", "--period", "0.2", "--results", str(known)])
    assert "interpolated" in text.stderr


def test_limits_measure_speed_and_formats(runner, known):
    lim = known_limit()
    doc = run_json(
        runner,
        ["limits", "--period", "0.5", "--measure", "pd", "--speed", "250", "--results", str(known)],
    )
    assert doc["measure"] == "PD" and doc["unit"] == "m"
    # 250 km/h lies between 200 and 300: the smaller (300 km/h) limit governs
    assert doc["limits"] == {"250": pytest.approx(lim[1, 2, PD])}
    assert doc["governing_speed_kmh"] == {"250": 300.0}
    res = run(
        runner, ["limits", "--period", "0.5", "--measure", "XYZ", "--results", str(known)], code=2
    )
    assert "unknown measure 'XYZ'" in res.stderr and "PSD" in res.stderr and "HI" in res.stderr
    res = run(
        runner, ["limits", "--period", "0.5", "--speed", "450", "--results", str(known)], code=2
    )
    assert "outside the studied speeds" in res.stderr
    md = run(runner, ["limits", "--period", "0.5", "--results", str(known), "--markdown"]).stdout
    assert "| speed [km/h] | limit [m] |" in md and md.count("\n| 2") + md.count("\n| 3") == 2
    rows = list(
        csv.DictReader(
            io.StringIO(
                run(runner, ["limits", "--period", "0.5", "--results", str(known), "--csv"]).stdout
            )
        )
    )
    assert [r["speed_kmh"] for r in rows] == ["200.0", "300.0"]
    assert float(rows[0]["limit"]) == pytest.approx(lim[0, 2, PSD])
    run(runner, ["limits", "--period", "0.5", "--results", str(known), "--csv", "--json"], code=2)


def test_limits_results_default_and_env(runner, known, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("RQ_RESULTS", raising=False)
    res = run(runner, ["limits", "--period", "0.5"], code=2)
    assert "no results file" in res.stderr and "--results" in res.stderr
    monkeypatch.setenv("RQ_RESULTS", str(known))
    assert run_json(runner, ["limits", "--period", "0.5"])["measure"] == "PSD"
    monkeypatch.setenv("RQ_RESULTS", str(tmp_path / "gone.h5"))
    assert "RQ_RESULTS" in run(runner, ["limits", "--period", "0.5"], code=2).stderr
    monkeypatch.delenv("RQ_RESULTS")
    (tmp_path / "results.h5").write_bytes((known).read_bytes())
    assert run_json(runner, ["limits", "--period", "0.5"])["measure"] == "PSD"


def test_bad_results_files_exit_2(runner, tmp_path):
    res = run(runner, ["rank", str(tmp_path / "missing.h5")], code=2)
    assert "missing.h5" in res.stderr
    bogus = tmp_path / "bogus.h5"
    bogus.write_text("not hdf5\n")
    assert "bogus.h5" in run(runner, ["rank", str(bogus)], code=2).stderr


# --- rq track -> rq check ------------------------------------------------------------------


def _stored(path, record, j, k, measure):
    res = study_results.read_results(path)
    return float(res.measure_values[res.record_ids.index(record), j, k, NAMES.index(measure)])


def test_track_export_round_trip_and_verdicts(runner, consistent, tmp_path):
    lim = run_json(
        runner, ["limits", "--period", "0.7", "--speed", "300", "--results", str(consistent)]
    )
    assert lim["governing_record"] == {"300": ["REC0"]}
    out = tmp_path / "rec0.AT2"
    info = run_json(
        runner,
        [
            "track",
            str(consistent),
            "--record",
            "REC0",
            "--speed",
            "300",
            "--period",
            "0.7",
            "-o",
            str(out),
        ],
    )
    assert info["npts"] == 600 and info["dt_s"] == TRACK_DT_S
    rec = read_at2(out)
    np.testing.assert_allclose(rec.accel_g * G_MPS2, base_track_accel(1, 1), rtol=1e-6, atol=1e-6)
    # REC0 gives every minimum: the check reproduces the stored measure, ratio 1, not exceeded
    args = ["check", str(out), "--period", "0.7", "--speed", "300", "--results", str(consistent)]
    doc = run_json(runner, args + ["--fail-on-exceed"])
    stored = _stored(consistent, "REC0", 1, 1, doc["measure"])
    assert doc["value"] == pytest.approx(stored, rel=1e-12)
    assert doc["limit"] == pytest.approx(stored, rel=1e-15)
    assert doc["ratio"] == pytest.approx(1.0, abs=1e-12) and doc["exceeded"] is False
    assert "already conditioned" in doc["conditioning"]
    for m in ("PSD", "HI", "PD", "AI"):
        d = run_json(runner, args + ["--measure", m])
        assert d["value"] == pytest.approx(_stored(consistent, "REC0", 1, 1, m), rel=1e-12)
        assert d["exceeded"] is False
    # a scaled-up copy exceeds (exit 3 only with --fail-on-exceed); a scaled-down one passes
    up = tmp_path / "up.AT2"
    write_at2(up, rec.accel_g * 1.05, rec.meta.dt_s, title=rec.meta.title)
    args_up = ["check", str(up), "--period", "0.7", "--speed", "300", "--results", str(consistent)]
    d = run_json(runner, args_up)
    assert d["exceeded"] is True
    expected_ratio = 1.05**2 if d["measure"] == "AI" else 1.05
    assert d["ratio"] == pytest.approx(expected_ratio, rel=1e-9)
    run(runner, args_up + ["--fail-on-exceed"], code=3)
    table = run(runner, args_up, code=0).stdout
    assert "EXCEEDED" in table
    down = tmp_path / "down.AT2"
    write_at2(down, rec.accel_g * 0.9, rec.meta.dt_s, title=rec.meta.title)
    d = run_json(
        runner,
        [
            "check",
            str(down),
            "--period",
            "0.7",
            "--speed",
            "300",
            "--results",
            str(consistent),
            "--fail-on-exceed",
        ],
    )
    assert d["exceeded"] is False and d["ratio"] < 1


def test_check_other_record_exceeds_the_minimum(runner, consistent, tmp_path):
    out = tmp_path / "rec2.AT2"
    run(
        runner,
        [
            "track",
            str(consistent),
            "--record",
            "REC2",
            "--speed",
            "200",
            "--period",
            "0.3",
            "-o",
            str(out),
        ],
    )
    d = run_json(
        runner,
        [
            "check",
            str(out),
            "--period",
            "0.3",
            "--speed",
            "200",
            "--results",
            str(consistent),
            "--measure",
            "PSD",
        ],
    )
    assert d["ratio"] == pytest.approx(CONSISTENT_SCALES[2] / CONSISTENT_SCALES[0], rel=1e-9)
    assert d["exceeded"] is True


def _study_conditioned(accel):
    from railquake_cli.measures.conditioning import Conditioning, condition_track

    out, dt = condition_track(accel, TRACK_DT_S, Conditioning(20.0, 4, None))
    return out, dt


def test_check_interpolated_period_and_speed(runner, consistent, tmp_path):
    raw = 1.2 * raw_track_accel(0, 1)
    path = tmp_path / "deck.AT2"
    write_at2(path, raw / G_MPS2, TRACK_DT_S, title="my bridge deck, design earthquake")
    d = run_json(
        runner,
        [
            "check",
            str(path),
            "--period",
            "0.5",
            "--speed",
            "250",
            "--results",
            str(consistent),
            "--measure",
            "PSD",
        ],
    )
    conditioned, dt = _study_conditioned(raw)
    value = intensity_measures(conditioned, dt, 0.5, MeasureOptions())["PSD"]
    res = study_results.read_results(consistent)
    m = NAMES.index("PSD")
    mins = np.nanmin(np.where(res.state[..., None] == 1, res.measure_values, np.nan), axis=0)[
        ..., m
    ]
    lim_by_speed = 0.5 * (mins[:, 0] + mins[:, 1])  # 0.5 s is halfway between 0.3 and 0.7
    assert d["interpolated"] is True
    assert "20 Hz" in d["conditioning"]
    assert d["value"] == pytest.approx(value, rel=1e-12)
    assert d["limit"] == pytest.approx(lim_by_speed.min(), rel=1e-12)  # governing neighbour speed
    assert d["governing_speed_kmh"] == float(np.array([200.0, 300.0])[np.argmin(lim_by_speed)])
    res2 = run(
        runner,
        ["check", str(path), "--period", "0.5", "--speed", "400", "--results", str(consistent)],
        code=2,
    )
    assert "outside the studied speeds" in res2.stderr
    res3 = run(
        runner,
        ["check", str(path), "--period", "0.8", "--speed", "300", "--results", str(consistent)],
        code=2,
    )
    assert "outside the studied periods" in res3.stderr


def test_check_conditions_raw_records_as_the_study(runner, consistent, tmp_path):
    # the raw (unfiltered) track acceleration of REC0 at (300 km/h, 0.7 s) as CSV: rq check
    # low-passes it as the study did, so it reproduces the stored measures (ratio 1)
    raw = raw_track_accel(1, 1)
    t = np.arange(raw.size) * TRACK_DT_S
    common = ["--period", "0.7", "--speed", "300", "--results", str(consistent)]
    p_si = tmp_path / "deck_si.csv"
    p_si.write_text(
        "time_s,accel_mps2\n"
        + "".join(f"{a!r},{b!r}\n" for a, b in zip(t.tolist(), raw.tolist(), strict=True))
    )
    p_g = tmp_path / "deck_g.csv"
    p_g.write_text(
        "# time [s], accel [g]\n"
        + "".join(f"{a!r}, {b / G_MPS2!r}\n" for a, b in zip(t.tolist(), raw.tolist(), strict=True))
    )
    for m in ("PSD", "PA", "HI"):
        stored = _stored(consistent, "REC0", 1, 1, m)
        d1 = run_json(runner, ["check", str(p_si), "--units", "m/s2", "--measure", m] + common)
        d2 = run_json(runner, ["check", str(p_g), "--units", "g", "--measure", m] + common)
        # the stored measures are of the float32-stored record: equal to float32 round-off
        assert d1["value"] == pytest.approx(stored, rel=1e-6)
        assert d2["value"] == pytest.approx(stored, rel=1e-6)
        assert not d1["exceeded"] and not d2["exceeded"]
    # without the low-pass the 30 Hz content stays in the peak acceleration
    d = run_json(
        runner,
        ["check", str(p_si), "--units", "m/s2", "--measure", "PA", "--condition", "none"] + common,
    )
    assert (
        d["value"] > 1.01 * _stored(consistent, "REC0", 1, 1, "PA") and d["conditioning"] == "none"
    )
    common += ["--measure", "PSD"]
    res = run(runner, ["check", str(p_si)] + common, code=2)
    assert "--units" in res.stderr
    bad = tmp_path / "bad.csv"
    bad.write_text("t,a\n0,1\n0.01,x\n")
    assert "bad.csv:3" in run(runner, ["check", str(bad), "--units", "g"] + common, code=2).stderr
    uneven = tmp_path / "uneven.csv"
    uneven.write_text("0,1\n0.01,2\n0.03,1\n")
    assert (
        "uniformly" in run(runner, ["check", str(uneven), "--units", "g"] + common, code=2).stderr
    )
    only_header = tmp_path / "header.csv"
    only_header.write_text("time,accel\nnp(0),np(1)\n")
    assert (
        "header.csv:2"
        in run(runner, ["check", str(only_header), "--units", "g"] + common, code=2).stderr
    )
    assert (
        "no such file" in run(runner, ["check", str(tmp_path / "none.AT2")] + common, code=2).stderr
    )
    at2 = tmp_path / "deck.AT2"
    write_at2(at2, raw / G_MPS2, TRACK_DT_S)
    assert (
        "CSV records only"
        in run(runner, ["check", str(at2), "--units", "m/s2"] + common, code=2).stderr
    )


def test_track_refuses_cases_without_a_limit_state(runner, consistent, tmp_path):
    out = tmp_path / "x.AT2"
    res = run(
        runner,
        [
            "track",
            str(consistent),
            "--record",
            "REC3",
            "--speed",
            "300",
            "--period",
            "0.7",
            "-o",
            str(out),
        ],
        code=2,
    )
    assert "censored" in res.stderr and not out.exists()
    res = run(
        runner,
        [
            "track",
            str(consistent),
            "--record",
            "NOPE",
            "--speed",
            "300",
            "--period",
            "0.7",
            "-o",
            str(out),
        ],
        code=2,
    )
    assert "NOPE" in res.stderr
    res = run(
        runner,
        [
            "track",
            str(consistent),
            "--record",
            "REC0",
            "--speed",
            "300",
            "--period",
            "0.5",
            "-o",
            str(out),
        ],
        code=2,
    )
    assert "period" in res.stderr


@pytest.mark.parametrize("command", ["rank", "limits", "check", "track", "plot"])
def test_help_ends_with_an_example(runner, command):
    text = run(runner, [command, "--help"]).output
    assert "Example:" in text
    assert text.rstrip().splitlines()[-1].strip().startswith("rq ")


def test_velocity_and_displacement_files_are_checked(runner, consistent, tmp_path):
    """--velocity / --displacement go together, must match the acceleration's samples, and
    `rq track` refuses to write them for a case that holds none."""
    from railquake_cli.records import write_peer_series

    raw = raw_track_accel(1, 1)
    at2 = tmp_path / "deck.AT2"
    write_at2(at2, raw / G_MPS2, TRACK_DT_S, title="deck")
    vt2 = tmp_path / "deck.VT2"
    write_peer_series(vt2, np.zeros(raw.size), TRACK_DT_S, "velocity")
    short = tmp_path / "short.DT2"
    write_peer_series(short, np.zeros(raw.size - 1), TRACK_DT_S, "displacement")
    common = ["--period", "0.7", "--speed", "300", "--results", str(consistent)]
    res = run(runner, ["check", str(at2), "--velocity", str(vt2)] + common, code=2)
    assert "--velocity and --displacement go together" in res.stderr
    res = run(
        runner,
        ["check", str(at2), "--velocity", str(vt2), "--displacement", str(short)] + common,
        code=2,
    )
    assert "short.DT2" in res.stderr and f"expected the acceleration record's {raw.size}" in (
        res.stderr
    )
    res = run(
        runner,
        ["check", str(at2), "--velocity", str(vt2), "--displacement", str(vt2)] + common,
        code=2,
    )
    assert "deck.VT2: line 3" in res.stderr
    args = ["track", str(consistent), "--record", "REC0", "--speed", "300", "--period", "0.7"]
    res = run(
        runner,
        args + ["-o", str(tmp_path / "t.AT2"), "--velocity", str(tmp_path / "t.VT2")],
        code=2,
    )
    assert "holds no track velocity" in res.stderr
