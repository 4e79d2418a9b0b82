"""The spatially varying input's effect (docs/spatial.md): each variant of configs/spatial-*.yaml
against the uniform input, case by case.

Reads the exports docs/spatial/<name>/cases.csv (and, for the rankings, out/spatial/<name>.h5
through `rq rank --json` when they are here; otherwise the rankings already in
comparison.json are kept). Writes docs/spatial/comparison.json and docs/spatial/limit-ratio.png.
With the first study's exports under docs/spatial/reference-window/ (the criterion window at
the reference support) it also gives each input's window effect: the limits with the window
that follows the train against those.

Per case: the limit ratio limit(variant) / limit(uniform) of the cases with a limit state under
both; per variant, period and speed the median with a 90 % bootstrap interval that resamples
whole recordings (the FEMA set's two components of one recording share its RSN: 22 clusters),
the share of cases whose limit falls (where uniform input was not conservative), and the limit
modes crossed. Run: .venv/bin/python -m research.spatial.compare
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from research.vertical.compare import cluster_median_ci, rankings, read_cases

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs" / "spatial"
OUT = ROOT / "out" / "spatial"
VARIANTS = ("v1000", "v500", "v250", "v500-hv", "v500-against")
LABELS = {
    "v1000": "with the train, 1000 m/s",
    "v500": "with the train, 500 m/s",
    "v250": "with the train, 250 m/s",
    "v500-hv": "with the train, 500 m/s, incoherent (H–V 1986)",
    "v500-against": "against the train, 500 m/s",
}
SEED = 2026


def recording(record_id: str) -> str:
    """The FEMA set's recording of a component (``RSN953_a`` → ``RSN953``)."""
    return record_id.rsplit("_", 1)[0]


def compare(
    variant: str,
    rng: np.random.Generator,
    base_dir: Path | None = None,
    var_dir: Path | None = None,
) -> dict[str, Any]:
    """The variant's cases against the uniform input's (or ``var_dir``'s against
    ``base_dir``'s)."""
    base = read_cases(base_dir if base_dir is not None else DOCS / "uniform")
    var = read_cases(var_dir if var_dir is not None else DOCS / variant)
    rows: list[dict[str, Any]] = []
    for key in sorted(set(base) & set(var)):
        a, b = base[key], var[key]
        both = a["state"] == "done" and b["state"] == "done"
        rows.append(
            {
                "record": key[0],
                "speed_kmh": key[1],
                "period_s": key[2],
                "state_uniform": a["state"],
                "state_variant": b["state"],
                "limit_uniform_g": float(a["limit_pga_g"]),
                "limit_variant_g": float(b["limit_pga_g"]),
                "ratio": float(b["limit_pga_g"]) / float(a["limit_pga_g"]) if both else None,
                "mode_uniform": a["limit_mode"],
                "mode_variant": b["limit_mode"],
            }
        )
    groups: dict[str, list[dict[str, Any]]] = {"all": rows}
    for t in sorted({r["period_s"] for r in rows}):
        for v in sorted({r["speed_kmh"] for r in rows}):
            groups[f"T1 {t:g} s, {v:g} km/h"] = [
                r for r in rows if r["period_s"] == t and r["speed_kmh"] == v
            ]
    summary: dict[str, dict[str, Any]] = {}
    for name, rs in groups.items():
        paired = [r for r in rs if r["ratio"] is not None]
        vals = np.array([r["ratio"] for r in paired], dtype=float)
        med, lo, hi = cluster_median_ci(vals, [recording(str(r["record"])) for r in paired], rng)
        summary[name] = {
            "cases": len(rs),
            "paired": len(paired),
            "median_ratio": med,
            "median_ratio_ci90": [lo, hi],
            "min_ratio": float(vals.min()) if vals.size else None,
            "max_ratio": float(vals.max()) if vals.size else None,
            "share_lower": float(np.mean(vals < 1.0 - 1e-12)) if vals.size else None,
            "share_equal": float(np.mean(np.abs(vals - 1.0) <= 1e-12)) if vals.size else None,
            "mode_changes": {
                f"{a} -> {b}": n
                for (a, b), n in sorted(
                    Counter((str(r["mode_uniform"]), str(r["mode_variant"])) for r in rs).items()
                )
                if a != b
            },
        }
    return {"summary": summary, "cases": rows}


