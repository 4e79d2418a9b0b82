"""What the safe-run stop changes on a slice: the same study with and without
``search.safe_run_stop`` (two results files from the same code), case by case: states, limits,
limit modes and their times, every stored measure (the limit state's track record after the stop
is the bridge alone: it lacks the train's feedback), evaluations, and the per-case wall times.

    python -m research.window.stop_slice_compare WITHOUT WITH OUT.json

WITHOUT and WITH are results files or `rq export --csv` folders (e.g. a committed slice,
docs/reproduction/cases/T1.9/).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np


def _read(path: str) -> Any:
    from railquake_cli.results import read_results
    from research.reproduction.exports import read_export

    return read_export(path) if Path(path).is_dir() else read_results(path)


def compare(without: str, with_stop: str) -> dict[str, Any]:
    from railquake_cli.results import CASE_DONE

    a, b = _read(without), _read(with_stop)
    assert a.shape == b.shape and a.measures == b.measures
    same_state = a.state == b.state
    la, lb = a.limit_pga_g, b.limit_pga_g
    same_limit = (la == lb) | (np.isnan(la) & np.isnan(lb))
    modes_same = a.limit_mode == b.limit_mode if a.limit_mode is not None else None
    # the measures of the cases whose limit did not move: what the stop changes in the limit
    # state's track record (after the stop the bridge alone, without the train's feedback)
    done = (a.state == CASE_DONE) & (b.state == CASE_DONE) & same_limit
    rel = np.abs(b.measure_values - a.measure_values) / np.maximum(np.abs(a.measure_values), 1e-300)
    per_measure = {
        m: float(np.nanmax(np.where(done, rel[..., i], np.nan))) for i, m in enumerate(a.measures)
    }
    out: dict[str, Any] = {
        "without": str(without),
        "with": str(with_stop),
        "cases": int(a.state.size),
        "states_identical": int(same_state.sum()),
        "limits_identical": int(same_limit.sum()),
        "modes_identical": None if modes_same is None else int(np.sum(modes_same)),
        "evaluations_identical": int(np.sum(a.n_evaluations == b.n_evaluations)),
        "largest_limit_change_g": float(np.nanmax(np.abs(lb - la))),
        "measure_max_relative_change": per_measure,
        "wall_s_without": float(np.nansum(a.wall_s)),
        "wall_s_with": float(np.nansum(b.wall_s)),
        "by_speed": [],
    }
    for j, v in enumerate(a.speeds_kmh):
        out["by_speed"].append(
            {
                "speed_kmh": float(v),
                "limits_identical": int(same_limit[:, j].sum()),
                "cases": int(same_limit[:, j].size),
                "wall_s_without": float(np.nansum(a.wall_s[:, j])),
                "wall_s_with": float(np.nansum(b.wall_s[:, j])),
            }
        )
    changed = np.argwhere(~same_limit | ~same_state)
    out["changed_cases"] = [
        {
            "record": a.records[i].id,
            "speed_kmh": float(a.speeds_kmh[j]),
            "period_s": float(a.periods_s[k]),
            "limit_without_g": float(la[i, j, k]),
            "limit_with_g": float(lb[i, j, k]),
        }
        for i, j, k in changed
    ]
    return out


if __name__ == "__main__":
    doc = compare(sys.argv[1], sys.argv[2])
    Path(sys.argv[3]).write_text(json.dumps(doc, indent=1) + "\n")
    print(json.dumps({k: doc[k] for k in ("cases", "states_identical", "limits_identical",
                                          "modes_identical", "wall_s_without", "wall_s_with")}))  # fmt: skip
