"""``rq export`` and ``StudyResults.to_xarray`` (issue 13): the labelled dataset, its netCDF file
and the tidy CSV tables hold every value of the results file, labelled and with units."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("railquake_cli.model.run")
xr = pytest.importorskip("xarray")
pytest.importorskip("h5netcdf")
pd = pytest.importorskip("pandas")

from studies import run_study_text, tiny_study  # noqa: E402

from railquake_cli.cli.main import cli  # noqa: E402
from railquake_cli.records import RecordMeta  # noqa: E402
from railquake_cli.results import (  # noqa: E402
    CASE_CENSORED,
    CASE_DONE,
    CASE_FAILED,
    CASE_UNSAFE_AT_ZERO,
    FORMAT_NAME,
    RECORD_FIELDS,
    STATE_NAMES,
    CaseResult,
    ResultsWriter,
    StudyResults,
    read_results,
)
from railquake_cli.results.export import measure_column  # noqa: E402

TINY = tiny_study("tiny-export")
K2 = TINY.replace("name: tiny-export", "name: tiny-export-k2").replace(
    "  pga_max_g: 2.0\n", "  pga_max_g: 2.0\n  realizations: 2\n"
)
RECORD_META = [name for name, _ in RECORD_FIELDS if name != "id"] + ["record_pga_g"]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return run_study_text(tmp_path_factory.mktemp("export"), TINY, "tiny", min_done=4)


@pytest.fixture(scope="module")
def tiny_k2(tmp_path_factory):
    out = run_study_text(tmp_path_factory.mktemp("export_k2"), K2, "k2")
    assert read_results(out).realizations == 2
    return out


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """A results file with every case state, missing metadata and a pending case."""
    path = tmp_path_factory.mktemp("export_syn") / "syn.h5"
    records = [
        RecordMeta(
            id="RSN953_a",
            source="fema-p695:farfield",
            dt_s=0.01,
            npts=3000,
            rsn=953,
            magnitude=6.7,
            distance_rupture_km=17.2,
            vs30_mps=355.8,
            station="Beverly Hills",
        ),
        RecordMeta(id="mine", source="peer:records", dt_s=0.005, npts=4000, year=1999),
    ]
    measures, units = ("PA", "PV", "HI"), {"PA": "g", "PV": "m/s", "HI": "m"}
    w = ResultsWriter.create(
        path,
        "syn",
        records,
        [200.0, 300.0],
        [0.3, 0.7, 1.5],
        measures,
        units,
        "name: syn\n",
        "cd" * 32,
        record_pga_g=[0.52, 0.31],
        max_evaluations=8,
    )
    rng = np.random.default_rng(1)
    states = {
        (0, 0, 0): CASE_DONE,
        (0, 0, 1): CASE_CENSORED,
        (0, 1, 2): CASE_FAILED,
        (1, 0, 0): CASE_UNSAFE_AT_ZERO,
        (1, 1, 1): CASE_DONE,
    }  # the rest pending
    for (i, j, k), state in states.items():
        hist = np.array([[2.0, 1.1, 1.0], [1.0, 0.5, 0.0], [1.5, 0.9, 1.0], [1.25, 0.7, 0.0]])
        if state == CASE_CENSORED:
            hist[:, 2] = 0.0
        has_limit = state in (CASE_DONE, CASE_CENSORED)
        w.write_case(
            i,
            j,
            k,
            CaseResult(
                state=state,
                limit_pga_g=1.25 if has_limit else float("nan"),
                max_qp_at_limit=float(rng.uniform(0.1, 0.8)) if has_limit else float("nan"),
                measures={m: float(abs(rng.normal())) for m in measures} if has_limit else {},
                history=hist,
                n_evaluations=4,
                wall_s=0.5,
                limit_mode="unloading" if state == CASE_DONE else "",
                limit_mode_time_s=7.125 + i + 0.5 * k if state == CASE_DONE else float("nan"),
                message='solver diverged (ΔQ > 1 N), a, "b"' if state == CASE_FAILED else "",
            ),
        )
    w.set_status("partial")
    w.close()
    return path


def _expected_meta(res: StudyResults, name: str) -> list:
    if name == "record_pga_g":
        return [float(x) for x in res.record_pga_g]
    kinds = dict(RECORD_FIELDS)
    values = [getattr(r, name) for r in res.records]
    if kinds[name] is str:
        return ["" if v is None else v for v in values]
    return [float("nan") if v is None else float(v) for v in values]


def _bracket_upper(res: StudyResults) -> np.ndarray:
    out = np.full(res.shape, np.nan)
    for idx in np.ndindex(*res.shape):
        h = res.history(*idx)
        unsafe = [row[0] for row in h if row[2] == 1.0]
        if unsafe:
            out[idx] = min(unsafe)
    return out


def _same(a, b) -> None:
    np.testing.assert_array_equal(np.asarray(a, dtype=np.float64), np.asarray(b, np.float64))


def _check_dataset(res: StudyResults, ds) -> None:
    """Every value of ``ds`` against the reader's arrays."""
    assert list(ds["record"].values) == res.record_ids
    _same(ds["speed"], res.speeds_kmh)
    _same(ds["period"], res.periods_s)
    assert ds["speed"].attrs["units"] == "km/h" and ds["period"].attrs["units"] == "s"
    assert list(ds["measure"].values) == list(res.measures)
    assert list(ds["unit"].values) == [res.units[m] for m in res.measures]
    assert ds["unit"].dims == ("measure",)
    for name in RECORD_META:
        assert ds[name].dims == ("record",), name
        got, want = list(ds[name].values), _expected_meta(res, name)
        if isinstance(want[0], str):
            assert [str(v) for v in got] == want, name
        else:
            _same(got, want)
    assert ds["record_pga_g"].attrs["units"] == "g" and ds["dt_s"].attrs["units"] == "s"
    assert ds["vs30_mps"].attrs["units"] == "m/s"
    dims = ("record", "speed", "period")
    for name, want, unit in (
        ("limit_pga_g", res.limit_pga_g, "g"),
        ("max_qp_at_limit", res.max_qp_at_limit, "1"),
        ("n_evaluations", res.n_evaluations, "1"),
        ("wall_s", res.wall_s, "s"),
        ("bracket_upper_pga_g", _bracket_upper(res), "g"),
        ("limit_mode_time_s", res.limit_mode_time_s, "s"),
    ):
        assert ds[name].dims == dims, name
        assert ds[name].attrs["units"] == unit, name
        _same(ds[name].values, want)
    assert ds["measure_value"].dims == dims + ("measure",)
    _same(ds["measure_value"].values, res.measure_values)
    assert ds["state"].dims == dims
    np.testing.assert_array_equal(ds["state"].values, res.state)
    assert list(ds["state"].attrs["flag_values"]) == [0, 1, 2, 3, 4]
    assert ds["state"].attrs["flag_meanings"].split() == [STATE_NAMES[v] for v in range(5)]
    assert res.limit_mode is not None
    assert ds["limit_mode"].values.astype(str).tolist() == res.limit_mode.tolist()
    messages = np.full(res.shape, "", dtype=object)
    for key, text in res.messages.items():
        messages[key] = text
    assert ds["message"].values.astype(str).tolist() == messages.astype(str).tolist()
    assert ds.attrs["study_name"] == res.name
    assert ds.attrs["config_sha256"] == res.config_sha256
    assert ds.attrs["rq_version"] == res.rq_version
    assert ds.attrs["results_format"] == FORMAT_NAME
    assert int(ds.attrs["results_format_version"]) == res.format_version
    assert int(ds.attrs["realizations"]) == res.realizations
    if res.realizations > 1:
        assert res.realization_limit_pga_g is not None and res.realization_state is not None
        assert res.realization_measures is not None and res.realization_chosen is not None
        assert list(ds["realization"].values) == list(range(res.realizations))
        assert ds["realization_limit_pga_g"].dims == dims + ("realization",)
        _same(ds["realization_limit_pga_g"].values, res.realization_limit_pga_g)
        np.testing.assert_array_equal(ds["realization_state"].values, res.realization_state)
        assert ds["realization_measure_value"].dims == dims + ("realization", "measure")
        _same(ds["realization_measure_value"].values, res.realization_measures)
        np.testing.assert_array_equal(ds["realization_chosen"].values, res.realization_chosen)
    else:
        assert "realization" not in ds.dims and "realization_limit_pga_g" not in ds


