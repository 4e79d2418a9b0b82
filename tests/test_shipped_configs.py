"""The configs shipped in configs/ are valid studies (the docs and `make demo` rely on them)."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from railquake_cli.study.config import load_study

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


def test_example_is_the_documented_grid():
    study = load_study(CONFIGS / "example.yaml")
    assert study.shape == (8, 2, 3)
    assert study.speeds_kmh == (250.0, 350.0) and study.periods_s == (0.3, 0.9, 1.5)
    assert study.params.train.cars == 8


def test_reference_is_the_papers_grid_on_the_far_field_set():
    study = load_study(CONFIGS / "reference.yaml")
    assert len(study.records) == 44
    assert study.speeds_kmh == tuple(float(v) for v in range(100, 401, 50))
    assert study.periods_s == tuple(round(0.1 + 0.2 * i, 10) for i in range(10))
    assert study.config.search.steps == 8


def test_peer_template_is_a_valid_schema():
    study = load_study(CONFIGS / "peer-template.yaml", resolve_records=False)
    assert study.config.records[0].source.startswith("peer:")


def test_reproduction_sensitivity_runs_keep_the_reference_method():
    ref = load_study(CONFIGS / "reference.yaml")
    assert ref.config.search.check_zero is False  # docs/performance.md: limits unchanged
    near = load_study(CONFIGS / "reproduce-nearfield.yaml")
    assert near.shape == (28, 3, 10) and near.periods_s == ref.periods_s
    real = load_study(CONFIGS / "reproduce-realizations.yaml")
    assert real.config.search.realizations == 3 and real.n_cases == 110
    for study in (near, real):
        assert study.params == ref.params  # the same model, criterion and solver
        assert study.config.search.steps == ref.config.search.steps
        assert study.config.search.pga_max_g == ref.config.search.pga_max_g
        assert study.config.window == ref.config.window
    # the window sensitivity: the reference method but the criterion window, on three periods
    win = load_study(CONFIGS / "reproduce-window.yaml")
    assert win.shape == (44, 7, 3) and win.params == ref.params
    assert win.config.search == ref.config.search and win.config.measures == ref.config.measures
    assert (win.config.window.arias_from, win.config.window.arias_to) == (0.05, 0.95)
    assert (ref.config.window.arias_from, ref.config.window.arias_to) == (0.0, 1.0)


def test_the_small_magnitude_sensitivity_study_and_its_catalogue():
    """configs/reproduce-small-magnitude.yaml: the reference method on M 5.2–6.5 records whose
    catalogue (committed) names the public source of each; the records themselves are not
    shipped, so the study is only loaded where they have been put in records/."""
    from railquake_cli.records.catalogue import read_catalogue

    path = ROOT / "docs" / "reproduction" / "sensitivity" / "small-magnitude-records.csv"
    cat = read_catalogue(path)
    assert len(cat.by_id) == 52
    mags = [e.magnitude for e in cat.by_id.values()]
    assert all(m is not None and 5.0 <= m <= 6.5 for m in mags)
    assert len({e.event for e in cat.by_id.values()}) == 17
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert all(r["repo"] and len(r["commit"]) == 40 and r["path"].upper().endswith(".AT2")
               for r in rows)  # fmt: skip
    if not (ROOT / "records" / "small-magnitude").is_dir():
        pytest.skip("records/small-magnitude/ not here (third-party records, not shipped)")
    ref = load_study(CONFIGS / "reference.yaml")
    small = load_study(CONFIGS / "reproduce-small-magnitude.yaml")
    assert small.shape == (52, 3, 3) and small.params == ref.params
    assert small.config.search == ref.config.search and small.config.window == ref.config.window


def test_the_bumpstop_sensitivity_changes_only_the_stops():
    import dataclasses

    ref = load_study(CONFIGS / "reference.yaml")
    stops = load_study(CONFIGS / "reproduce-bumpstops.yaml")
    assert stops.shape == (44, 3, 3)
    assert stops.params.train.lateral_bumpstop_clearance_m == 0.04
    assert ref.params.train.lateral_bumpstop_clearance_m is None
    same_train = dataclasses.replace(stops.params.train, lateral_bumpstop_clearance_m=None)
    assert dataclasses.replace(stops.params, train=same_train) == ref.params
    assert stops.config.search == ref.config.search and stops.config.window == ref.config.window
