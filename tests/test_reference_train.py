"""The reference train with the sourced yaw damper (docs/reproduction.md, "The reference train at
every speed"): what comparison.json states per slice is what the committed exports give,
the same case run in two studies is the same to the bit, and the five-damper study of
docs/vehicle/yaw-coupling.json says what the docs read from it."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from research.vehicle.reference_train_compare import compare_slice

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "reproduction"
NEW = DOCS / "reference-train"


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _comparison() -> dict:
    return json.loads((NEW / "comparison.json").read_text(encoding="utf-8"))


def test_rest_slices_are_what_the_exports_give() -> None:
    """Every 100-300 km/h slice in comparison.json is compare_slice of the committed dashpot
    slice and the committed sourced slice (so the docs' ratio table cannot drift from the
    data), and comparison.json holds every exported slice."""
    doc = _comparison()
    exported = sorted(p.name for p in NEW.glob("rest-T*") if (p / "cases.csv").is_file())
    assert exported, "no 100-300 km/h slice exported"
    stored = {(s["period_s"], s["speed_kmh"]): s for s in doc["rest_slices"]}
    assert {f"rest-T{t:.1f}" for t, _ in stored} == set(exported)
    for name in exported:
        period = name.removeprefix("rest-")
        got = compare_slice(
            _rows(DOCS / "cases" / period / "cases.csv"), _rows(NEW / name / "cases.csv")
        )
        for s in got:
            want = stored[(s["period_s"], s["speed_kmh"])]
            assert json.loads(json.dumps(s["limit_ratio"])) == want["limit_ratio"]
            assert s["states_sourced"] == want["states_sourced"]


def test_same_case_in_two_studies_is_the_same_to_the_bit() -> None:
    """The lower-speed check (low-T0.9: 250 and 300 km/h) and the 100-300 km/h slice at
    T1 = 0.9 s ran the same cases in two studies hours apart: every exported column but
    the wall time is identical."""
    low = NEW / "low-T0.9" / "cases.csv"
    rest = NEW / "rest-T0.9" / "cases.csv"
    if not rest.is_file():
        pytest.skip("rest-T0.9 not exported")
    b = {(r["record"], r["speed_kmh"]): r for r in _rows(rest)}
    rows = _rows(low)
    assert len(rows) == 88
    for r in rows:
        q = b[(r["record"], r["speed_kmh"])]
        assert {k: v for k, v in r.items() if k != "wall_s"} == {
            k: q[k] for k in r if k != "wall_s"
        }


def test_yaw_coupling_directions() -> None:
    """docs/vehicle/yaw-coupling.json: the firmer the yaw damper holds the bogie to the car body,
    the lower the 1-Hz limit at 150 km/h and the higher at 250 km/h; the blow-off moves neither
    by more than 2 %."""
    doc = json.loads((ROOT / "docs" / "vehicle" / "yaw-coupling.json").read_text())
    lim = {(r["variant"], r["speed_kmh"]): r["limit_pga_g"] for r in doc["rows"]}
    assert all(r["state"] == "done" for r in doc["rows"])
    soft, default, sourced = "dashpot 4.995e4", "dashpot 1.2e5", "sourced"
    assert lim[(soft, 150.0)] > lim[(default, 150.0)] > lim[(sourced, 150.0)]
    assert lim[(soft, 250.0)] < lim[(default, 250.0)] < lim[(sourced, 250.0)]
    for v in (150.0, 250.0):
        assert lim[("sourced, no blow-off", v)] == pytest.approx(lim[(sourced, v)], rel=0.02)


GRID = NEW / "grid"


def _grid_or_skip() -> None:
    from research.vehicle.reference_train_grid import complete

    if not complete(DOCS):
        pytest.skip("the reference train's grid is not exported at every period yet")
    assert (GRID / "claims.json").is_file(), "complete grid without its reduction (grid/)"


def test_the_documents_reference_train_blocks_are_the_grids_reduction() -> None:
    """docs/reproduction.md's generated blocks of the reference-train section (the verdict
    counts, what moved, the claims, the leaders, the ranking beside the dashpot's) are what
    the committed grid/ files give."""
    from research.vehicle.reference_train_grid import BLOCKS, blocks, markers

    _grid_or_skip()
    text = (ROOT / "docs" / "reproduction.md").read_text(encoding="utf-8")
    want = blocks(GRID, DOCS)
    assert set(want) == set(BLOCKS)
    for name, body in want.items():
        begin, end = markers(name)
        assert text.split(begin, 1)[1].split(end, 1)[0].strip() == body, name


@pytest.mark.slow
def test_the_reference_train_grid_is_the_reduction_of_the_committed_slices(tmp_path) -> None:
    """grid/ is what the reproduction's reduction computes from the committed dashpot slices
    with every case of the reference train's slices in their place (every period, both
    column sets), and the grid holds every period and speed of the committed one."""
    from tolerances import numbers_equal

    from research.vehicle.reference_train_grid import reduce_grid

    _grid_or_skip()
    reduce_grid(DOCS, tmp_path, figures=False)
    for name in ("claims.json", "leaders.json", "ranking.json", "sensitivity.json",
                 "censoring.json", "subsets.json"):  # fmt: skip
        numbers_equal(
            json.loads((GRID / name).read_text()), json.loads((tmp_path / name).read_text()), name
        )
    for name in ("cov.csv", "limits.csv", "claims.csv"):
        with (GRID / name).open(newline="") as a, (tmp_path / name).open(newline="") as b:
            assert list(csv.reader(a)) == list(csv.reader(b)), name
    ranking = json.loads((GRID / "ranking.json").read_text())
    committed = json.loads((DOCS / "ranking.json").read_text())
    assert ranking["periods_s"] == committed["periods_s"]
    assert ranking["speeds_kmh"] == committed["speeds_kmh"]


def test_first_coupling_form_slice_is_the_kept_forms_limits() -> None:
    """The 350/400 km/h slice at T1 = 0.3 s ran with the Maxwell element's first coupling form;
    eight of its cases rerun with the form kept (form-check-T0.3/) have the same limits, every
    measure of the limit state within two float32 ulps (the bridge feels the train's forces) and
    max Q/P at the limit within 1e-4."""
    from tolerances import MEASURE_RTOL

    check = _rows(NEW / "form-check-T0.3" / "cases.csv")
    committed = {(r["record"], r["speed_kmh"]): r for r in _rows(NEW / "T0.3" / "cases.csv")}
    assert len(check) == 8
    for r in check:
        c = committed[(r["record"], r["speed_kmh"])]
        assert r["state"] == c["state"] == "done"
        assert r["limit_pga_g"] == c["limit_pga_g"]
        for m in ("PA_g", "PV_m/s", "PD_m", "Sa0.2_g", "PSD_m", "VSI_m", "HI_m", "AI_m/s"):
            assert float(r[m]) == pytest.approx(float(c[m]), rel=MEASURE_RTOL), m
        assert abs(float(r["max_qp_at_limit"]) - float(c["max_qp_at_limit"])) < 1e-4