def main() -> None:
    rng = np.random.default_rng(SEED)
    out: dict[str, Any] = {
        "what": "limit(variant) / limit(uniform), per case; medians with a 90 % cluster-bootstrap "
        "interval over recordings",
        "bootstrap": {"resamples": 4000, "seed": SEED, "clusters": "recording (RSN)"},
        "variants": {},
        "rankings": {},
    }
    old = {}
    if (DOCS / "comparison.json").exists():
        old = json.loads((DOCS / "comparison.json").read_text()).get("rankings", {})
    for variant in VARIANTS:
        if not (DOCS / variant / "cases.csv").exists():
            continue
        out["variants"][variant] = compare(variant, rng)
        ranks = rankings(variant, OUT, "uniform") if (OUT / f"{variant}.h5").exists() else None
        out["rankings"][variant] = ranks if ranks is not None else old.get(variant, {})
        s = out["variants"][variant]["summary"]["all"]
        print(
            f"{variant:>8}: {s['paired']} paired, median {s['median_ratio']:.3f} "
            f"[{s['median_ratio_ci90'][0]:.3f}, {s['median_ratio_ci90'][1]:.3f}], lower "
            f"{s['share_lower']:.2f}",
            file=sys.stderr,
        )
    # the window's effect: the window that follows the train against the reference support's
    out["window_effect"] = {
        "what": "limit(window met by the train) / limit(the record's window at the reference "
        "support), per case, same input",
    }
    for variant in VARIANTS:
        a, b = DOCS / "reference-window" / variant, DOCS / variant
        if (a / "cases.csv").exists() and (b / "cases.csv").exists():
            res = compare(variant, rng, base_dir=a, var_dir=b)
            out["window_effect"][variant] = res["summary"]
            s = res["summary"]["all"]
            print(
                f"{variant:>8} window: median {s['median_ratio']:.3f} "
                f"[{s['median_ratio_ci90'][0]:.3f}, {s['median_ratio_ci90'][1]:.3f}]",
                file=sys.stderr,
            )
    # the window check: against the train at 500 m/s over the whole record (no window)
    whole = DOCS / "whole-record"
    if (whole / "uniform" / "cases.csv").exists() and (whole / "against" / "cases.csv").exists():
        res = compare("against", rng, base_dir=whole / "uniform", var_dir=whole / "against")
        out["whole_record_check"] = {
            "what": "limit(against the train, 500 m/s) / limit(uniform), the criterion over the "
            "whole record (configs/spatial-whole-*.yaml)",
            **res,
        }
    (DOCS / "comparison.json").write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    figure(out)


def figure(out: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    variants = list(out["variants"])
    if not variants:
        return
    fig, ax = plt.subplots(figsize=(10, 4.2), constrained_layout=True)
    periods = sorted({float(r["period_s"]) for r in out["variants"][variants[0]]["cases"]})
    for j, variant in enumerate(variants):
        rows = out["variants"][variant]["cases"]
        for i, t in enumerate(periods):
            vals = [
                float(r["ratio"]) for r in rows if r["ratio"] is not None and r["period_s"] == t
            ]
            x = i + (j - (len(variants) - 1) / 2) * 0.18
            ax.scatter(
                x + np.linspace(-0.05, 0.05, len(vals)),
                vals,
                s=8,
                alpha=0.6,
                color=f"C{j}",
                label=LABELS.get(variant, variant) if i == 0 else None,
            )
            if vals:
                ax.hlines(np.median(vals), x - 0.07, x + 0.07, color="k", lw=2)
    ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
    ax.set_xticks(range(len(periods)), [f"T1 = {t:g} s" for t in periods])
    ax.set_yscale("log")
    ax.set_ylabel("limit / limit with uniform input (log scale)")
    ax.set_title("Spatially varying input: per-case limit ratios, 250 and 350 km/h (bars: medians)")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_yticks([0.5, 0.7, 1.0, 1.5, 2.0, 3.0], ["0.5", "0.7", "1", "1.5", "2", "3"])
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    fig.savefig(DOCS / "limit-ratio.png", dpi=130)


if __name__ == "__main__":
    main()
