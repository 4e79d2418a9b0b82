"""`rq track` then `rq check` on every limit state of a results file (issue 8, docs/usage.md).

For every case with a limit state: export its whole-record track motion (AT2 + VT2 + DT2) with
`rq track`, check it with `rq check --measure M` for each of the 15 measures, with and without
the velocity/displacement files, and compare with the stored measures. Prints the largest
relative differences (JSON). Usage: python -m research.track_record.track_check_roundtrip RESULTS.h5
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np
from click.testing import CliRunner

from railquake_cli.cli.main import cli
from railquake_cli.results import CASE_DONE, read_results


def main(path: str) -> dict[str, object]:
    res = read_results(path)
    runner = CliRunner()
    worst_vd: dict[str, float] = {m: 0.0 for m in res.measures}
    worst_bare: dict[str, float] = {m: 0.0 for m in res.measures}
    n = 0
    with tempfile.TemporaryDirectory() as tmp:
        for i, j, k in zip(*np.nonzero(res.state == CASE_DONE), strict=True):
            rid = res.record_ids[i]
            v, t1 = f"{res.speeds_kmh[j]:g}", f"{res.periods_s[k]:g}"
            files = [str(Path(tmp) / f"c.{ext}") for ext in ("AT2", "VT2", "DT2")]
            args = ["track", path, "--record", rid, "--speed", v, "--period", t1, "-o", files[0]]
            vd_out = ["--velocity", files[1], "--displacement", files[2], "--force"]
            out = runner.invoke(cli, args + vd_out)
            assert out.exit_code == 0, out.output
            base = ["check", files[0], "--period", t1, "--speed", v, "--results", path, "--json"]
            vd = ["--velocity", files[1], "--displacement", files[2]]
            for q, m in enumerate(res.measures):
                stored = float(res.measure_values[i, j, k, q])
                for extra, worst in ((vd, worst_vd), ([], worst_bare)):
                    if not extra and m not in ("PV", "PD"):
                        continue
                    r = runner.invoke(cli, base + extra + ["--measure", m])
                    assert r.exit_code in (0, 3), r.output
                    value = json.loads(r.stdout)["value"]
                    worst[m] = max(worst[m], abs(value / stored - 1.0))
            n += 1
    summary = {
        "results": path,
        "limit_states": n,
        "max_rel_diff_with_vt2_dt2": worst_vd,
        "max_rel_diff_acceleration_only": {m: worst_bare[m] for m in ("PV", "PD")},
    }
    print(json.dumps(summary, indent=1))
    return summary


if __name__ == "__main__":
    main(sys.argv[1])