def _read_csv(path):
    return pd.read_csv(path, keep_default_na=False, dtype=str)


def _num(column) -> np.ndarray:
    return np.array([float(v) if v != "" else math.nan for v in column], dtype=np.float64)


def _check_csv(res: StudyResults, folder) -> None:
    cases = _read_csv(folder / "cases.csv")
    n_rec, n_v, n_t = res.shape
    assert len(cases) == res.cases_total
    idx = [(i, j, k) for i in range(n_rec) for j in range(n_v) for k in range(n_t)]
    cols = [measure_column(m, res.units[m]) for m in res.measures]
    assert cols[:1] == ["PA_g"] and "HI_m" in cols
    assert list(cases.columns) == [
        "record",
        "speed_kmh",
        "period_s",
        "state",
        "limit_pga_g",
        "bracket_upper_pga_g",
        "max_qp_at_limit",
        "limit_mode",
        "limit_mode_time_s",
        "n_evaluations",
        "wall_s",
        *cols,
        "message",
    ]
    assert cases["record"].tolist() == [res.record_ids[i] for i, _, _ in idx]
    _same(_num(cases["speed_kmh"]), [res.speeds_kmh[j] for _, j, _ in idx])
    _same(_num(cases["period_s"]), [res.periods_s[k] for _, _, k in idx])
    assert cases["state"].tolist() == [STATE_NAMES[int(res.state[c])] for c in idx]
    upper = _bracket_upper(res)
    for name, arr in (
        ("limit_pga_g", res.limit_pga_g),
        ("bracket_upper_pga_g", upper),
        ("max_qp_at_limit", res.max_qp_at_limit),
        ("n_evaluations", res.n_evaluations),
        ("wall_s", res.wall_s),
        ("limit_mode_time_s", res.limit_mode_time_s),
    ):
        assert arr is not None, name
        _same(_num(cases[name]), [arr[c] for c in idx])
    for q, col in enumerate(cols):
        _same(_num(cases[col]), [res.measure_values[c + (q,)] for c in idx])
    assert res.limit_mode is not None
    assert cases["limit_mode"].tolist() == [str(res.limit_mode[c]) for c in idx]
    assert cases["message"].tolist() == [res.messages.get(c, "") for c in idx]

    records = _read_csv(folder / "records.csv")
    assert list(records.columns) == ["record", *RECORD_META]
    assert records["record"].tolist() == res.record_ids
    for name in RECORD_META:
        want = _expected_meta(res, name)
        if isinstance(want[0], str):
            assert records[name].tolist() == want, name
        else:
            _same(_num(records[name]), want)
    for name in ("rsn", "year", "npts"):  # integers stay integers for a spreadsheet
        assert all("." not in v for v in records[name]), name

    real = folder / "realizations.csv"
    if res.realizations > 1:
        lim, st, meas = res.realization_limit_pga_g, res.realization_state, res.realization_measures
        chosen = res.realization_chosen
        assert lim is not None and st is not None and meas is not None and chosen is not None
        table = _read_csv(real)
        K = res.realizations
        ridx = [c + (r,) for c in idx for r in range(K)]
        assert len(table) == len(ridx)
        assert table["record"].tolist() == [res.record_ids[c[0]] for c in ridx]
        assert table["realization"].astype(int).tolist() == [c[3] for c in ridx]
        assert table["chosen"].astype(int).tolist() == [int(chosen[c[:3]] == c[3]) for c in ridx]
        assert table["state"].tolist() == [STATE_NAMES[int(st[c])] for c in ridx]
        _same(_num(table["limit_pga_g"]), [lim[c] for c in ridx])
        for q, col in enumerate(cols):
            _same(_num(table[col]), [meas[c + (q,)] for c in ridx])
    else:
        assert not real.exists()


