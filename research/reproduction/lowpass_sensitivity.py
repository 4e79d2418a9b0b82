"""Does the 25 Hz low-pass of the track record decide the ranking? (docs/reproduction.md)

Re-runs the limit-state run of every done case of one speed of a reproduction slice (the
stored limit PGA; one safe run per case), measures its whole-record track record with the
study's conditioning (which must give back the stored measures) and without the low-pass, and
prints the COV over records of every measure both ways.

    python -m research.reproduction.lowpass_sensitivity out/reproduce/T0.9.yaml out/reproduce/T0.9.h5 250
"""

from __future__ import annotations

import dataclasses
import json
import sys

import numpy as np


def lowpass_sensitivity(study_path: str, results_path: str, speed_kmh: float) -> dict:
    from railquake_cli.measures import intensity_measures
    from railquake_cli.measures.conditioning import condition_motion
    from railquake_cli.results import CASE_DONE, read_results
    from railquake_cli.results.schema import as_stored
    from railquake_cli.study.config import load_study
    from railquake_cli.study.plan import build_tasks, load_records

    study = load_study(study_path)
    res = read_results(results_path)
    tasks = build_tasks(study, load_records(study))
    j = int(np.argmin(np.abs(res.speeds_kmh - speed_kmh)))
    names = list(res.measures)
    with_lp, without_lp, stored = [], [], []
    for (i, jj, k), task in sorted(tasks.items()):
        if jj != j or res.state[i, j, k] != CASE_DONE:
            continue
        case = task.prepare()
        run = case.run(float(res.limit_pga_g[i, j, k]), stop_on_exceed=False)
        tr = case.track_record(run)
        rows = []
        for cond in (task.conditioning, dataclasses.replace(task.conditioning, lowpass_hz=None)):
            (a, v, d), dt = condition_motion(
                (tr.accel_mps2, tr.velocity_mps, tr.displacement_m), tr.dt_s, cond
            )
            a, v, d = as_stored(a), as_stored(v), as_stored(d)
            m = intensity_measures(a, dt, task.period_s, task.measure_options, velocity_mps=v,
                                   displacement_m=d)  # fmt: skip
            rows.append([float(m[n]) for n in names])
        with_lp.append(rows[0])
        without_lp.append(rows[1])
        stored.append(res.measure_values[i, j, k].tolist())
    a, b, s = (np.array(x) for x in (with_lp, without_lp, stored))

    def cov(x: np.ndarray) -> list[float]:
        return (np.std(x, axis=0, ddof=1) / np.mean(x, axis=0)).tolist()

    return {
        "speed_kmh": float(res.speeds_kmh[j]),
        "period_s": float(res.periods_s[0]),
        "records": int(a.shape[0]),
        "max_rel_diff_rerun_vs_stored": float(np.max(np.abs(a - s) / np.abs(s))),
        "cov_with_lowpass": dict(zip(names, cov(a), strict=True)),
        "cov_without_lowpass": dict(zip(names, cov(b), strict=True)),
        "median_ratio_without_over_with": dict(
            zip(names, np.median(b / a, axis=0).tolist(), strict=True)
        ),
    }


if __name__ == "__main__":
    study, results, speed = sys.argv[1], sys.argv[2], float(sys.argv[3])
    print(json.dumps(lowpass_sensitivity(study, results, speed), indent=1))
