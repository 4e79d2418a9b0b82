"""The harmonic-threshold study's records (research/harmonic/threshold.py): the acceleration
is the exact second derivative of the tapered sine displacement (so the ground starts and ends
at rest and its displacement is the sine), the AT2 files read back through rq's PEER reader
sample for sample, and the hand check's arithmetic."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from railquake_cli import G_MPS2
from railquake_cli.model.track_record import ground_velocity_displacement
from railquake_cli.records import load_record
from research.harmonic import threshold as ht


@pytest.mark.parametrize("freq", [0.1, 0.5, 2.0, 8.0])
def test_acceleration_integrates_to_the_tapered_sine(freq):
    a = ht.harmonic_accel_g(freq)
    assert np.max(np.abs(a)) == pytest.approx(1.0)
    ramp, steady = ht.ramp_steady_s(freq)
    t = np.arange(a.size) * ht.DT_S
    v, d = ground_velocity_displacement(a * G_MPS2, ht.DT_S)
    # the displacement of the steady part: amplitude (peak a) / ω², in phase with sin ωt
    om = 2 * math.pi * freq
    steady_sel = (t > ramp) & (t < ramp + steady)
    # the peak of a is reached in the steady part only when the ramp's own terms stay below
    # ω² (two cycles of ramp at least); the steady displacement is then -a/ω²
    amp = np.max(np.abs(a[steady_sel])) * G_MPS2 / om**2
    expect = amp * np.sin(om * t[steady_sel])
    # the tolerance: the linear interpolation between samples of a sine of ω·dt per sample
    # (the engine's and the record's representation) drifts by O((ω·dt)²) of the amplitude
    tol = 1e-3 + (om * ht.DT_S) ** 2
    assert np.max(np.abs(d[steady_sel] - expect)) < tol * amp
    # at rest at the end: no velocity, no displacement left (up to the integration's error)
    assert abs(v[-1]) < 1e-9 * amp * om
    assert abs(d[-1]) < tol * amp


def test_at2_files_read_back(tmp_path):
    study = ht.write_records(tmp_path)
    assert study.is_file() and "peer:." in study.read_text()
    for f in (ht.FREQUENCIES_HZ[0], ht.FREQUENCIES_HZ[-1]):
        rec = load_record(str(tmp_path / f"{ht.record_id(f)}.AT2"))
        assert rec.meta.dt_s == pytest.approx(ht.DT_S)
        # the file holds 8 significant digits
        np.testing.assert_allclose(rec.accel_g, ht.harmonic_accel_g(f), rtol=0, atol=1e-7)


def test_quasi_static_hand_check():
    hc = ht.quasi_static_pa_g(0.8)
    a, h, b = hc["pa_g"], hc["h_cg_m"], hc["b_m"]
    # the formula it solves: Q/P = 2a / (1 + a·h/b)
    assert 2 * a / (1 + a * h / b) == pytest.approx(0.8, rel=1e-3)
    # the car's centre of gravity lies between the wheelsets' axle height and the body's
    assert 0.46 < h < 0.46 + 0.185 + 0.39 + 0.569


DOCS = Path(__file__).resolve().parent.parent / "docs" / "reproduction"
SENS = DOCS / "sensitivity"


@pytest.mark.skipif(not (SENS / "harmonic" / "cases.csv").is_file(), reason="not committed")
def test_committed_threshold_spectra_are_what_the_code_computes():
    from research.reproduction.reduction import harmonic_threshold

    committed = json.loads((SENS / "harmonic-threshold.json").read_text())
    assert committed == json.loads(json.dumps(harmonic_threshold(DOCS)))
    assert committed["band_hz"] == [0.3, 2.0]  # the car body's lower sway mode included
    cells = {(r["period_s"], r["speed_kmh"]): r for r in committed["band_cov_by_speed"]}
    # the findings: at 150 km/h PV's threshold is flatter than PA's at every period, at
    # 350 km/h PA's flatter than PV's; PD's is never the flattest
    for t in ht.PERIODS_S:
        c150, c350 = cells[(t, 150.0)]["band"]["cov"], cells[(t, 350.0)]["band"]["cov"]
        assert c150["PV"] < c150["PA"] and c350["PA"] < c350["PV"]
    for r in committed["band_cov_by_speed"]:
        if r["band"]["cov"] is not None:
            assert r["band"]["order_without_duration_measures"][0] != "PD"
            assert 0.3 in r["band"]["frequencies_hz"]


def test_band_statistics_of_made_up_thresholds(tmp_path):
    """reduce on a made-up export: a PA threshold constant over the frequencies (COV 0), PV
    = PA/(2πf) (the sine's own ratio), so the PA − PV difference and its leave-one-out range
    are minus PV's COV over the band's sines; sines outside the band or safe at 1 g count not."""
    import csv

    freqs = ht.FREQUENCIES_HZ
    cols = [ht.COLUMNS[m] for m in ht.MEASURES]
    with open(tmp_path / "cases.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["record", "speed_kmh", "period_s", "state", "limit_pga_g", *cols])
        for f in freqs:
            pa = 0.2
            pv = pa * 9.81 / (2 * math.pi * f)
            vals = {m: 1.0 + f for m in ht.MEASURES}
            vals.update(PA=pa, PV=pv)
            state = "censored" if f == 2.0 else "done"
            w.writerow([ht.record_id(f), 200.0, 0.9, state, 0.2,
                        *[vals[m] for m in ht.MEASURES]])  # fmt: skip
    doc = ht.reduce(tmp_path)
    (cell,) = doc["band_cov_by_speed"]
    band = cell["band"]
    assert band["frequencies_hz"] == [0.3, 0.5, 0.7, 1.0, 1.4]
    pv = np.array([0.2 * 9.81 / (2 * math.pi * f) for f in band["frequencies_hz"]])
    cov_pv = float(np.std(pv, ddof=1) / np.mean(pv))
    assert band["cov"]["PA"] == 0.0 and band["cov"]["PV"] == round(cov_pv, 3)
    assert band["pair_difference"] == round(-cov_pv, 3)
    loo = [-float(np.std(np.delete(pv, i), ddof=1) / np.mean(np.delete(pv, i))) for i in range(5)]
    assert band["pair_difference_leave_one_out"] == [round(min(loo), 3), round(max(loo), 3)]
    assert cell["compare_band"]["frequencies_hz"] == [0.5, 0.7, 1.0, 1.4]
    assert cell["compare_band"]["pair_difference_leave_one_out"] is not None


def test_the_band_cov_is_the_librarys_rule_and_needs_three_sines(tmp_path):
    """The band COVs are rq threshold's (threshold_spectra); with three sines in a band a
    leave-one-out COV would rest on two, which the rule refuses: no leave-one-out range."""
    import csv

    cols = [ht.COLUMNS[m] for m in ht.MEASURES]
    with open(tmp_path / "cases.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["record", "speed_kmh", "period_s", "state", "limit_pga_g", *cols])
        for f in ht.FREQUENCIES_HZ:
            state = "done" if f in (0.3, 0.5, 0.7, 1.0) else "censored"
            w.writerow([ht.record_id(f), 250.0, 0.9, state, 0.2 + f,
                        *[(1.0 + f) ** (q % 3) for q in range(len(cols))]])  # fmt: skip
    (cell,) = ht.reduce(tmp_path)["band_cov_by_speed"]
    x = np.array([[(1.0 + f) ** (q % 3) for q in range(len(cols))] for f in (0.3, 0.5, 0.7, 1.0)])
    assert cell["band"]["cov"] == {
        m: round(float(np.std(x[:, q], ddof=1) / np.mean(x[:, q])), 3)
        for q, m in enumerate(ht.MEASURES)
    }
    assert cell["band"]["pair_difference_leave_one_out"] is not None
    assert cell["compare_band"]["frequencies_hz"] == [0.5, 0.7, 1.0]
    assert cell["compare_band"]["cov"] is not None
    assert cell["compare_band"]["pair_difference_leave_one_out"] is None


@pytest.mark.skipif(not (SENS / "harmonic-resonant").is_dir(), reason="not committed")
def test_committed_resonant_comparison_and_its_table():
    folders = sorted(p.parent for p in (SENS / "harmonic-resonant").glob("T*/cases.csv"))
    doc = ht.compare_resonant(folders, DOCS / "limits.csv")
    doc["grid"] = "docs/reproduction/limits.csv"
    committed = json.loads((SENS / "harmonic-resonant.json").read_text())
    assert committed == json.loads(json.dumps(doc))
    from research.reproduction.document import RESONANT_BEGIN, RESONANT_END

    text = (DOCS.parent / "reproduction.md").read_text(encoding="utf-8")
    table = text.split(RESONANT_BEGIN, 1)[1].split(RESONANT_END, 1)[0].strip()
    assert table == ht.resonant_markdown(committed)


@pytest.mark.skipif(not (SENS / "harmonic" / "cases.csv").is_file(), reason="not committed")
def test_the_documents_threshold_tables_are_the_committed_spectra():
    from research.reproduction.document import BAND_BEGIN, BAND_END, SPECTRA_BEGIN, SPECTRA_END

    doc = json.loads((SENS / "harmonic-threshold.json").read_text())
    text = (DOCS.parent / "reproduction.md").read_text(encoding="utf-8")
    table = text.split(SPECTRA_BEGIN, 1)[1].split(SPECTRA_END, 1)[0].strip()
    assert table == ht.spectra_markdown(doc, 0.1)
    table = text.split(BAND_BEGIN, 1)[1].split(BAND_END, 1)[0].strip()
    assert table == ht.band_markdown(doc, doc["grid_comparison"])


def test_resonant_ratio_of_a_grid_against_itself(tmp_path):
    """compare_resonant on a made-up grid whose medians are 2× the resonant thresholds: every
    ratio is 2 and its range collapses."""
    import csv

    res = tmp_path / "T0.9"
    res.mkdir()
    cols = [f"{m}_{ht.UNITS[m]}" for m in ht.MEASURES]
    with open(res / "cases.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["record", "speed_kmh", "period_s", "state", "limit_pga_g", *cols])
        for v in (100.0, 200.0, 300.0):
            w.writerow(["RES_T0p9", v, 0.9, "done", 0.1, *[1.0 + v / 100] * len(cols)])
    with open(tmp_path / "limits.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "speed_kmh",
                "period_s",
                "measure",
                "unit",
                "min_over_records",
                "q05",
                "median",
                "records",
            ]
        )
        for v in (100, 200, 300):
            for m in ht.MEASURES:
                w.writerow([v, 0.9, m, ht.UNITS[m], 1, 1, 2 * (1.0 + v / 100), 40])
    doc = ht.compare_resonant([res], tmp_path / "limits.csv")
    for r in doc["measures"]:
        assert r["by_period"] == {"0.9": 2.0}
        assert r["geometric_mean_ratio"] == 2.0 and r["ratio_5_95"] == [2.0, 2.0]
    assert "| PA | 2.00 | 2.00 [2.00, 2.00] |" in ht.resonant_markdown(doc)