@pytest.mark.slow
@pytest.mark.parametrize("which", ["tiny", "tiny_k2", "synthetic"])
def test_to_xarray_and_netcdf_hold_every_value(request, which, tmp_path):
    from railquake_cli.results.export import write_netcdf

    res = read_results(request.getfixturevalue(which))
    ds = res.to_xarray()
    _check_dataset(res, ds)
    out = write_netcdf(res, tmp_path / "r.nc")
    with xr.open_dataset(out, engine="h5netcdf") as back:
        back.load()
        _check_dataset(res, back)
        xr.testing.assert_equal(back, ds)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["tiny", "tiny_k2", "synthetic"])
def test_csv_holds_every_value(request, which, tmp_path):
    from railquake_cli.results.export import write_csv

    res = read_results(request.getfixturevalue(which))
    written = write_csv(res, tmp_path / "csv")
    names = ["cases.csv", "records.csv"] + (["realizations.csv"] if res.realizations > 1 else [])
    assert [p.name for p in written] == names
    _check_csv(res, tmp_path / "csv")


def test_synthetic_states_and_missing_values(synthetic):
    ds = read_results(synthetic).to_xarray()
    case = ds.sel(record="mine", speed=200.0, period=0.3)
    assert int(case["state"]) == CASE_UNSAFE_AT_ZERO and math.isnan(float(case["limit_pga_g"]))
    pending = ds.sel(record="mine", speed=300.0, period=1.5)
    assert int(pending["state"]) == 0 and int(pending["n_evaluations"]) == 0
    assert np.all(np.isnan(pending["measure_value"].values))
    cens = ds.sel(record="RSN953_a", speed=200.0, period=0.7)
    assert int(cens["state"]) == CASE_CENSORED and math.isnan(float(cens["bracket_upper_pga_g"]))
    done = ds.sel(record="RSN953_a", speed=200.0, period=0.3)
    assert float(done["limit_pga_g"]) == 1.25 and float(done["bracket_upper_pga_g"]) == 1.5
    assert str(done["limit_mode"].values) == "unloading"
    assert float(done["limit_mode_time_s"]) == 7.125
    assert ds["limit_mode_time_s"].attrs["units"] == "s"
    for unknown in (cens, pending):
        assert math.isnan(float(unknown["limit_mode_time_s"]))
    assert math.isnan(float(ds["year"].sel(record="RSN953_a"))) and int(ds["year"][1]) == 1999
    assert str(ds["event"].sel(record="mine").values) == ""
    failed = ds.sel(record="RSN953_a", speed=300.0, period=1.5)
    assert "ΔQ" in str(failed["message"].values)


