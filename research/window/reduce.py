"""Reduce the criterion-window studies (research/window/run.sh) to docs/window-study/.

For each window (Arias 5–95 %, 2–98 %, the whole record) and period: every record's limit PGA,
its ratio to the whole-record limit, the window's length, and the COV of every measure over the
records (the studies differ only in the window). Writes ``limits.csv``, ``cov.csv`` and
``summary.json``.

Usage: python -m research.window.reduce RESULTS_DIR OUT_DIR
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np

from railquake_cli.results import CASE_DONE, read_results

WINDOWS = (("a595", "Arias 5-95 %"), ("a298", "Arias 2-98 %"), ("whole", "whole record"))


def main(results_dir: Path, out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    res = {w: read_results(results_dir / f"window-{w}.h5") for w, _ in WINDOWS}
    whole = res["whole"]
    ids = whole.record_ids
    periods = whole.periods_s
    rows = []
    summary: dict[str, dict[str, object]] = {}
    for w, label in WINDOWS:
        r = res[w]
        assert r.record_ids == ids and np.array_equal(r.periods_s, periods)
        summary[w] = {"label": label, "status": r.status}
        for k, t1 in enumerate(periods):
            done = (r.state[:, 0, k] == CASE_DONE) & (whole.state[:, 0, k] == CASE_DONE)
            ratio = r.limit_pga_g[:, 0, k] / whole.limit_pga_g[:, 0, k]
            for i, rid in enumerate(ids):
                rows.append(
                    {
                        "window": w,
                        "period_s": float(t1),
                        "record": rid,
                        "state": int(r.state[i, 0, k]),
                        "limit_pga_g": float(r.limit_pga_g[i, 0, k]),
                        "ratio_to_whole": float(ratio[i]),
                        "evaluations": int(r.n_evaluations[i, 0, k]),
                        "case_wall_s": float(r.wall_s[i, 0, k]),
                    }
                )
            x = ratio[done]
            vals = r.measure_values[:, 0, k, :][r.state[:, 0, k] == CASE_DONE]
            cov = {
                m: float(np.std(vals[:, q], ddof=1) / np.mean(vals[:, q]))
                for q, m in enumerate(r.measures)
            }
            lim = r.limit_pga_g[:, 0, k][r.state[:, 0, k] == CASE_DONE]
            summary[w][f"{t1:g}"] = {
                "n_done": int((r.state[:, 0, k] == CASE_DONE).sum()),
                "n_censored": int((r.state[:, 0, k] == 2).sum()),
                "limit_ratio_to_whole_median": float(np.median(x)) if x.size else None,
                "limit_ratio_to_whole_min": float(np.min(x)) if x.size else None,
                "limit_ratio_to_whole_max": float(np.max(x)) if x.size else None,
                "records_with_higher_limit_than_whole": int(np.sum(x > 1 + 1e-12)),
                "limit_pga_cov": float(np.std(lim, ddof=1) / np.mean(lim)),
                "mean_case_wall_s": float(np.nanmean(r.wall_s[:, 0, k])),
                "cov": cov,
            }
    with open(out_dir / "limits.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    with open(out_dir / "cov.csv", "w", newline="") as fh:
        wr2 = csv.writer(fh)
        wr2.writerow(["window", "period_s", *whole.measures])
        for w, _ in WINDOWS:
            for t1 in periods:
                c = summary[w][f"{t1:g}"]["cov"]  # type: ignore[index]
                wr2.writerow([w, f"{t1:g}", *(f"{c[m]:.4f}" for m in whole.measures)])
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(
        json.dumps(
            {w: {k: v for k, v in s.items() if k != "label"} for w, s in summary.items()}, indent=1
        )[:4000]
    )


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
