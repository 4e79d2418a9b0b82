"""The resolved study (study/plan.py): resolved once, immutable, what the engine runs; the engine
itself never goes back to the configuration; the geometry-table cap is a setting that changes
no result."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from test_engine import TINY, write_study

from railquake_cli.errors import ConfigError
from railquake_cli.results import read_header
from railquake_cli.study.config import load_study
from railquake_cli.study.engine import RunOptions, run_study
from railquake_cli.study.plan import StudyPlan, plan_study

ROOT = Path(__file__).resolve().parents[1]
ONE = TINY.replace("ids: [RSN953_a, RSN960_b]", "ids: [RSN953_a]").replace(
    "speeds_kmh: [200, 300]", "speeds_kmh: [200]"
)


def _imports(path: Path) -> set[str]:
    """Modules a file imports at run time (``if TYPE_CHECKING:`` blocks left out)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    typing_only = {
        id(n)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for n in ast.walk(node)
    }
    out: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_the_engine_runs_a_plan_and_never_goes_back_to_the_config():
    """run_study's walk: engine -> plan (which resolves everything) -> case; neither the engine
    nor the case module imports the configuration, its identity or the train's provenance."""
    study = ROOT / "railquake_cli" / "study"
    config_side = {
        "railquake_cli.study.config",
        "railquake_cli.study.identity",
        "railquake_cli.study.provenance",
    }
    for name in ("engine.py", "case.py"):
        got = _imports(study / name) & config_side
        assert not got, f"study/{name} imports {sorted(got)}"
    assert "railquake_cli.study.plan" in _imports(study / "engine.py")
    assert config_side & _imports(study / "plan.py")  # the plan is where they are used


def test_a_plan_holds_the_resolved_study_and_is_immutable(tmp_path):
    study = load_study(write_study(tmp_path, TINY))
    plan = plan_study(study)
    assert isinstance(plan, StudyPlan) and not plan.resume and plan.notes == ()
    assert plan.shape == (2, 2, 2) and len(plan.tasks) == plan.n_cases == 8
    assert [r.id for r in plan.records] == ["RSN953_a", "RSN960_b"]
    assert all(len(r.content_sha256) == 64 for r in plan.records)
    assert plan.train["preset"] == "crh2-liu2021" and plan.train["overrides"] == {"train.cars": 1}
    assert plan.settings.steps == 3
    assert plan.order() == sorted(plan.tasks, key=lambda ijk: (ijk[1], ijk[2], ijk[0]))
    task = plan.tasks[(1, 0, 1)]
    assert (task.record_id, task.speed_kmh, task.period_s) == ("RSN960_b", 200.0, 0.9)
    assert task.settings is plan.settings and task.conditioning == plan.conditioning
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.resume = True  # type: ignore[misc]


def test_a_plan_against_its_file_resumes_or_names_the_change(tmp_path):
    out = tmp_path / "one.h5"
    study = load_study(write_study(tmp_path, ONE))
    run_study(study, out, RunOptions())
    header = read_header(out)
    plan = plan_study(study, out, header)
    assert plan.resume and plan.study.sha256 == header["config_sha256"]
    other = load_study(write_study(tmp_path, ONE.replace("steps: 3", "steps: 4"), "b.yaml"))
    with pytest.raises(ConfigError, match=r"one\.h5: holds results of a different .*steps: 3 -> 4"):
        plan_study(other, out, header)


def test_a_strict_plan_refuses_speeds_beyond_the_running_range(tmp_path):
    fast = load_study(write_study(tmp_path, ONE.replace("[200]", "[400]")))
    plan = plan_study(fast)
    assert len(plan.notes) == 1 and plan.notes[0].startswith("warning: speeds 400 km/h exceed")
    with pytest.raises(ConfigError, match=r"--strict refuses it"):
        plan_study(fast, strict=True)


def test_the_geometry_table_cap_is_an_execution_setting_that_changes_no_result(tmp_path):
    """execution.geometry_table_max_mib reaches every case (bytes), is left out of the study's
    identity, and a study run with no table (0) stores the same bits as with the default."""
    plain = load_study(write_study(tmp_path, ONE))
    capped = load_study(
        write_study(tmp_path, ONE + "execution: {geometry_table_max_mib: 0}\n", "capped.yaml")
    )
    assert plain.sha256 == capped.sha256
    assert {t.geometry_table_max_bytes for t in plan_study(plain).tasks.values()} == {256 * 2**20}
    tasks = plan_study(capped).tasks
    assert {t.geometry_table_max_bytes for t in tasks.values()} == {0}
    case = next(iter(tasks.values())).prepare()
    case.run(0.05)
    assert case._geo is not None and case._geo[0].shape[0] == 0  # no rows kept
    from railquake_cli.results import read_results

    run_study(plain, tmp_path / "a.h5", RunOptions())
    run_study(capped, tmp_path / "b.h5", RunOptions())
    a, b = read_results(tmp_path / "a.h5"), read_results(tmp_path / "b.h5")
    for name in ("state", "limit_pga_g", "max_qp_at_limit", "measure_values", "n_evaluations"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    np.testing.assert_array_equal(a.track_accel(0, 0, 0)[0], b.track_accel(0, 0, 0)[0])


def test_a_negative_geometry_cap_is_refused_at_its_line(tmp_path):
    path = write_study(tmp_path, ONE + "execution: {geometry_table_max_mib: -1}\n")
    with pytest.raises(ConfigError, match=r"tiny\.yaml:10: execution\.geometry_table_max_mib"):
        load_study(path)
