"""The train's threshold spectra per preset (docs/reproduction.md, "Which vehicle reading moves
the ranking"): ``rq threshold`` on the committed harmonic study's sines (T1 = 0.1 s, 150, 250,
350 km/h, the reference method) for each train preset, beside the reference preset's committed
study (docs/reproduction/sensitivity/harmonic/cases.csv).

    rq threshold --train crh2-liu2021-per-bogie --speeds 150,250,350 --period 0.1 \\
        --freqs 0.2,0.3,0.5,0.7,1,1.4,2,2.8 -o out/thr/crh2-liu2021-per-bogie.h5 --json \\
        > out/thr/crh2-liu2021-per-bogie.json          # and crh2-liu2021-sourced, crh380a-sditt
    python -m research.vehicle.thresholds docs/reproduction out/thr/*.json
    python -m research.vehicle.thresholds docs/reproduction --add out/thr/NEW.json

(``--add``: the committed presets' rows from vehicle-thresholds.json, and NEW's beside them.)

writes docs/reproduction/vehicle-thresholds.json (every preset's limits and measures at the
limit per speed and frequency, and each measure's COV over 0.3–2 Hz per speed) and the figure
docs/reproduction/figures/vehicle-thresholds.png (PA and PV at the limit against the frequency,
a panel per speed, a line per preset).
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

BAND_HZ = (0.3, 2.0)
REFERENCE = "crh2-liu2021"
MEASURES = ("PA", "PV", "PD", "HI", "SaT1", "PSD", "VSI")
FIG_MEASURES = ("PA", "PV")


def reference_rows(cases_csv: Path, period_s: float = 0.1) -> list[dict[str, Any]]:
    """The reference preset's rows from the committed harmonic study, in rq threshold's shape."""
    from railquake_cli.measures.definition import STORED_MEASURES, STORED_UNITS
    from railquake_cli.results.export import measure_column

    rows = []
    with open(cases_csv, newline="") as fh:
        for r in csv.DictReader(fh):
            if abs(float(r["period_s"]) - period_s) > 1e-9:
                continue
            rec = r["record"]  # SINE_00p7Hz
            f = float(rec[5:-2].replace("p", "."))
            ms = {}
            for m in STORED_MEASURES:
                col = measure_column(m, STORED_UNITS[m])
                if col in r:
                    ms[m] = float(r[col]) if r[col] else None
            rows.append(
                {
                    "speed_kmh": float(r["speed_kmh"]),
                    "freq_hz": f,
                    "state": r["state"],
                    "limit_pga_g": float(r["limit_pga_g"]) if r["limit_pga_g"] else None,
                    "measures": ms,
                }
            )
    return rows


def band_cov(rows: list[dict[str, Any]], speed: float, band=BAND_HZ) -> dict[str, float | None]:
    """Each measure's COV over the done sines in the band at one speed (None: fewer than 3),
    by ``rq threshold``'s own rule (:func:`railquake_cli.reduce.threshold.threshold_spectra`)."""
    from railquake_cli.reduce.threshold import threshold_spectra
    from railquake_cli.results.schema import STATE_NAMES

    code = {name: k for k, name in STATE_NAMES.items()}
    sel = sorted((r for r in rows if r["speed_kmh"] == speed), key=lambda r: r["freq_hz"])
    values = [[[np.nan if r["measures"].get(m) is None else r["measures"][m] for m in MEASURES]
               for r in sel]]  # fmt: skip
    sp = threshold_spectra(
        np.array([speed]),
        np.array([r["freq_hz"] for r in sel]),
        MEASURES,
        {},
        np.array([[code[r["state"]] for r in sel]]),
        np.array([[np.nan if r["limit_pga_g"] is None else r["limit_pga_g"] for r in sel]]),
        np.array(values, dtype=float),
        band,
    )
    return {
        m: None if np.isnan(c) else round(float(c), 3)
        for m, c in zip(MEASURES, sp.band_cov[0], strict=True)
    }


def collect(docs: Path, jsons: list[Path]) -> dict[str, Any]:
    """Every preset's rows (the reference from the committed study, the others from their
    ``rq threshold --json`` documents) restricted to the frequencies all have."""
    presets: dict[str, list[dict[str, Any]]] = {
        REFERENCE: reference_rows(docs / "sensitivity" / "harmonic" / "cases.csv")
    }
    for p in jsons:
        doc = json.loads(p.read_text())
        presets[doc["train"]] = doc["rows"]
    freqs = sorted(set.intersection(*[{r["freq_hz"] for r in rows} for rows in presets.values()]))
    speeds = sorted({r["speed_kmh"] for r in presets[REFERENCE]})
    out: dict[str, Any] = {"period_s": 0.1, "band_hz": list(BAND_HZ), "freqs_hz": freqs,
                           "speeds_kmh": speeds, "presets": []}  # fmt: skip
    for name, rows in presets.items():
        rows = [r for r in rows if r["freq_hz"] in freqs and r["speed_kmh"] in speeds]
        out["presets"].append(
            {
                "preset": name,
                "rows": [
                    {
                        "speed_kmh": r["speed_kmh"],
                        "freq_hz": r["freq_hz"],
                        "state": r["state"],
                        "limit_pga_g": r["limit_pga_g"],
                        "measures": {m: r["measures"].get(m) for m in MEASURES},
                    }
                    for r in sorted(rows, key=lambda r: (r["speed_kmh"], r["freq_hz"]))
                ],
                "band_cov": {f"{v:g}": band_cov(rows, v) for v in speeds},
            }
        )
    return out


