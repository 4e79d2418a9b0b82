"""When does a run diverge? The evidence behind ``search.on_diverged``'s default (issue 25).

For each case of a small set (records × speeds × periods, one train preset at a time) every
amplitude of a geometric ladder is run twice through the study's own prepared case: as a
bisection run sees it (``stop_on_exceed=True``: the run stops at the first exceedance) and to
the end of the window (``stop_on_exceed=False``). Each run is ``safe``, ``exceed`` (the criterion
fired; its mode) or ``diverged`` (a displacement passed ``solver.divergence_m``; its record
time). The case's limit under the criterion is the study's own bisection (``search:``), with a
diverged run counted unsafe, and the script prints which amplitudes diverged against it.

    python -m research.diverged.onset STUDY.yaml [--ladder 0.25,0.5,1,2,4,8,16] [--json OUT]
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from railquake_cli.errors import RunFailure
from railquake_cli.study.config import load_study
from railquake_cli.study.plan import build_tasks, load_records
from railquake_cli.study.search import find_limit

LADDER_G = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)


def verdict(case: Any, pga_g: float, stop: bool) -> dict[str, Any]:
    try:
        run = case.run(pga_g, stop_on_exceed=stop)
    except RunFailure as exc:
        text = str(exc)
        t = text.split("record time ")[1].split(" s")[0] if "record time " in text else "?"
        return {"pga_g": pga_g, "outcome": "diverged", "time_s": float(t), "max_qp": None}
    if run.criterion_exceeded:
        ex = run.exceedance or {}
        return {
            "pga_g": pga_g,
            "outcome": "exceed",
            "mode": ex.get("mode", ""),
            "time_s": ex.get("time_s"),
            "max_qp": run.max_qp,
        }
    return {"pga_g": pga_g, "outcome": "safe", "max_qp": run.max_qp}


def one_case(task: Any, ladder: tuple[float, ...]) -> dict[str, Any]:
    case = task.prepare(0)
    diverged_at: list[float] = []

    def evaluate(pga_g: float) -> tuple[bool, float, Any]:
        v = verdict(case, pga_g, True)
        if v["outcome"] == "diverged":
            diverged_at.append(pga_g)
            return True, math.inf, None
        return v["outcome"] == "exceed", float(v["max_qp"]), None

    t0 = time.perf_counter()
    out = find_limit(evaluate, task.settings)
    return {
        "case": task.label,
        "limit_pga_g": out.limit_pga_g,
        "status": out.status,
        "bracket_g": list(out.bracket_g),
        "search_diverged_at_g": diverged_at,
        "stop_on_exceed": [verdict(case, a, True) for a in ladder],
        "to_the_end": [verdict(case, a, False) for a in ladder],
        "wall_s": time.perf_counter() - t0,
    }


def main(argv: list[str]) -> int:
    path = Path(argv[0])
    ladder: tuple[float, ...] = LADDER_G
    out_json = None
    if "--ladder" in argv:
        ladder = tuple(float(x) for x in argv[argv.index("--ladder") + 1].split(","))
    if "--json" in argv:
        out_json = Path(argv[argv.index("--json") + 1])
    study = load_study(path)
    tasks = build_tasks(study, load_records(study))
    rows = []
    for idx in sorted(tasks):
        row = one_case(tasks[idx], ladder)
        rows.append(row)

        def short(v: dict[str, Any]) -> str:
            if v["outcome"] == "diverged":
                return f"{v['pga_g']:g}:DIV@{v['time_s']:.2f}s"
            if v["outcome"] == "exceed":
                return f"{v['pga_g']:g}:{v['mode']}"
            return f"{v['pga_g']:g}:safe"

        print(
            f"{row['case']}: limit {row['limit_pga_g']:.4g} g ({row['status']}), search runs "
            f"diverged at {row['search_diverged_at_g']}; stop-on-exceed "
            f"{' '.join(short(v) for v in row['stop_on_exceed'])}; to the end "
            f"{' '.join(short(v) for v in row['to_the_end'])} [{row['wall_s']:.0f} s]",
            flush=True,
        )
    if out_json is not None:
        out_json.write_text(json.dumps({"study": str(path), "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
