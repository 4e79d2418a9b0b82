"""Reduce the limit-level time-step studies (research/timestep/step_limits/run.sh) to
docs/step-limits/.

Six studies of the same 44 cases (22 far-field records × 300 km/h × T1 0.5, 1.3 s, 8 halvings)
differ only in the solver: the step dt (2.5e-4 s, the reference; 4.55e-4; 5e-4, the default;
7.14e-4; 1e-3) or, at the default step, the force tolerance (0.1 N instead of 1 N). Every study's
limits are compared case by case with the reference's and with the default's, in units of the
final bracket width (1 g / 2⁸), and at the level of what a study concludes: the median limit per
period, the COV of each measure over the records and the order of the measures (Spearman's rank
correlation with the reference's). CPU per case is the case's own wall time (one worker each).
Writes ``limits.csv`` and ``summary.json``.

Usage: python -m research.timestep.step_limits.reduce RESULTS_DIR OUT_DIR
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import scipy.stats

from railquake_cli.results import CASE_DONE, read_results

STUDIES = (
    ("ref", "dt 2.5e-4 s (reference)"),
    ("fine", "dt 4.55e-4 s"),
    ("default", "dt 5e-4 s (default)"),
    ("tight", "dt 5e-4 s, tolerance 0.1 N"),
    ("714", "dt 7.14e-4 s"),
    ("1e-3", "dt 1e-3 s"),
)
BRACKET_G = 1.0 / 2**8


def _cov(values: np.ndarray) -> np.ndarray:
    return np.std(values, axis=0, ddof=1) / np.mean(values, axis=0)


def _compare(a, b, k: int) -> dict[str, object]:
    """Case-by-case difference of study ``a``'s limits from ``b``'s at period index ``k``."""
    both = (a.state[:, 0, k] == CASE_DONE) & (b.state[:, 0, k] == CASE_DONE)
    d = (a.limit_pga_g[:, 0, k] - b.limit_pga_g[:, 0, k])[both] / BRACKET_G
    rel = (a.limit_pga_g[:, 0, k] / b.limit_pga_g[:, 0, k])[both]
    return {
        "n_compared": int(both.sum()),
        "n_identical": int(np.sum(d == 0.0)),
        "n_within_quarter_bracket": int(np.sum(np.abs(d) <= 0.25)),
        "n_within_one_bracket": int(np.sum(np.abs(d) <= 1.0 + 1e-9)),
        "n_beyond_four_brackets": int(np.sum(np.abs(d) > 4.0 + 1e-9)),
        "max_abs_brackets": float(np.max(np.abs(d))) if d.size else None,
        "median_abs_relative": float(np.median(np.abs(rel - 1.0))) if rel.size else None,
        "p90_abs_relative": float(np.quantile(np.abs(rel - 1.0), 0.9)) if rel.size else None,
        "median_ratio": float(np.median(rel)) if rel.size else None,
        "n_higher": int(np.sum(d > 0)),
        "n_lower": int(np.sum(d < 0)),
    }


def main(results_dir: Path, out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    res = {s: read_results(results_dir / f"step-{s}.h5") for s, _ in STUDIES}
    ref, dflt = res["ref"], res["default"]
    ids, periods, measures = ref.record_ids, ref.periods_s, ref.measures
    rows = []
    summary: dict[str, dict[str, Any]] = {}
    cpu_default = float(np.nansum(dflt.wall_s))
    for s, label in STUDIES:
        r = res[s]
        assert r.record_ids == ids and np.array_equal(r.periods_s, periods)
        entry: dict[str, object] = {
            "label": label,
            "status": r.status,
            "cpu_s": float(np.nansum(r.wall_s)),
            "cpu_ratio_to_default": float(np.nansum(r.wall_s)) / cpu_default,
            "evaluations_per_case": float(np.mean(r.n_evaluations)),
            "n_failed": int(np.sum(r.state == 3)),
        }
        for k, t1 in enumerate(periods):
            done = r.state[:, 0, k] == CASE_DONE
            ok_ref = ref.state[:, 0, k] == CASE_DONE
            cov = _cov(r.measure_values[:, 0, k, :][done])
            cov_ref = _cov(ref.measure_values[:, 0, k, :][ok_ref])
            order = [measures[q] for q in np.argsort(cov)]
            entry[f"{t1:g}"] = {
                "n_done": int(done.sum()),
                "n_censored": int(np.sum(r.state[:, 0, k] == 2)),
                "median_limit_g": float(np.median(r.limit_pga_g[:, 0, k][done])),
                "vs_reference": _compare(r, ref, k),
                "vs_default": _compare(r, dflt, k),
                "cov": {m: float(c) for m, c in zip(measures, cov, strict=True)},
                "measures_by_cov": order,
                "cov_rank_correlation_with_reference": float(
                    scipy.stats.spearmanr(cov, cov_ref).statistic
                ),
                "largest_cov_change_vs_reference": float(np.max(np.abs(cov - cov_ref))),
            }
            for i, rid in enumerate(ids):
                rows.append(
                    {
                        "study": s,
                        "period_s": float(t1),
                        "record": rid,
                        "state": int(r.state[i, 0, k]),
                        "limit_pga_g": float(r.limit_pga_g[i, 0, k]),
                        "brackets_from_reference": float(
                            (r.limit_pga_g[i, 0, k] - ref.limit_pga_g[i, 0, k]) / BRACKET_G
                        ),
                        "evaluations": int(r.n_evaluations[i, 0, k]),
                        "case_wall_s": float(r.wall_s[i, 0, k]),
                    }
                )
        summary[s] = entry
    with open(out_dir / "limits.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    for s, _ in STUDIES:
        e = summary[s]
        print(s, f"cpu ×{e['cpu_ratio_to_default']:.2f}")
        for t1 in periods:
            p = e[f"{t1:g}"]
            print(
                f"  T1 {t1:g}: median {p['median_limit_g']:.4f} g, vs ref {p['vs_reference']}, "
                f"vs default {p['vs_default']}, leaders {p['measures_by_cov'][:3]}, "
                f"rho {p['cov_rank_correlation_with_reference']:.3f}"
            )


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
