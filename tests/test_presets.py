"""Train presets (DESIGN.md §2.1, docs/model-vehicle.md "Presets and sources"): every preset loads
with a unit and a source (or the reason it is assumed) for every parameter; the reference preset
is the model's defaults, so a study naming it is the same study, bit for bit; a study's field
overrides change only those fields and are recorded in the results' provenance; the running
range is warned about (``--strict``: refused) before a study starts."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from railquake_cli.errors import ConfigError
from railquake_cli.model.params import ContactParams, ModelParams, TrainParams
from railquake_cli.model.presets import (
    DEFAULT_PRESET,
    PRESET_CONTACT_FIELDS,
    load_preset,
    parse_preset,
    preset_names,
    provenance_of_canonical,
    train_overrides,
)
from railquake_cli.study.config import parse_study
from railquake_cli.study.provenance import running_range_warning, train_provenance
from tests.studies import run_study_text, tiny_study

ROOT = Path(__file__).resolve().parent.parent


def test_every_preset_loads_and_every_parameter_has_a_unit_and_a_source_or_a_reason():
    names = preset_names()
    assert names[0] == DEFAULT_PRESET
    assert {"crh2-liu2021", "crh2-liu2021-per-bogie", "crh2-liu2021-sourced"} <= set(names)
    train_fields = {f.name for f in dataclasses.fields(TrainParams)}
    for name in names:
        p = load_preset(name)
        assert p.name == name
        keys = {q.key for q in p.parameters}
        assert keys == {f"train.{n}" for n in train_fields} | {
            f"contact.{n}" for n in PRESET_CONTACT_FIELDS
        }, name
        for q in p.parameters:
            assert q.unit.strip(), q.key
            assert (q.source is None) != (q.assumed is None), q.key
            assert (q.source or q.assumed or "").strip(), q.key
        assert p.running_range_kmh > 0 and p.running_range_evidence
        p.model_params().validate()


def test_the_reference_preset_is_the_model_defaults_field_by_field():
    p = load_preset("crh2-liu2021")
    assert p.train() == TrainParams()
    assert p.contact() == ContactParams()
    assert p.model_params() == ModelParams()
    assert train_overrides(ModelParams(), p) == {}


def test_the_per_bogie_reading_halves_the_secondary_dampers_and_nothing_else():
    side, bogie = load_preset("crh2-liu2021"), load_preset("crh2-liu2021-per-bogie")
    diff = train_overrides(bogie.model_params(), side)
    assert diff == {
        "train.csy_Nspm": pytest.approx(side.values("train")["csy_Nspm"] / 2, rel=1e-12),
        "train.csz_Nspm": pytest.approx(side.values("train")["csz_Nspm"] / 2, rel=1e-12),
    }
    assert [q.key for q in bogie.changed_from_base()] == ["train.csy_Nspm", "train.csz_Nspm"]
    assert all("Table 3" in q.provenance for q in bogie.changed_from_base())


def test_the_sourced_preset_cites_what_it_changes():
    p = load_preset("crh2-liu2021-sourced")
    changed = {q.key: q for q in p.changed_from_base()}
    assert set(changed) == {"train.c_yaw_Nspm", "train.yaw_damper", "contact.conicity"}
    assert changed["train.yaw_damper"].source is not None
    assert changed["contact.conicity"].source is not None
    assert changed["train.c_yaw_Nspm"].value == 0.0  # the yaw damper is the element alone
    yaw = p.train().yaw_damper
    assert yaw.series_stiffness_Npm == 1.0e7
    assert yaw.law.slopes_Nspm == pytest.approx((3.0e5, 2.0e4))
    assert yaw.law.force(0.01) == pytest.approx(3000.0)
    assert changed["contact.conicity"].value == 0.04


_GOOD = """\
preset: x
description: d
vehicle: v
running_range_kmh: 300
running_range_evidence: e
base: crh2-liu2021
train:
  csy_Nspm: {value: 1.0e+4, unit: N·s/m, source: "a paper"}