def figure(doc: dict[str, Any]) -> Any:
    """PA and PV at the limit against the frequency: a row per measure, a column per speed, a
    line per preset (done cases; a censored sine, safe at 1 g, is an open marker at its bound)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    speeds = doc["speeds_kmh"]
    fig, axes = plt.subplots(len(FIG_MEASURES), len(speeds), figsize=(4.2 * len(speeds), 6.4),
                             squeeze=False, constrained_layout=True)  # fmt: skip
    units = {"PA": "g", "PV": "m/s"}
    for col, v in enumerate(speeds):
        for row, m in enumerate(FIG_MEASURES):
            ax = axes[row][col]
            for p in doc["presets"]:
                rs = [r for r in p["rows"] if r["speed_kmh"] == v and r["measures"].get(m)]
                done = [(r["freq_hz"], r["measures"][m]) for r in rs if r["state"] == "done"]
                cens = [(r["freq_hz"], r["measures"][m]) for r in rs if r["state"] == "censored"]
                (line,) = (
                    ax.plot(*zip(*done, strict=True), marker="o", ms=3, label=p["preset"])
                    if done
                    else (None,)
                )
                if cens and line is not None:
                    ax.plot(
                        *zip(*cens, strict=True),
                        ls="none",
                        marker="o",
                        mfc="none",
                        color=line.get_color(),
                    )
            ax.axvspan(*doc["band_hz"], color="0.92", zorder=0)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ticks = [0.2, 0.3, 0.5, 1, 2]
            ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
            ax.set_xticks([], minor=True)
            ax.grid(True, which="both", alpha=0.3)
            if row == 0:
                ax.set_title(f"{v:g} km/h", fontsize=10)
            if row == len(FIG_MEASURES) - 1:
                ax.set_xlabel("frequency of the sine [Hz]")
            if col == 0:
                ax.set_ylabel(f"{m} at the limit [{units[m]}]")
    axes[0][-1].legend(fontsize=7, loc="best")
    fig.suptitle(
        "The train's threshold per preset: steady sines, T1 = 0.1 s bridge, 8 cars, reference method\n"
        "(research/vehicle/thresholds.py; open marker: safe at 1 g; shaded: the 0.3–2 Hz band)",
        fontsize=10,
    )
    return fig


def markdown(doc: dict[str, Any]) -> str:
    """Per preset and speed: the limit range over the band and PA's, PV's, PD's and HI's COV."""
    lines = [
        "| preset | speed | sines done in 0.3–2 Hz | limit [g] over the band | COV over the band: PA, PV, PD, HI, SaT1 |",
        "|---|---|---|---|---|",
    ]
    lo, hi = doc["band_hz"]
    for p in doc["presets"]:
        for v in doc["speeds_kmh"]:
            rs = [
                r
                for r in p["rows"]
                if r["speed_kmh"] == v and lo - 1e-9 <= r["freq_hz"] <= hi + 1e-9
            ]
            done = [r for r in rs if r["state"] == "done"]
            lims = [r["limit_pga_g"] for r in done]
            c = p["band_cov"][f"{v:g}"]
            cov = ", ".join(
                "–" if c[m] is None else f"{c[m]:.2f}" for m in ("PA", "PV", "PD", "HI", "SaT1")
            )
            rng = f"{min(lims):.3f}–{max(lims):.3f}" if lims else "–"
            lines.append(
                f"| {p['preset']} | {v:g} km/h | {len(done)} of {len(rs)} | {rng} | {cov} |"
            )
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print(__doc__)
        return 2
    docs = Path(argv[0])
    paths = [Path(a) for a in argv[1:] if a != "--add"]
    if "--add" in argv[1:]:
        import tempfile

        committed = json.loads((docs / "vehicle-thresholds.json").read_text())
        tmp = Path(tempfile.mkdtemp())
        kept = []
        for p in committed["presets"]:
            if p["preset"] != REFERENCE:
                kept.append(tmp / f"{p['preset']}.json")
                kept[-1].write_text(json.dumps({"train": p["preset"], "rows": p["rows"]}))
        paths = kept + paths
    doc = collect(docs, paths)
    (docs / "vehicle-thresholds.json").write_text(json.dumps(doc, indent=1) + "\n")
    fig = figure(doc)
    fig.savefig(docs / "figures" / "vehicle-thresholds.png", dpi=110)
    print(markdown(doc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