# --- the command -------------------------------------------------------------------------


def _rq(runner, args, code=0):
    result = runner.invoke(cli, [str(a) for a in args])
    assert result.exit_code == code, result.output
    return result


@pytest.mark.slow
def test_rq_export_netcdf_and_csv(runner, tiny, tmp_path):
    nc = tmp_path / "r.nc"
    doc = json.loads(_rq(runner, ["export", tiny, "--netcdf", nc, "--json"]).stdout)
    assert doc["netcdf"] == str(nc) and doc["records"] == 3 and doc["cases"] == 6
    assert doc["speeds"] == 1 and doc["periods"] == 2 and doc["measures"] == 18
    with xr.open_dataset(nc, engine="h5netcdf") as ds:
        _check_dataset(read_results(tiny), ds.load())
    folder = tmp_path / "new" / "csv"
    result = _rq(runner, ["export", tiny, "--csv", folder])
    assert result.stdout.split() == [str(folder / "cases.csv"), str(folder / "records.csv")]
    _check_csv(read_results(tiny), folder)
    # an existing output: refused without --force, replaced with it
    for args in (["--netcdf", nc], ["--csv", folder]):
        result = _rq(runner, ["export", tiny, *args], code=2)
        assert "exists; pass --force" in result.stderr and "Traceback" not in result.output
        assert len(result.stderr.strip().splitlines()) == 1
        _rq(runner, ["export", tiny, *args, "--force"])


@pytest.mark.slow
def test_rq_export_realizations_csv(runner, tiny_k2, tmp_path):
    doc = json.loads(_rq(runner, ["export", tiny_k2, "--csv", tmp_path, "--json"]).stdout)
    assert doc["csv"] == str(tmp_path) and doc["realizations"] == 2
    assert [p.rsplit("/", 1)[-1] for p in doc["files"]] == [
        "cases.csv",
        "records.csv",
        "realizations.csv",
    ]


