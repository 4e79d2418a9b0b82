"""Which sourced reading of a CRH2-family car could serve as the reproduction's reference train
(docs/model-vehicle.md, "The reference train"): the running range of candidate readings of the
reference preset ``crh2-liu2021`` (Table 3 of the paper, which gives no yaw damper) with a
published yaw damper as a Maxwell element in place of the tuned 1.2e5 N·s/m dashpot, one car
for 60 s with three irregularity seeds (200–420 km/h) and the whole train (8 cars, 100 s, seed
2021) at 350–420 km/h, as research/vehicle/running_range.py judges a preset.

    python -m research.vehicle.reference_candidates docs/vehicle/reference-candidates.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from research.vehicle.running_range import (
    EDGE_CARS,
    EDGE_DURATION_S,
    EDGE_SEED,
    EDGE_SPEEDS_KMH,
    SEEDS,
    SPEEDS_KMH,
)

SDITT_YAW = {
    "series_stiffness_Npm": 8.82e6,
    "law": {"slopes_Nspm": [2.4525e6, 4.995e4], "breakpoints_mps": [0.004]},
}
MPE_YAW = {
    "series_stiffness_Npm": 1.0e7,
    "law": {"slopes_Nspm": [3.0e5, 2.0e4], "breakpoints_mps": [0.01]},
}
CANDIDATES: dict[str, dict[str, Any]] = {
    "crh2-liu2021 + CRH380A yaw damper (SDITT v6)": {
        "preset": "crh2-liu2021",
        "settings": {"train.c_yaw_Nspm": 0.0, "train.yaw_damper": SDITT_YAW},
    },
    "crh2-liu2021 + MPE 2019 yaw damper": {
        "preset": "crh2-liu2021",
        "settings": {"train.c_yaw_Nspm": 0.0, "train.yaw_damper": MPE_YAW},
    },
}


def judge(preset: str, settings: dict[str, Any]) -> dict[str, Any]:
    from railquake_cli.study.running import preset_params, stability_report

    base = list(settings.items())
    runs = []
    for seed in SEEDS:
        params = preset_params(preset, [*base, ("train.cars", 1), ("track.seed", seed)])
        runs.append({"seed": seed, **stability_report(params, SPEEDS_KMH)})
    params = preset_params(preset, [*base, ("train.cars", EDGE_CARS), ("track.seed", EDGE_SEED)])
    train = stability_report(params, EDGE_SPEEDS_KMH, duration_s=EDGE_DURATION_S)
    clean = [r["runs_without_hunting_to_kmh"] for r in runs]
    return {
        "preset": preset,
        "settings": settings,
        "linear_critical_speed_kmh": runs[0]["linear_critical_speed_kmh"],
        "runs_without_hunting_to_kmh": None if None in clean else min(clean),
        "train_runs_without_hunting_to_kmh": train["runs_without_hunting_to_kmh"],
        "runs": runs,
        "train": train,
    }


if __name__ == "__main__":
    out: dict[str, Any] = {
        "speeds_kmh": list(SPEEDS_KMH),
        "seeds": list(SEEDS),
        "train": {"cars": EDGE_CARS, "duration_s": EDGE_DURATION_S, "seed": EDGE_SEED,
                  "speeds_kmh": list(EDGE_SPEEDS_KMH)},
        "candidates": {},
    }  # fmt: skip
    for name, c in CANDIDATES.items():
        out["candidates"][name] = doc = judge(c["preset"], c["settings"])
        print(name, doc["runs_without_hunting_to_kmh"], doc["train_runs_without_hunting_to_kmh"],
              file=sys.stderr, flush=True)  # fmt: skip
    if len(sys.argv) > 1:
        Path(sys.argv[1]).write_text(json.dumps(out, indent=1) + "\n")
