"""Where do derailments happen in a record? For every case of a results file whose limit is
bracketed by an unsafe run, the record time of that run's first exceedance
(``limit_mode_time_s``: the bracket's upper end) against the record's Husid curve (the running
fraction of its Arias intensity) and against the bridge's decay time 1/(ζω₁) = T1/(2πζ).

The evidence a stop rule for safe runs needs (a rule that ends a safe run's coupled part once
the remaining shaking cannot matter must not cut off the late exceedances): per case the Husid
fraction at the first exceedance, the seconds after the record's 95 % and 99 % Husid times, and
those seconds in bridge decay times; per speed and period its quantiles. Writes
``exceedance-times.csv`` and ``exceedance-times.json``.

Usage: python -m research.window.exceedance_time RESULTS.h5 OUT_DIR
"""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from railquake_cli.records import open_source
from railquake_cli.results import CASE_DONE, read_results

QUANTILES = (0.5, 0.9, 0.99, 1.0)


def husid(accel_g: np.ndarray, dt_s: float) -> np.ndarray:
    """The Husid curve at every sample: ∫₀ᵗ a² dt / ∫₀ᵀ a² dt (trapezoidal)."""
    a2 = np.asarray(accel_g, dtype=np.float64) ** 2
    cum = np.concatenate([[0.0], np.cumsum(0.5 * dt_s * (a2[1:] + a2[:-1]))])
    return cum / cum[-1]


def husid_time(h: np.ndarray, dt_s: float, fraction: float) -> float:
    """The first time the Husid curve reaches ``fraction`` [s]."""
    return float(np.searchsorted(h, fraction) * dt_s)


def reduce(path: Path) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    res = read_results(path)
    if res.limit_mode_time_s is None:
        raise SystemExit(f"{path}: stores no limit_mode_time_s")
    damping = 0.05
    sources: dict[str, Any] = {}
    rows: list[dict[str, Any]] = []
    for i, meta in enumerate(res.records):
        src = sources.setdefault(meta.source, open_source(meta.source))
        rec = src.load(meta.id)
        h = husid(rec.accel_g, rec.dt_s)
        t95, t99 = husid_time(h, rec.dt_s, 0.95), husid_time(h, rec.dt_s, 0.99)
        for j, speed in enumerate(res.speeds_kmh):
            for k, period in enumerate(res.periods_s):
                t = float(res.limit_mode_time_s[i, j, k])
                if res.state[i, j, k] != CASE_DONE or not math.isfinite(t):
                    continue
                decay = float(period) / (2.0 * math.pi * damping)
                n = min(int(round(t / rec.dt_s)), h.size - 1)
                rows.append(
                    {
                        "record": meta.id,
                        "speed_kmh": float(speed),
                        "period_s": float(period),
                        "limit_pga_g": float(res.limit_pga_g[i, j, k]),
                        "first_exceedance_s": t,
                        "record_s": (rec.accel_g.size - 1) * rec.dt_s,
                        "husid_fraction": float(h[max(n, 0)]),
                        "after_husid95_s": t - t95,
                        "after_husid99_s": t - t99,
                        "after_husid99_decay_times": (t - t99) / decay,
                    }
                )
    summary: dict[str, Any] = {"file": path.name, "cases": len(rows), "by_speed_period": []}
    keys = sorted({(r["speed_kmh"], r["period_s"]) for r in rows})
    for v, tp in keys + [(None, None)]:
        sel = [r for r in rows if v is None or (r["speed_kmh"] == v and r["period_s"] == tp)]
        f = np.array([r["husid_fraction"] for r in sel])
        late = np.array([r["after_husid99_decay_times"] for r in sel])
        summary["by_speed_period"].append(
            {
                "speed_kmh": v,
                "period_s": tp,
                "cases": len(sel),
                "husid_fraction_quantiles": {str(q): float(np.quantile(f, q)) for q in QUANTILES},
                "after_husid99_decay_times_max": float(np.max(late)),
                "after_husid99_share": float(np.mean(late > 0)),
            }
        )
    return rows, summary


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__)
        return 2
    path, out = Path(argv[0]), Path(argv[1])
    rows, summary = reduce(path)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "exceedance-times.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (out / "exceedance-times.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary["by_speed_period"][-1]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
