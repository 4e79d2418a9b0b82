"""COV of every measure in two results files of the same grid, side by side (issue 8: the example
before and after the whole-record track record). Writes a CSV; prints it.

Usage: python -m research.track_record.compare_cov BEFORE.json AFTER.h5 OUT.csv
(BEFORE.json: the `rq rank --json` of the older file, which this rq cannot read: format 1.)
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

from railquake_cli.reduce import reduce_study
from railquake_cli.results import read_results


def main(before_json: str, after_h5: str, out_csv: str) -> None:
    before = json.loads(Path(before_json).read_text(encoding="utf-8"))
    res = read_results(after_h5)
    red = reduce_study(
        res.measure_values, res.state, res.speeds_kmh, res.periods_s, res.measures, res.units
    )
    cov_after = red.cov.cov  # (n_speeds, n_periods, n_measures)
    rows = []
    for q, m in enumerate(res.measures):
        for j, v in enumerate(res.speeds_kmh):
            for k, t in enumerate(res.periods_s):
                b = before["cov"][m][j][k]
                a = float(cov_after[j, k, q])
                rows.append([m, f"{v:g}", f"{t:g}", f"{b:.3f}", f"{a:.3f}"])
    with open(out_csv, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["measure", "speed_kmh", "period_s", "cov_before", "cov_after"])
        w.writerows(rows)
    for r in rows:
        print(",".join(r))


if __name__ == "__main__":
    main(*sys.argv[1:4])