@pytest.mark.slow
def test_rq_export_csv_into_a_reused_folder_leaves_no_stale_realizations(
    runner, tiny, tiny_k2, tmp_path
):
    """A K = 1 study exported over a K = 2 study's folder: refused without --force (its
    realizations.csv would be read as this study's), and with --force the old file is gone."""
    _rq(runner, ["export", tiny_k2, "--csv", tmp_path])
    assert (tmp_path / "realizations.csv").is_file()
    (tmp_path / "cases.csv").unlink()
    (tmp_path / "records.csv").unlink()
    result = _rq(runner, ["export", tiny, "--csv", tmp_path], code=2)
    assert "realizations.csv" in result.stderr and "exists; pass --force" in result.stderr
    _rq(runner, ["export", tiny, "--csv", tmp_path, "--force"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cases.csv", "records.csv"]
    _check_csv(read_results(tiny), tmp_path)


def _one_line_error(result, *words):
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rq: error: "), lines
    for w in words:
        assert w in lines[0], lines


def test_rq_export_needs_exactly_one_output(runner, synthetic, tmp_path):
    r = runner.invoke(cli, ["export", str(synthetic)])
    _one_line_error(r, "exactly one of --netcdf FILE.nc or --csv DIR")
    r = runner.invoke(
        cli, ["export", str(synthetic), "--netcdf", str(tmp_path / "a.nc"), "--csv", str(tmp_path)]
    )
    _one_line_error(r, "exactly one of", "not both")
    assert not (tmp_path / "a.nc").exists() and not (tmp_path / "cases.csv").exists()


def test_rq_export_refuses_bad_input_and_results_files(runner, synthetic, tmp_path):
    bogus = tmp_path / "bogus.h5"
    bogus.write_text("not hdf5\n")
    r = runner.invoke(cli, ["export", str(bogus), "--netcdf", str(tmp_path / "a.nc")])
    _one_line_error(r, str(bogus))
    r = runner.invoke(cli, ["export", str(tmp_path / "none.h5"), "--csv", str(tmp_path / "c")])
    _one_line_error(r, "none.h5")
    # the output is a results file: never overwritten, not even with --force
    r = runner.invoke(cli, ["export", str(synthetic), "--netcdf", str(synthetic), "--force"])
    _one_line_error(r, "results file")
    assert read_results(synthetic).name == "syn"
    target = tmp_path / "file"
    target.write_text("x")
    r = runner.invoke(cli, ["export", str(synthetic), "--csv", str(target)])
    _one_line_error(r, "expected a folder")
    r = runner.invoke(cli, ["export", str(synthetic), "--netcdf", str(tmp_path / "no" / "a.nc")])
    _one_line_error(r, "does not exist")


@pytest.mark.slow
def test_an_exported_k2_study_reads_back_with_its_realizations(runner, tiny_k2, tmp_path):
    """The reproduction's reader of `rq export --csv` folders (read_export) gives back every
    realization's state, limit and measures, and which one each case holds."""
    from railquake_cli.reduce.cov import within_record_cov
    from research.reproduction.exports import read_export

    _rq(runner, ["export", tiny_k2, "--csv", tmp_path])
    back, res = read_export(tmp_path), read_results(tiny_k2)
    assert back.realizations == res.realizations == 2
    assert np.array_equal(back.realization_state, res.realization_state)
    assert np.array_equal(back.realization_chosen, res.realization_chosen)
    assert np.array_equal(back.realization_limit_pga_g, res.realization_limit_pga_g, equal_nan=True)
    assert np.allclose(
        back.realization_measures, res.realization_measures, rtol=1e-15, equal_nan=True
    )
    a = within_record_cov(back.realization_measures, back.realization_state)
    b = within_record_cov(res.realization_measures, res.realization_state)
    assert np.array_equal(a, b, equal_nan=True)


@pytest.mark.slow
def test_realization_noise_is_rq_ranks_within_and_between_record_cov(runner, tiny_k2, tmp_path):
    """The reproduction's K = 3 table (realization_noise) reports the same between- and
    within-record COVs as `rq rank --json` of the same file (mean over speeds)."""
    from research.reproduction.exports import read_export
    from research.reproduction.sensitivity import realization_noise

    _rq(runner, ["export", tiny_k2, "--csv", tmp_path])
    rows = realization_noise(read_export(tmp_path), n_bootstrap=20)
    doc = json.loads(_rq(runner, ["rank", tiny_k2, "--json"]).stdout)
    for k, row in enumerate(rows):
        for top in row["top3"]:
            m = top["measure"]
            between = np.nanmean([doc["cov"][m][j][k] for j in range(len(doc["speeds_kmh"]))])
            within = np.nanmean(
                [doc["within_record_cov"][m][j][k] for j in range(len(doc["speeds_kmh"]))]
            )
            assert top["between_cov"] == pytest.approx(between, rel=1e-12)
            assert top["within_cov"] == pytest.approx(within, rel=1e-12)
        noisy = {m for v in doc["noise_dominated"].values() for m in v[f"{row['period_s']:g}"]}
        assert set(row["noise_dominated"]) == noisy
