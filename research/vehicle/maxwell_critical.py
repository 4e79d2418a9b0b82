"""The linear critical speed of every preset with its anti-yaw dampers as Maxwell elements
(model/stability.py, ``series_stiffness``; the law linearised at its first slope), against the
series stiffness, beside the dashpot (no series stiffness) and the car without anti-yaw damper.

Usage: python -m research.vehicle.maxwell_critical OUT.json
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path

from railquake_cli.model.presets import load_preset, preset_names
from railquake_cli.model.stability import critical_speed

SERIES_NPM = (1e13, 3e7, 1e7, 8.8e6, 3e6, 1e6, 3e5, 1e5)
V_MAX_KMH = 900.0


def _kmh(v: float) -> float | None:
    return None if math.isinf(v) else round(v, 1)


def main(out: Path) -> None:
    rows = []
    for name in preset_names():
        p = load_preset(name)
        train, contact = p.train(), p.contact()
        rows.append(
            {
                "preset": name,
                "c_yaw_Nspm": train.c_yaw_Nspm,
                "dashpot_kmh": _kmh(critical_speed(train, contact, v_max=V_MAX_KMH).speed_kmh),
                "no_yaw_damper_kmh": _kmh(
                    critical_speed(
                        dataclasses.replace(train, c_yaw_Nspm=0.0), contact, v_max=V_MAX_KMH
                    ).speed_kmh
                ),
                "maxwell_kmh": {
                    f"{k:g}": _kmh(
                        critical_speed(
                            train, contact, v_max=V_MAX_KMH, series_stiffness={"antiyaw": k}
                        ).speed_kmh
                    )
                    for k in SERIES_NPM
                },
            }
        )
    doc = {
        "what": "linear critical speed [km/h] (null: stable to v_max), anti-yaw dampers as Maxwell "
        "elements of series stiffness k_s [N/m] (keys), their coefficient the law's first slope",
        "v_max_kmh": V_MAX_KMH,
        "presets": rows,
    }
    out.write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
