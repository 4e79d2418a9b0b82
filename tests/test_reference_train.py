"""The reference train with the sourced yaw damper (docs/reproduction.md, "The reference train at
350 and 400 km/h"): what comparison.json states per slice is what the committed exports give,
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
