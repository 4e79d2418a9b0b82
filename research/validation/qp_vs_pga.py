"""``python -m research.validation.qp_vs_pga``: max Q/P against PGA for the records of validation 10
(docs/model-validation.md): the test's 8-step grid from 0 to the first exceedance, and a
0.01 g scan that shows where max Q/P is not monotonic. Printed as Markdown.
"""

from __future__ import annotations

import itertools

import numpy as np

from railquake_cli.model.params import ModelParams, TrainParams
from railquake_cli.model.run import prepare_case
from railquake_cli.records import load_record

CASES = [
    ("RSN953_a", (4.0, 8.0)),
    ("RSN960_b", (4.37, 9.93)),
    ("RSN1602_a", (9.45, 15.45)),
    ("RSN1787_a", (4.98, 10.98)),
]
PARAMS = ModelParams(train=TrainParams(cars=1))
SPEED_KMH, T1_S = 300.0, 0.7
LIMIT = 0.8


def first_exceedance(case, step=0.05, tol=0.005):
    lo, g = 0.0, step
    while not case.run(g, stop_on_exceed=True).criterion_exceeded:
        lo, g = g, g + step
    hi = g
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if case.run(mid, stop_on_exceed=True).criterion_exceeded:
            hi = mid
        else:
            lo = mid
    return hi


def main() -> None:
    print(
        "| record, window | first exceedance [g] | max Q/P on 0 … p* in 8 steps | growing steps |"
    )
    print("|---|---|---|---|")
    scans = {}
    for rid, window in CASES:
        rec = load_record(f"fema-p695:farfield/{rid}")
        case = prepare_case(PARAMS, rec.accel_g, rec.meta.dt_s, SPEED_KMH, T1_S, window)
        p_star = first_exceedance(case)
        grid = np.linspace(0.0, p_star, 9)
        qp = [case.run(float(a), stop_on_exceed=False).max_qp for a in grid]
        growing = int(np.sum(np.diff(qp) > 0))
        print(
            f"| {rid} {window[0]}–{window[1]} s | {p_star:.3f} | "
            + ", ".join(f"{q:.3f}" for q in qp)
            + f" | {growing}/8 |"
        )
        fine = np.round(np.arange(0.01, p_star + 1e-9, 0.01), 2)
        scans[rid] = [(a, case.run(float(a), stop_on_exceed=False)) for a in fine]
    print("\n0.01 g scans: PGA steps where max Q/P falls (PGA: max Q/P, wheel, time)\n")
    for rid, rows in scans.items():
        drops = [
            f"{a0:.2f} → {a1:.2f} g: {r0.max_qp:.3f} → {r1.max_qp:.3f} ({r0.wheel_of_max} at "
            f"{r0.time_of_max_s:.2f} s → {r1.wheel_of_max} at {r1.time_of_max_s:.2f} s)"
            for (a0, r0), (a1, r1) in itertools.pairwise(rows)
            if r1.max_qp < r0.max_qp
        ]
        print(f"- {rid}: {len(drops)} of {len(rows) - 1} steps fall" + (": " if drops else ""))
        for d in drops:
            print(f"  - {d}")


if __name__ == "__main__":
    main()
