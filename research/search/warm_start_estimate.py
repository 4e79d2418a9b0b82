"""What a bracket warm-started from a neighbouring case's limit would save on the reference grid.

The bisection of ``find_limit`` (bound, then ``steps`` halvings of [0, pga_max]) visits the
dyadic grid of width pga_max/2**steps. A warm start would take the neighbour's limit, test both
ends of the dyadic interval of width pga_max/2**k that holds it, climb to the parent interval
while an end contradicts (a safe upper end, an unsafe lower end), and halve inside: with a
response monotone in amplitude it ends in the very bracket the full bisection finds. This script
replays both searches on the committed grid's outcomes (docs/reproduction/cases/T*/cases.csv;
each case's oracle: safe iff amplitude <= its limit, censored cases safe at the bound) and weighs
the runs by the cost model's split (a safe run the whole coupled segment, an unsafe one a fitted
share of it), for neighbours along speed (same record and period, the next lower speed) and
along period, along a measure (the limit predicted from the case's own measure per unit amplitude and the
median threshold of that measure over the first three records of its speed and period, searched
in full: the paper's premise that the limit is nearly constant in a good measure), and for a
perfect prediction (the case's own limit: the most any warm start on this grid can save).

    python -m research.search.warm_start_estimate [OUT.json]
"""

from __future__ import annotations

import csv
import glob
import json
import math
import sys
from collections import defaultdict
from fractions import Fraction
from typing import Any

STEPS = 8
TOP = Fraction(1)  # pga_max_g = 1.0 in units of the bound
PREDICTORS = ("PA_g", "PV_m/s", "VSI_m", "HI_m", "SaT1_g")
PILOTS = 3


def _full(limit: Fraction) -> list[bool]:
    """Outcomes (safe?) of the full bisection's runs: the bound, then the halvings."""
    runs = [TOP <= limit]
    if runs[0]:
        return runs
    lo, hi = Fraction(0), TOP
    for _ in range(STEPS):
        m = (lo + hi) / 2
        runs.append(m <= limit)
        lo, hi = (m, hi) if runs[-1] else (lo, m)
    return runs


def _warm(limit: Fraction, prior: Fraction, k: int) -> tuple[list[bool], Fraction]:
    """Outcomes of the warm-started search and the bracket's lower end it ends on."""
    tested: dict[Fraction, bool] = {}

    def safe(x: Fraction) -> bool:
        if x == 0:
            return True  # no earthquake: not run (check_zero off, as in the grid)
        if x not in tested:
            tested[x] = x <= limit
        return tested[x]

    level = k
    w = Fraction(1, 2**k)
    a = min(Fraction(math.floor(prior / w)) * w, TOP - w)
    while True:
        w = Fraction(1, 2**level)
        if safe(a) and not safe(a + w):
            break
        if level == 0:
            return list(tested.values()), TOP  # safe at the bound: censored
        level -= 1
        a = Fraction(math.floor(a / (2 * w))) * (2 * w)
    lo, hi = a, a + Fraction(1, 2**level)
    while hi - lo > Fraction(1, 2**STEPS):
        m = (lo + hi) / 2
        lo, hi = (m, hi) if safe(m) else (lo, m)
    return list(tested.values()), lo


