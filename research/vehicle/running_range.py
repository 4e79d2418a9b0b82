"""The running range of every train preset (docs/model-vehicle.md, "Running range"): the linear
critical speed and ``rq train stability``'s quiet, irregular bridge runs per speed, for three
irregularity samples (the default seed 2021 and seeds 1, 2), one car, 60 s, T1 = 0.3 s.

    python -m research.vehicle.running_range docs/vehicle/running-range.json [PRESET ...]
    python -m research.vehicle.running_range --train docs/vehicle/running-range-8car.json

With presets named, only their entries of the file are recomputed (the others are kept).
``--train``: the whole train at the speeds near the edge (8 cars, 100 s, seed 2021, 350–420
km/h), the check that one car for 60 s does not hide a later onset (``EDGE_*``).

The evidence for a preset's stated running range: the highest speed of the grid up to which no
run of any seed hunts or exceeds Q/P (``runs_without_hunting_to_kmh``, the minimum over seeds),
rounded down to a multiple of 50 km/h (``rule_running_range_kmh``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

SPEEDS_KMH = (200.0, 250.0, 300.0, 350.0, 380.0, 400.0, 420.0)
SEEDS = (2021, 1, 2)
EDGE_SPEEDS_KMH = (350.0, 380.0, 400.0, 420.0)
EDGE_CARS, EDGE_DURATION_S, EDGE_SEED = 8, 100.0, 2021


def preset_ranges(presets: list[str] | None = None) -> dict[str, Any]:
    from railquake_cli.model.presets import load_preset, preset_names
    from railquake_cli.study.running import preset_params, stability_report

    out: dict[str, Any] = {"speeds_kmh": list(SPEEDS_KMH), "seeds": list(SEEDS), "presets": []}
    for name in presets or preset_names():
        runs = []
        for seed in SEEDS:
            params = preset_params(name, [("train.cars", 1), ("track.seed", seed)])
            doc = stability_report(params, SPEEDS_KMH)
            runs.append({"seed": seed, **doc})
            print(name, seed, doc["runs_without_hunting_to_kmh"], file=sys.stderr, flush=True)
        clean = [r["runs_without_hunting_to_kmh"] for r in runs]
        out["presets"].append(
            {
                "preset": name,
                "stated_running_range_kmh": load_preset(name).running_range_kmh,
                "linear_critical_speed_kmh": runs[0]["linear_critical_speed_kmh"],
                "hunting_frequency_hz": runs[0]["hunting_frequency_hz"],
                "hunting_mode": runs[0]["hunting_mode"],
                "runs_without_hunting_to_kmh": None if None in clean else min(clean),
                "rule_running_range_kmh": None if None in clean else 50.0 * (min(clean) // 50),
                "runs": runs,
            }
        )
    return out


def train_edge(presets: list[str] | None = None) -> dict[str, Any]:
    """Every preset's whole train near the edge of its range (``EDGE_*``)."""
    from railquake_cli.model.presets import preset_names
    from railquake_cli.study.running import preset_params, stability_report

    out: dict[str, Any] = {
        "speeds_kmh": list(EDGE_SPEEDS_KMH),
        "cars": EDGE_CARS,
        "duration_s": EDGE_DURATION_S,
        "seed": EDGE_SEED,
        "presets": [],
    }
    for name in presets or preset_names():
        params = preset_params(name, [("train.cars", EDGE_CARS), ("track.seed", EDGE_SEED)])
        doc = stability_report(params, EDGE_SPEEDS_KMH, duration_s=EDGE_DURATION_S)
        print(name, doc["runs_without_hunting_to_kmh"], file=sys.stderr, flush=True)
        out["presets"].append({"preset": name, **doc})
    return out


def _merge(path: Path, doc: dict[str, Any]) -> dict[str, Any]:
    """``doc``'s preset entries replacing those of the file at ``path`` (kept in its order)."""
    if not path.exists():
        return doc
    old = json.loads(path.read_text())
    new = {p["preset"]: p for p in doc["presets"]}
    kept = [new.pop(p["preset"], p) for p in old["presets"]]
    return {**doc, "presets": kept + list(new.values())}


if __name__ == "__main__":
    args = sys.argv[1:]
    edge = bool(args) and args[0] == "--train"
    args = args[1:] if edge else args
    names = args[1:] or None
    doc = train_edge(names) if edge else preset_ranges(names)
    if args:
        out = Path(args[0])
        out.parent.mkdir(parents=True, exist_ok=True)
        doc = _merge(out, doc) if names else doc
        out.write_text(json.dumps(doc, indent=1) + "\n")
    print(json.dumps({p["preset"]: p["runs_without_hunting_to_kmh"] for p in doc["presets"]}))