"""


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (('source: "a paper"', "assumed: why, source: s"), "exactly one of source"),
        (("unit: N·s/m, ", ""), "unit"),
        (('source: "a paper"', 'source: ""'), "source: expected a non-empty text"),
        (("csy_Nspm", "csy_Nsp"), "unknown parameter(s) csy_Nsp"),
        (("running_range_kmh: 300", "running_range_kmh: -1"), "running_range_kmh"),
        (("value: 1.0e+4", "value: -5.0"), "csy_Nspm"),
        (("base: crh2-liu2021\n", ""), "missing"),
        (("description: d\n", "description: d\ncolour: red\n"), "unknown key(s) colour"),
    ],
)
def test_a_bad_preset_is_refused_naming_the_key(change, message):
    parse_preset(_GOOD, "preset x")  # the good one loads
    with pytest.raises(ConfigError, match="preset x") as err:
        parse_preset(_GOOD.replace(*change), "preset x")
    assert message in str(err.value)


EXAMPLE = (ROOT / "configs" / "example.yaml").read_text()


def _with_train(text: str, lines: str) -> str:
    assert "train:\n  cars: 8\n" in text
    return text.replace("train:\n  cars: 8\n", f"train:\n  cars: 8\n{lines}")


def test_naming_the_reference_preset_keeps_the_study_identity():
    """The identity holds the resolved values, not the name: the example naming crh2-liu2021 is
    the example (an rq run of one resumes the other's file); per bogie it is another study, the
    same as writing the per-bogie values out field by field."""
    base = parse_study(EXAMPLE, "example.yaml", ROOT / "configs", resolve_records=False)
    named = parse_study(
        _with_train(EXAMPLE, "  preset: crh2-liu2021\n"), "x.yaml", ROOT / "configs", False
    )
    assert named.sha256 == base.sha256 and named.params == base.params
    bogie = parse_study(
        _with_train(EXAMPLE, "  preset: crh2-liu2021-per-bogie\n"),
        "x.yaml",
        ROOT / "configs",
        False,
    )
    written = parse_study(
        _with_train(EXAMPLE, "  csy_Nspm: 2.94e4\n  csz_Nspm: 4.9e3\n"),
        "x.yaml",
        ROOT / "configs",
        False,
    )
    assert bogie.sha256 != base.sha256
    assert bogie.sha256 == written.sha256


def test_a_study_override_changes_only_that_field_and_is_recorded():
    s = parse_study(
        _with_train(EXAMPLE, "  preset: crh2-liu2021-per-bogie\n  c_yaw_Nspm: 2.0e5\n"),
        "x.yaml",
        ROOT / "configs",
        False,
    )
    preset = load_preset("crh2-liu2021-per-bogie").model_params()
    for f in dataclasses.fields(TrainParams):
        want = 2.0e5 if f.name == "c_yaw_Nspm" else getattr(preset.train, f.name)
        assert getattr(s.params.train, f.name) == want, f.name
    assert s.params.contact == preset.contact
    prov = train_provenance(s)
    assert prov["preset"] == "crh2-liu2021-per-bogie"
    assert prov["overrides"] == {"train.c_yaw_Nspm": 2.0e5}
    assert prov["running_range_warning"] is None  # the example runs 250 and 350 km/h


def test_an_unknown_preset_names_the_line_and_the_known_ones():
    text = _with_train(EXAMPLE, "  preset: crh2-liu2012\n")
    with pytest.raises(ConfigError) as err:
        parse_study(text, "x.yaml", ROOT / "configs", False)
    msg = str(err.value)
    line = text.splitlines().index("  preset: crh2-liu2012") + 1
    assert msg.startswith(f"x.yaml:{line}: train.preset:")
    assert "did you mean crh2-liu2021" in msg and "crh2-liu2021-per-bogie" in msg


def test_a_file_from_before_presets_names_the_nearest_preset():
    bogie = dataclasses.asdict(load_preset("crh2-liu2021-per-bogie").model_params())
    doc = provenance_of_canonical(bogie)
    assert doc["preset"] == "crh2-liu2021-per-bogie" and doc["overrides"] == {}
    assert doc["inferred"] is True
    plain = provenance_of_canonical(dataclasses.asdict(ModelParams()))
    assert plain["preset"] == "crh2-liu2021" and plain["overrides"] == {}


# --------------------------------------------------------------------------------------------
# through the engine: bit for bit, provenance in the file, the running-range warning


def test_the_reference_preset_reproduces_the_results_bit_for_bit(tmp_path):
    """A study naming ``crh2-liu2021`` and the same study without it, run side by side: the same
    identity and every result and track record bit for bit (one machine, one build:
    docs/results-format.md, "Reproducibility")."""
    from railquake_cli.results import read_results

    plain = run_study_text(tmp_path, tiny_study("t"), "plain", min_done=1)
    named_text = tiny_study("t").replace(
        "train:\n  cars: 1\n", "train:\n  preset: crh2-liu2021\n  cars: 1\n"
    )
    named = run_study_text(tmp_path, named_text, "named")
    a, b = read_results(plain), read_results(named)
    assert a.config_sha256 == b.config_sha256
    for field in ("state", "limit_pga_g", "max_qp_at_limit", "measure_values"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    for i, j, k in zip(*np.nonzero(a.state >= 0), strict=True):
        (xa, dta), (xb, dtb) = a.track_accel(i, j, k), b.track_accel(i, j, k)
        np.testing.assert_array_equal(xa, xb)
        assert dta == dtb
    assert b.train_preset["preset"] == "crh2-liu2021"
    assert b.train_preset["overrides"] == {"train.cars": 1}


def test_the_results_record_the_preset_and_the_overrides(tmp_path, runner):
    from railquake_cli.cli.main import cli

    text = tiny_study("t").replace(
        "train:\n  cars: 1\n",
        "train:\n  preset: crh2-liu2021-per-bogie\n  cars: 1\n  ksy_Npm: 1.7e5\n",
    )
    out = run_study_text(tmp_path, text.replace("periods_s: [0.3, 0.5]", "periods_s: [0.3]"), "p")
    r = runner.invoke(cli, ["status", str(out), "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    assert doc["train_preset"] == "crh2-liu2021-per-bogie"
    # cars is a preset field too (the formation), so the tiny study's 1 car is an override
    assert doc["train_overrides"] == {"train.cars": 1, "train.ksy_Npm": 1.7e5}
    assert doc["running_range_warning"] is None
    r = runner.invoke(cli, ["status", str(out)])
    assert "crh2-liu2021-per-bogie with train.cars=1, train.ksy_Npm=170000" in r.output


def _fast_study(speed: float) -> str:
    return (
        tiny_study("range")
        .replace("speeds_kmh: [300]", f"speeds_kmh: [{speed:g}]")
        .replace("ids: [RSN953_a, RSN953_b, RSN960_a]", "ids: [RSN953_a]")
        .replace("periods_s: [0.3, 0.5]", "periods_s: [0.3]")
    )


def test_the_running_range_is_warned_about_beyond_it_and_not_within(tmp_path, runner):
    from railquake_cli.cli.main import cli
    from railquake_cli.results import read_results

    inside = parse_study(_fast_study(350), "in.yaml", tmp_path, resolve_records=False)
    assert running_range_warning(inside) is None
    beyond = tmp_path / "beyond.yaml"
    beyond.write_text(_fast_study(400))
    log = tmp_path / "beyond.log"
    out = tmp_path / "beyond.h5"
    r = runner.invoke(cli, ["run", str(beyond), "-o", str(out), "--quiet", "--log", str(log)])
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.stderr.splitlines() if "running range" in ln]
    assert len(lines) == 1 and lines[0].startswith("rq: warning: speeds 400 km/h exceed")
    assert "crh2-liu2021 (350 km/h)" in lines[0]
    assert "running range" in log.read_text()
    stored = read_results(out).train_preset
    assert stored["running_range_warning"] and "400" in stored["running_range_warning"]
    within = tmp_path / "within.yaml"
    within.write_text(_fast_study(350))
    r = runner.invoke(cli, ["run", str(within), "-o", str(tmp_path / "w.h5"), "--quiet"])
    assert r.exit_code == 0 and "running range" not in r.stderr


def test_strict_refuses_a_study_beyond_the_running_range(tmp_path, runner):
    from railquake_cli.cli.main import cli

    beyond = tmp_path / "beyond.yaml"
    beyond.write_text(_fast_study(400))
    out = tmp_path / "beyond.h5"
    r = runner.invoke(cli, ["run", str(beyond), "-o", str(out), "--strict"])
    assert r.exit_code == 2
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rq: error: ") and "--strict" in err[0]
    assert "Traceback" not in r.output and not out.exists()


# --------------------------------------------------------------------------------------------
# rq train show / stability


def test_train_show_json_shapes(runner):
    from railquake_cli.cli.main import cli

    r = runner.invoke(cli, ["train", "show", "--json"])
    assert r.exit_code == 0, r.output
    listing = json.loads(r.stdout)["presets"]
    assert [p["preset"] for p in listing] == preset_names()
    assert all({"preset", "description", "running_range_kmh"} <= set(p) for p in listing)
    r = runner.invoke(cli, ["train", "show", "crh2-liu2021", "--json"])
    doc = json.loads(r.stdout)
    assert doc["preset"] == "crh2-liu2021" and doc["running_range_kmh"] == 350
    par = doc["parameters"]["train.csy_Nspm"]
    assert par["value"] == 5.88e4 and par["unit"] == "N·s/m per side" and "Table 3" in par["source"]
    assert doc["parameters"]["train.c_yaw_Nspm"]["source"].startswith("assumed: ")
    r = runner.invoke(cli, ["train", "show", "crh2"])
    assert r.exit_code == 2 and r.stderr.count("\n") == 1 and "crh2-liu2021" in r.stderr


def test_sigma_y_criterion_pieces_against_hand_values():
    from railquake_cli.study.running import sigma_y_limit_kN, sliding_rms_band

    # Prud'homme for the CRH2 axle: 2·Q0 = (28.8 + 2·2.6 + 4·1.97) t · 9.81 / 4 = 102.71 kN
    axle = (28.8e3 + 2 * 2.6e3 + 4 * 1.97e3) * 9.81 / 4 / 1e3
    assert sigma_y_limit_kN(ModelParams()) == pytest.approx(0.5 * (10 + axle / 3), rel=1e-12)
    # a sine of amplitude A at f0 plus a slow drift: the band keeps the sine, rms A/√2
    dt, v = 0.001, 100.0
    t = np.arange(0, 20, dt)
    x = 3.0 * np.sin(2 * math.pi * 5.0 * t) + 2.0 * np.sin(2 * math.pi * 0.2 * t)
    rms = sliding_rms_band(x, dt, v, 5.0)
    assert rms.size > 100
    assert np.median(rms) == pytest.approx(3.0 / math.sqrt(2), rel=2e-3)


def test_train_stability_sees_hunting_where_the_eigenvalues_say_it_must(runner):
    """The sourced preset's yaw damper read as a linear dashpot of its first slope (no series
    stiffness, no blow-off) is linearly unstable from 317 km/h: at 350 km/h the quiet bridge run
    must hunt; as published (a Maxwell element) it is linearly stable and runs clean there; the
    reference preset at 250 km/h must not hunt (the two ends of the check)."""
    from railquake_cli.cli.main import cli

    args = ["train", "stability", "crh2-liu2021-sourced", "--speeds", "350", "--duration", "20"]
    dashpot = ["--set", "train.yaw_damper=null", "--set", "train.c_yaw_Nspm=3e5"]
    r = runner.invoke(cli, [*args, *dashpot, "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["linear_critical_speed_kmh"] == pytest.approx(317.2, abs=0.5)
    (run,) = doc["speeds"]
    assert run["hunting"] and run["limit_cycle"]
    r = runner.invoke(cli, [*args, "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["linear_critical_speed_kmh"] is None  # stable to 800 km/h
    (run,) = doc["speeds"]
    assert not run["hunting"] and not run["unsafe"]
    r = runner.invoke(
        cli, ["train", "stability", "crh2-liu2021", "--speeds", "250", "--duration", "20", "--json"]
    )
    doc = json.loads(r.stdout)
    assert doc["linear_critical_speed_kmh"] == pytest.approx(673.1, abs=0.5)
    (run,) = doc["speeds"]
    assert not run["hunting"] and not run["unsafe"] and run["rms_dy_mm"] < 5.0
    assert doc["runs_without_hunting_to_kmh"] == 250.0


@pytest.mark.slow
def test_the_example_naming_crh2_liu2021_gives_the_committed_limits_and_measures(tmp_path):
    """The example study (configs/example.yaml, 48 cases) with ``train.preset: crh2-liu2021``
    written in: the same identity, states and limits as rq wrote before presets existed, and its
    stored measures (tests/data/example-limits-84889d1.json). The study runs with the default
    ``search.on_diverged: unsafe`` (no run of the example diverges, so the limits are those of
    the rq that failed a diverged run's case); with ``on_diverged: fail``, the behaviour of that
    rq, written in, the identity is the reference's.

    The committed numbers were computed on other machines, so they are compared as rq promises
    across machines (docs/results-format.md, "Reproducibility"; tests/tolerances.py): every limit
    equal, but one final bracket where the case's search ran within ``QP_VERDICT_MARGIN`` of
    Q/P = 0.8 (none of the example's does: its closest run is 1.8e-5 away), and every stored
    measure within ``MEASURE_RTOL``. Bit for bit within one machine, naming the preset is the
    same study: test_the_reference_preset_reproduces_the_results_bit_for_bit."""
    from railquake_cli.results import read_results
    from railquake_cli.study.config import load_study
    from railquake_cli.study.engine import RunOptions, run_study
    from tests.tolerances import MEASURE_RTOL, limit_matches, search_margins

    ref = json.loads((ROOT / "tests" / "data" / "example-limits-84889d1.json").read_text())
    study = tmp_path / "example.yaml"
    text = _with_train(EXAMPLE, "  preset: crh2-liu2021\n")
    assert "  on_safe_at_bound: censor\n" in text
    study.write_text(
        text.replace(
            "  on_safe_at_bound: censor\n", "  on_safe_at_bound: censor\n  on_diverged: fail\n"
        )
    )
    assert load_study(study).sha256 == ref["config_sha256"]
    study.write_text(text)
    s = load_study(study)
    assert s.config.search.on_diverged == "unsafe"
    search = s.config.search
    assert search.method == "bisection" and search.relative_tolerance is None
    bracket_g = search.pga_max_g / 2**search.steps  # the final bracket: 1/64 g
    qp_limit = s.params.criterion.derailment_coefficient
    out = tmp_path / "example.h5"
    run_study(s, out, RunOptions(workers=2))
    r = read_results(out)
    assert [m.id for m in r.records] == ref["records"] and list(r.measures) == ref["measures"]
    assert r.state.tolist() == ref["state"]
    committed = np.vectorize(float.fromhex)(np.array(ref["limit_pga_g"]))
    values = np.vectorize(float.fromhex)(np.array(ref["measure_values"]))
    assert values.shape == r.measure_values.shape
    for idx in np.ndindex(r.state.shape):
        got, want = float(r.limit_pga_g[idx]), float(committed[idx])
        margin = search_margins(r.history(*idx), qp_limit)
        assert limit_matches(got, want, margin, bracket_g), (idx, got.hex(), want.hex(), margin)
        if got != want:  # a grazing search judged the other way: another limit state
            continue
        np.testing.assert_allclose(
            r.measure_values[idx], values[idx], rtol=MEASURE_RTOL, atol=0.0, err_msg=str(idx)
        )
    assert "diverged" not in set(r.limit_mode.ravel().tolist())  # no run of it diverges


def test_a_committed_limit_may_move_one_bracket_only_where_its_search_grazed_the_limit():
    """tests/tolerances.py's rule for limits computed on another machine: equal, or one final
    bracket where a run of the case's search came within QP_VERDICT_MARGIN of the Q/P limit."""
    from tests.tolerances import QP_VERDICT_MARGIN, limit_matches, search_margins

    far = np.array([[1.0, 0.95, 1], [0.5, 0.70, 0], [0.75, 0.81, 1]])
    near = np.array([[1.0, 0.95, 1], [0.5, 0.8 * (1 - QP_VERDICT_MARGIN / 2), 0]])
    assert search_margins(far, 0.8) == pytest.approx(0.0125)
    assert search_margins(near, 0.8) < QP_VERDICT_MARGIN
    assert search_margins(np.array([[1.0, math.inf, 1]]), 0.8) == math.inf  # a diverged run
    bracket = 1 / 64
    assert limit_matches(0.5, 0.5, search_margins(far, 0.8), bracket)
    assert not limit_matches(0.5 + bracket, 0.5, search_margins(far, 0.8), bracket)
    assert limit_matches(0.5 + bracket, 0.5, search_margins(near, 0.8), bracket)
    assert limit_matches(0.5 - bracket, 0.5, search_margins(near, 0.8), bracket)
    assert not limit_matches(0.5 + 2 * bracket, 0.5, search_margins(near, 0.8), bracket)


def test_every_presets_running_range_follows_from_the_committed_quiet_bridge_runs():
    """docs/vehicle/running-range.json (research/vehicle/running_range.py: one car, 60 s, three
    irregularity seeds, 200–420 km/h) backs each preset's stated range: the highest speed at which
    no seed's run hunts or exceeds Q/P, rounded down to 50 km/h, and below the linear critical
    speed (where there is one below 800 km/h)."""
    doc = json.loads((ROOT / "docs" / "vehicle" / "running-range.json").read_text())
    assert {p["preset"] for p in doc["presets"]} == set(preset_names())
    for p in doc["presets"]:
        clean = None
        for v in doc["speeds_kmh"]:
            runs = [next(s for s in r["speeds"] if s["speed_kmh"] == v) for r in p["runs"]]
            if any(s["hunting"] or s["unsafe"] for s in runs):
                break
            clean = v
        assert clean == p["runs_without_hunting_to_kmh"], p["preset"]
        stated = load_preset(p["preset"]).running_range_kmh
        assert stated == 50.0 * (clean // 50), p["preset"]
        critical = p["linear_critical_speed_kmh"]  # None: linearly stable to 800 km/h
        assert critical is None or stated < critical, p["preset"]
        assert len(p["runs"]) == len(doc["seeds"]) == 3


def test_the_preset_files_are_package_data():
    """A non-editable install ships every preset: pyproject's package-data names the YAML files
    of railquake_cli.model.presets."""
    from fnmatch import fnmatch

    tomllib = pytest.importorskip("tomllib")
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    patterns = meta["tool"]["setuptools"]["package-data"]["railquake_cli.model.presets"]
    files = sorted((ROOT / "railquake_cli" / "model" / "presets").glob("*.yaml"))
    assert sorted(f.stem for f in files) == sorted(preset_names())
    assert all(any(fnmatch(f.name, pat) for pat in patterns) for f in files)


def test_train_show_gives_the_modes_of_model_vehicle_md(runner):
    """The reference car's lower sway (0.339 Hz with the gravity stiffness, wheelsets held) and
    bounce (0.759 Hz) as docs/model-vehicle.md's "Vehicle modes" states them."""
    from railquake_cli.cli.main import cli

    r = runner.invoke(cli, ["train", "show", "crh2-liu2021", "--json"])
    modes = {m["name"]: m for m in json.loads(r.stdout)["modes"]}
    assert modes["body lower sway"]["frequency_hz"] == pytest.approx(0.339, abs=5e-4)
    assert modes["body bounce"]["frequency_hz"] == pytest.approx(0.759, abs=5e-4)
    assert (
        "body lower sway 0.339 Hz" in runner.invoke(cli, ["train", "show", "crh2-liu2021"]).stdout
    )


def test_usage_md_lists_every_preset_with_its_running_range():
    """docs/usage.md's preset table (section 9) names every packaged preset, with the running
    range the preset states."""
    text = (Path(__file__).resolve().parents[1] / "docs" / "usage.md").read_text(encoding="utf-8")
    table = text.split("| preset | what | running range |", 1)[1].split("\n\n", 1)[0]
    rows = {}
    for line in table.strip().splitlines()[1:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0].split("`")[1]] = cells[-1]
    assert sorted(rows) == sorted(preset_names())
    for name, cell in rows.items():
        assert cell == f"{load_preset(name).running_range_kmh:g} km/h", name