def estimate(unsafe_share: float = 0.258) -> dict[str, Any]:
    rows: list[dict[str, str]] = []
    for f in sorted(glob.glob("docs/reproduction/cases/T*/cases.csv")):
        with open(f, newline="") as fh:
            rows += list(csv.DictReader(fh))

    def limit_of(r: dict[str, str]) -> Fraction | None:
        if r["state"] == "censored":
            return TOP
        if r["state"] == "done":
            return Fraction(r["limit_pga_g"])
        return None  # unsafe at zero, failed: no neighbour, searched in full

    def cost(outcomes: list[bool]) -> float:
        return sum(1.0 if s else unsafe_share for s in outcomes)

    out: dict[str, Any] = {"cases": len(rows), "unsafe_run_share": unsafe_share, "by_neighbour": {}}
    full_runs = full_cost = 0.0
    for r in rows:
        lim = limit_of(r)
        if lim is not None:
            o = _full(lim)
            full_runs += len(o)
            full_cost += cost(o)
    out["full"] = {"runs": full_runs, "cost": full_cost}
    chains: dict[str, dict[tuple[str, ...], list[dict[str, str]]]] = {
        "speed": defaultdict(list),
        "period": defaultdict(list),
    }
    for r in rows:
        chains["speed"][(r["record"], r["period_s"])].append(r)
        chains["period"][(r["record"], r["speed_kmh"])].append(r)
    order = {"speed": "speed_kmh", "period": "period_s"}
    by_sp: dict[tuple[str, str], list[dict[str, str]]] = defaultdict(list)
    for r in rows:
        by_sp[(r["speed_kmh"], r["period_s"])].append(r)
    for measure in PREDICTORS:
        per_k = {}
        for k in (3, 4, 5):
            runs = c = 0.0
            same = n = 0
            for group in by_sp.values():
                pilots = [float(r[measure]) for r in group[:PILOTS] if r["state"] == "done"]
                for i, r in enumerate(group):
                    lim = limit_of(r)
                    if lim is None:
                        continue
                    usable = i >= PILOTS and pilots and r["state"] == "done" and lim > 0
                    if (
                        not usable
                    ):  # a pilot, a censored case (no unit measure stored), a zero limit
                        o = _full(lim)
                    else:
                        # peak measures are linear in amplitude
                        unit = float(r[measure]) / float(lim)
                        guess = sorted(pilots)[len(pilots) // 2] / unit
                        guessed = Fraction(min(max(guess, 0.0), 0.999)).limit_denominator(10**6)
                        o, lo = _warm(lim, guessed, k)
                        n += 1
                        same += lo == lim
                    runs, c = runs + len(o), c + cost(o)
            per_k[str(k)] = {
                "runs": runs,
                "runs_ratio": runs / full_runs,
                "cost_ratio_full_over_warm": full_cost / c,
                "warm_cases": n,
                "same_bracket": same,
            }
        out["by_neighbour"][f"measure {measure}"] = per_k
    for along, groups in [*chains.items(), ("perfect", None)]:
        per_k = {}
        for k in (2, 3, 4, 5, 6):
            runs = c = 0.0
            same = n = 0
            if groups is None:
                for r in rows:
                    lim = limit_of(r)
                    if lim is None:
                        continue
                    o, lo = _warm(lim, lim, k)
                    runs, c, n = runs + len(o), c + cost(o), n + 1
                    same += lo == lim or lim == TOP
            else:
                for chain in groups.values():
                    chain.sort(key=lambda r: float(r[order[along]]))
                    prior: Fraction | None = None
                    for r in chain:
                        lim = limit_of(r)
                        if lim is None:
                            prior = None
                            continue
                        if prior is None:
                            o = _full(lim)
                        else:
                            o, lo = _warm(lim, prior, k)
                            n += 1
                            same += lo == lim or lim == TOP
                        runs, c = runs + len(o), c + cost(o)
                        prior = lim
            per_k[str(k)] = {
                "runs": runs,
                "runs_ratio": runs / full_runs,
                "cost_ratio_full_over_warm": full_cost / c,
                "warm_cases": n,
                "same_bracket": same,
            }
        out["by_neighbour"][along] = per_k
    return out


def main(argv: list[str]) -> int:
    res: dict[str, Any] = {
        "note": (__doc__ or "").strip().splitlines()[0],
        "unsafe_share_0.258": estimate(0.258),
        "unsafe_share_0.371": estimate(0.371),
    }
    text = json.dumps(res, indent=1)
    if len(argv) > 1:
        with open(argv[1], "w") as fh:
            fh.write(text + "\n")
    for key in ("unsafe_share_0.258", "unsafe_share_0.371"):
        for along, per_k in res[key]["by_neighbour"].items():
            best = max(per_k.items(), key=lambda kv: kv[1]["cost_ratio_full_over_warm"])
            print(
                f"{key} {along}: best k={best[0]} cost ratio {best[1]['cost_ratio_full_over_warm']:.3f}, "
                f"runs {best[1]['runs_ratio']:.3f}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
