"""How far the car bodies swing on their air springs in a study's limit states: each case's
limit state (the largest safe amplitude of its search, from an `rq export --csv` folder) is run
again, with histories, exactly as the study set it up (the study file's tasks, `build_tasks`), and
the largest secondary lateral deflection (car body against bogie, any bogie) and wheel–rail
lateral displacement (any wheelset) of the run are reported.

Why: `rq`'s default train has no secondary lateral bump stop (DESIGN §2.1: no sourced CRH2
values; docs/model-vehicle.md). A real air-spring bogie stops the body at a free play of a few
centimetres, so a limit state whose body swings further than that is one the real train reaches
differently. This says how many of a study's limit states are in that range, per speed and
period.

    python -m research.reproduction.limit_state_deflection STUDY.yaml EXPORT_DIR [OUT.json]
        [--speeds 150,250] [--periods 0.9] [--records N]

Check built in: the rerun's max Q/P must equal the exported ``max_qp_at_limit`` (the run is
deterministic), reported as the largest absolute difference; a rerun that does not reproduce it
is counted as ``mismatched``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

CLEARANCES_M = (0.04, 0.06)  # free plays to count against (air-spring bogies: a few cm)


def rerun_limit_states(
    study_path: Path,
    export: Path,
    speeds: set[float] | None = None,
    periods: set[float] | None = None,
    max_records: int | None = None,
) -> list[dict[str, Any]]:
    """One row per rerun case: record, speed, period, limit, max Q/P (exported, rerun), the
    largest secondary lateral deflection and wheel–rail lateral displacement [m]."""
    import pandas as pd

    from railquake_cli.study.config import load_study
    from railquake_cli.study.plan import build_tasks, load_records

    study = load_study(study_path)
    records = load_records(study)
    tasks = {
        (t.record_id, t.speed_kmh, t.period_s): t for t in build_tasks(study, records).values()
    }
    df = pd.read_csv(export / "cases.csv")
    df = df[df["state"] == "done"]
    if speeds:
        df = df[df["speed_kmh"].isin(speeds)]
    if periods:
        df = df[df["period_s"].round(6).isin({round(p, 6) for p in periods})]
    if max_records:
        keep = list(dict.fromkeys(df["record"]))[:max_records]
        df = df[df["record"].isin(keep)]
    rows = []
    for r in df.itertuples(index=False):
        key = (r.record, float(r.speed_kmh), float(r.period_s))
        task = tasks.get(key)
        if task is None:
            raise SystemExit(f"{export}: case {key} is not a case of {study_path}")
        run = task.prepare().run(float(r.limit_pga_g), stop_on_exceed=True, histories=True)
        h = run.histories or {}
        rows.append(
            {
                "record": r.record,
                "speed_kmh": float(r.speed_kmh),
                "period_s": float(r.period_s),
                "limit_pga_g": float(r.limit_pga_g),
                "max_qp_exported": float(r.max_qp_at_limit),
                "max_qp_rerun": float(run.max_qp),
                "secondary_lateral_deflection_m": float(
                    np.max(np.abs(h["secondary_lateral_deflection_m"]))
                ),
                "wheel_rail_lateral_m": float(np.max(np.abs(h["wheel_rail_dy_m"]))),
            }
        )
    return rows


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per (speed, period): cases, median and largest secondary deflection, and the share of
    limit states beyond each clearance of CLEARANCES_M; the rerun check."""
    groups: dict[tuple[float, float], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["period_s"], r["speed_kmh"]), []).append(r)
    out = []
    for (T1, v), g in sorted(groups.items()):
        d = np.array([r["secondary_lateral_deflection_m"] for r in g])
        out.append(
            {
                "period_s": T1,
                "speed_kmh": v,
                "cases": len(g),
                "median_m": round(float(np.median(d)), 4),
                "max_m": round(float(np.max(d)), 4),
                **{
                    f"share_above_{c * 1000:.0f}mm": round(float(np.mean(d > c)), 3)
                    for c in CLEARANCES_M
                },
            }
        )
    diffs = [abs(r["max_qp_rerun"] - r["max_qp_exported"]) for r in rows]
    return {
        "groups": out,
        "rerun_check": {
            "cases": len(rows),
            "max_abs_qp_difference": max(diffs) if diffs else math.nan,
            "mismatched": int(sum(x > 1e-9 for x in diffs)),
        },
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("study", type=Path)
    ap.add_argument("export", type=Path)
    ap.add_argument("out", type=Path, nargs="?")
    ap.add_argument("--speeds", default="")
    ap.add_argument("--periods", default="")
    ap.add_argument("--records", type=int, default=None)
    a = ap.parse_args()
    speeds = {float(x) for x in a.speeds.split(",") if x}
    periods = {float(x) for x in a.periods.split(",") if x}
    rows = rerun_limit_states(a.study, a.export, speeds, periods, a.records)
    doc = {"study": str(a.study), "export": str(a.export), **summarise(rows), "cases": rows}
    text = json.dumps(doc, indent=1)
    if a.out:
        a.out.write_text(text + "\n")
    print(
        "| T1 | speed | cases | secondary lateral deflection: median, max | beyond 40 mm | beyond 60 mm |"
    )
    print("|---|---|---|---|---|---|")
    for g in doc["groups"]:
        print(
            f"| {g['period_s']:g} s | {g['speed_kmh']:g} km/h | {g['cases']} | "
            f"{g['median_m'] * 1000:.0f}, {g['max_m'] * 1000:.0f} mm | "
            f"{g['share_above_40mm']:.0%} | {g['share_above_60mm']:.0%} |"
        )
    print("rerun check:", doc["rerun_check"])


if __name__ == "__main__":
    main()
