"""research/diverged/splice.py: a committed export's failed-by-divergence rows replaced by a
restricted rerun's, every other row byte for byte, and refused when a shared case differs."""

from __future__ import annotations

import csv

import pytest

from research.diverged import splice as sp

HEADER = ["record", "speed_kmh", "period_s", "state", "limit_pga_g", "bracket_upper_pga_g",
          "max_qp_at_limit", "limit_mode", "n_evaluations", "wall_s", "PA_g", "message"]  # fmt: skip
DIVERGED = "RunFailure: run diverged at record time 10.008 s (a displacement exceeded 1.0 m)"


def _write(folder, rows, extra=()):
    folder.mkdir()
    with open(folder / "cases.csv", "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(HEADER + list(extra))
        for r in rows:
            w.writerow(r + ["x"] * len(extra))


def _committed(tmp_path):
    rows = [
        ["S1", "150.0", "0.1", "failed", "", "", "", "", "0", "2.2", "", DIVERGED],
        ["S1", "250.0", "0.1", "done", "0.25", "0.2539", "0.79", "flange_climb", "9", "5", "0.3", ""],
        ["S2", "150.0", "0.1", "failed", "", "", "", "", "0", "1.0", "", "ParameterError: x"],
    ]  # fmt: skip
    _write(tmp_path / "committed", rows)
    return tmp_path / "committed"


def test_splice_replaces_only_the_diverged_rows(tmp_path):
    committed = _committed(tmp_path)
    before = (committed / "cases.csv").read_text().splitlines()
    new = [
        ["S1", "150.0", "0.1", "done", "0.41", "0.414", "0.56", "wheel_lift", "9", "70", "0.42",
         "3 of 9 runs diverged and counted as unsafe (search.on_diverged), the lowest at 0.4375 g"],
        ["S1", "250.0", "0.1", "done", "0.25", "0.2539", "0.79", "flange_climb", "9", "60",
         "0.3000000001", ""],
    ]  # fmt: skip
    _write(tmp_path / "new", new, extra=["PD_rel_m"])  # a measure stored since: left out
    lines, bad = sp.check(committed, [tmp_path / "new"])
    assert bad == 0 and len(lines) == 1 and "same" in lines[0]
    (done,) = sp.splice(committed, [tmp_path / "new"])
    assert done.startswith("S1 150 km/h T1 0.1 s: failed -> done 0.41 g")
    after = (committed / "cases.csv").read_text().splitlines()
    assert after[0] == before[0] and after[2:] == before[2:]  # the header and the other rows
    row = next(csv.DictReader(open(committed / "cases.csv")))
    assert row["state"] == "done" and row["PA_g"] == "0.42" and "PD_rel_m" not in row


def test_a_shared_case_that_differs_stops_the_splice(tmp_path):
    committed = _committed(tmp_path)
    new = [
        ["S1", "150.0", "0.1", "done", "0.41", "0.414", "0.56", "wheel_lift", "9", "70", "0.42", ""],
        ["S1", "250.0", "0.1", "done", "0.2539", "0.2578", "0.79", "flange_climb", "9", "60", "0.3", ""],
    ]  # fmt: skip
    _write(tmp_path / "new", new)
    lines, bad = sp.check(committed, [tmp_path / "new"])
    assert bad == 1 and "limit_pga_g" in lines[0]
    assert sp.main(["splice", str(committed), str(tmp_path / "new")]) == 1
    assert "failed" in (committed / "cases.csv").read_text().splitlines()[1]


def test_a_diverged_case_missing_from_the_rerun_is_refused(tmp_path):
    committed = _committed(tmp_path)
    _write(tmp_path / "new", [])
    with pytest.raises(SystemExit):
        sp.splice(committed, [tmp_path / "new"])
