"""The train's derailment threshold under harmonic ground motion, frequency by frequency: a
mechanism check of the reproduction (docs/reproduction.md, "Why the measures rank as they do").

Each record is a steady sine of one frequency (the ground *displacement*
d(t) = w(t)·sin 2πft with cosine ramps w over the first and last ``RAMP_S`` seconds (two cycles at least), ``STEADY_S``
(two cycles at least) in between, so the
ground velocity and displacement start and end at rest; the acceleration is its exact second
derivative), written as a real PEER AT2 file. The reference method (8-car CRH2, bisection of
8 halvings on [0, 1 g] to Q/P = 0.8, the whole record) is run on them through `rq run` like any
study, and each limit state's 15 measures are read back from `rq export --csv`. For a narrow-band
motion the bridge is only a filter, so a measure's value at the limit, as a function of the
frequency, is the train's *threshold spectrum* in that measure: a measure whose threshold is flat
over the frequencies an earthquake's track record carries predicts derailment whatever the
record's frequency content; one whose threshold varies by a factor k over that band scatters by
about as much between records.

    python -m research.harmonic.threshold records out/harmonic/records   # AT2 files + studies
    rq run out/harmonic/records/harmonic.yaml -o out/harmonic/harmonic.h5 -j 2
    rq export out/harmonic/harmonic.h5 --csv out/harmonic/export
    rq run out/harmonic/records/harmonic-speeds.yaml -o out/harmonic/speeds.h5 -j 2
    rq export out/harmonic/speeds.h5 --csv out/harmonic/export-speeds
    python -m research.harmonic.threshold reduce out/harmonic/export out/harmonic/export-speeds

(``harmonic.yaml``: 150, 250, 350 km/h, committed as docs/reproduction/sensitivity/harmonic/;
``harmonic-speeds.yaml``: 100, 200, 300 km/h, committed as .../harmonic-speeds/; the same
records, bridges and method.)

The resonant variant: for each period of the reference grid a sine at the bridge's own frequency
1/T1 on that bridge at the grid's seven speeds, beside the grid's median limits:

    python -m research.harmonic.threshold resonant out/harmonic/resonant   # records + 10 studies
    rq run out/harmonic/resonant/resonant-T0.5.yaml -o out/harmonic/resonant-T0.5.h5   # each
    rq export out/harmonic/resonant-T0.5.h5 --csv out/harmonic/resonant-T0.5           # each
    python -m research.harmonic.threshold compare docs/reproduction/limits.csv OUT.json \
        out/harmonic/resonant-T*/

Hand check built in (``quasi_static_pa_g``): at frequencies well below the car's suspension
modes the train moves with the track, the lateral inertia force of a car (mass M, acceleration
a) is shared by its four wheelsets and carried by the flanging wheel, whose vertical load is the
static one plus the roll load transfer; Q/P = 0.8 then fixes a, an order-of-magnitude reference
for the lowest frequencies' PA threshold.

The records' definition lives in the library (railquake_cli.records.synthetic; this script only
names its files and studies), and ``rq threshold`` runs such a study in one command, per speed
and frequency, with the band COV and a figure per speed:

    rq threshold --speeds 150,250,350 --period 0.1 \
        --freqs 0.1,0.2,0.3,0.5,0.7,1,1.4,2,2.8,4,5.6,8 -o out/harmonic/T0.1.h5 -j 2
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from railquake_cli.measures import MEASURE_NAMES, MEASURE_UNITS
from railquake_cli.records.synthetic import (  # the records' definition, shared with rq threshold
    DT_S,
    SyntheticInput,
    synthetic_at2_text,
    tapered_sine_accel_g,
)
from railquake_cli.records.synthetic import RAMP_S as RAMP_S
from railquake_cli.records.synthetic import STEADY_S as STEADY_S
from railquake_cli.records.synthetic import ramp_steady_s as ramp_steady_s
from railquake_cli.results.export import measure_column

FREQUENCIES_HZ = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0, 5.6, 8.0)
SPEEDS_KMH = (150, 250, 350)
MORE_SPEEDS_KMH = (100, 200, 300)  # the second study (harmonic-speeds.yaml), the same records
PERIODS_S = (0.1, 0.9, 1.5)
MEASURES = tuple(MEASURE_NAMES)  # the project's 15, in its order
UNITS = dict(MEASURE_UNITS)
COLUMNS = {m: measure_column(m, MEASURE_UNITS[m]) for m in MEASURE_NAMES}  # rq export's names


def harmonic_accel_g(freq_hz: float, dt_s: float = DT_S) -> np.ndarray:
    """The acceleration [g] (peak 1) of d(t) = w(t)·sin(2πft), w a raised-cosine ramp up over
    the ramp time, 1 for the steady time, down over the ramp time (:func:`ramp_steady_s`): the
    exact second derivative of d (the library's
    :func:`railquake_cli.records.synthetic.tapered_sine_accel_g`, which ``rq threshold`` runs)."""
    return tapered_sine_accel_g(freq_hz, dt_s)


def write_at2(path: Path, accel_g: np.ndarray, dt_s: float, title: str) -> None:
    """A PEER NGA-format AT2 file (4 header lines, 5 values per line, 8 significant digits)."""
    path.write_text(
        synthetic_at2_text(
            accel_g,
            dt_s,
            f"{title}, synthetic harmonic motion (research/harmonic/threshold.py), H1",
        )
    )


def record_id(freq_hz: float) -> str:
    """``SINE_00p5Hz``: the record's ID (the library's, as ``rq threshold`` names it)."""
    return SyntheticInput("sine", freq_hz).record_id


def _study_text(
    name: str, comment: str, records: str, speeds: Sequence[float], periods: Sequence[float]
) -> str:
    """A study file with the reference method (configs/reference.yaml: 8-car CRH2, Q/P 0.8,
    bisection of 8 halvings on [0, 1 g], censored at the bound, no zero run)."""
    return (
        f"# {comment} (research/harmonic/threshold.py)\n"
        f"name: {name}\n"
        f"records:\n{records}"
        f"speeds_kmh: {list(speeds)}\n"
        f"periods_s: {list(periods)}\n"
        "train:\n  cars: 8\n"
        "criterion:\n  derailment_coefficient: 0.8\n"
        "search:\n  method: bisection\n  steps: 8\n  pga_max_g: 1.0\n"
        "  on_safe_at_bound: censor\n  check_zero: false\n"
    )


def write_records(folder: Path) -> Path:
    """The AT2 files and the two study files (folder/harmonic.yaml at :data:`SPEEDS_KMH`,
    folder/harmonic-speeds.yaml at :data:`MORE_SPEEDS_KMH`); returns the first study's path."""
    folder.mkdir(parents=True, exist_ok=True)
    for f in FREQUENCIES_HZ:
        write_at2(folder / f"{record_id(f)}.AT2", harmonic_accel_g(f), DT_S, f"sine {f:g} Hz")
    comment = "the reference method (configs/reference.yaml) on steady harmonic ground motions"
    for name, speeds in (("harmonic", SPEEDS_KMH), ("harmonic-speeds", MORE_SPEEDS_KMH)):
        (folder / f"{name}.yaml").write_text(
            _study_text(
                "harmonic-threshold" + name[len("harmonic") :],
                comment,
                "  - source: peer:.\n",
                speeds,
                PERIODS_S,
            )
        )
    return folder / "harmonic.yaml"


GRID_PERIODS_S = (0.1, 0.3, 0.5, 0.7, 0.9, 1.1, 1.3, 1.5, 1.7, 1.9)
GRID_SPEEDS_KMH = (100, 150, 200, 250, 300, 350, 400)


def write_resonant(folder: Path) -> list[Path]:
    """For each period of the reference grid, a record at the bridge's own frequency 1/T1 and a
    study of it on that bridge at the grid's seven speeds (folder/resonant-T<T1>.yaml): the
    limit states of a bridge driven at resonance, to set beside the grid's."""
    folder.mkdir(parents=True, exist_ok=True)
    studies = []
    for T1 in GRID_PERIODS_S:
        f = 1.0 / T1
        rid = f"RES_T{T1:.1f}".replace(".", "p")
        write_at2(folder / f"{rid}.AT2", harmonic_accel_g(f), DT_S, f"sine {f:.4g} Hz = 1/T1")
        study = folder / f"resonant-T{T1:.1f}.yaml"
        study.write_text(
            _study_text(
                f"resonant-T{T1:.1f}",
                "the reference method on a sine at the bridge's frequency",
                f"  - source: peer:.\n    ids: [{rid}]\n",
                GRID_SPEEDS_KMH,
                [T1],
            )
        )
        studies.append(study)
    return studies


def quasi_static_pa_g(qp: float = 0.8) -> dict[str, float]:
    """Q/P of the flanging wheel when the track accelerates the whole car laterally at a
    [g], quasi-statically: Q = M·a/4 (four wheelsets, the flanging wheel takes its wheelset's
    lateral force), P = M·g/8 + M·a·h/(4·2b) (static share plus the roll load transfer of the
    car's lateral inertia force acting at the centre of gravity height h over the contact
    spacing 2b). Solved for a at Q/P = qp, with the car's mass-weighted centre-of-gravity height
    from the train's parameters."""
    from railquake_cli.model.params import ContactParams, TrainParams

    tr = TrainParams()
    b = ContactParams().half_contact_distance_m
    # heights above the rail: wheelset at the rolling radius, bogie h3 above it, car body h2 + h1
    # above the bogie (params.py); mass-weighted over the car's 1 + 2 + 4 bodies
    z_w = tr.wheel_radius_m
    z_t = z_w + tr.h3_m
    z_c = z_t + tr.h2_m + tr.h1_m
    mass = tr.mc_kg + 2 * tr.mt_kg + 4 * tr.mw_kg
    h = (tr.mc_kg * z_c + 2 * tr.mt_kg * z_t + 4 * tr.mw_kg * z_w) / mass
    # Q/P = (a/4) / (1/8 + a·h/(8b)) = 2a / (1 + a·h/b)  →  a = qp / (2 − qp·h/b)
    a = qp / (2.0 - qp * h / b)
    return {"pa_g": round(a, 4), "b_m": b, "h_cg_m": round(h, 4)}


BAND_HZ = (0.3, 2.0)
"""Where the train derails below 1 g at every period and speed run, the car body's lower sway
mode (0.34–0.36 Hz, docs/model-vehicle.md) included."""
COMPARE_BAND_HZ = (0.5, 2.0)  # the band without the sway mode, beside it
PAIR = ("PA", "PV")  # the acceleration-type and the velocity-type peak compared cell by cell
DURATION_MEASURES = ("AI", "CAV")


def _freq(records: Any) -> Any:
    parts = records.str.extract(r"SINE_(\d+)p(\d)Hz").astype(float)
    return parts[0] + parts[1] / 10


def _band_spectra(g: Any, band_hz: tuple[float, float]) -> Any:
    """The library's threshold spectra (``rq threshold``'s band COV rule,
    :func:`railquake_cli.reduce.threshold.threshold_spectra`) of one (period, speed)'s done
    sines ``g`` (rows of cases.csv)."""
    from railquake_cli.reduce.threshold import threshold_spectra
    from railquake_cli.results.schema import CASE_DONE

    f = g["freq_hz"].to_numpy(dtype=float)
    return threshold_spectra(
        np.zeros(1),
        f,
        MEASURES,
        UNITS,
        np.full((1, f.size), CASE_DONE),
        g["limit_pga_g"].to_numpy(dtype=float)[None],
        g[[COLUMNS[m] for m in MEASURES]].to_numpy(dtype=float)[None],
        band_hz,
    )


def _band_cell(g: Any, band_hz: tuple[float, float]) -> dict[str, Any]:
    """One (period, speed)'s sines with a limit in ``band_hz``: each measure's COV over the
    frequencies (the library's rule, :func:`_band_spectra`), the order (duration measures left
    out), and the COV difference of :data:`PAIR` with its range when one frequency at a time is
    left out (None where a sine left out leaves too few for a band COV)."""
    from railquake_cli.reduce.threshold import MIN_BAND_FREQUENCIES

    sp = _band_spectra(g, band_hz)
    freqs = sp.band_frequencies_hz(0)
    out: dict[str, Any] = {"frequencies_hz": freqs}
    if len(freqs) < MIN_BAND_FREQUENCIES:
        return {**out, "cov": None}
    cov = {m: round(float(c), 3) for m, c in zip(MEASURES, sp.band_cov[0], strict=True)}
    ia, ib = (MEASURES.index(m) for m in PAIR)
    inside = g[sp.in_band[0]]
    loo = []
    for i in inside.index:
        c = _band_spectra(inside.drop(i), band_hz).band_cov[0]
        loo.append(float(c[ia] - c[ib]))
    return {
        **out,
        "cov": cov,
        "order_without_duration_measures": sorted(
            (m for m in MEASURES if m not in DURATION_MEASURES), key=lambda m: cov[m]
        ),
        "pair_difference": round(float(sp.band_cov[0][ia] - sp.band_cov[0][ib]), 3),
        "pair_difference_leave_one_out": [round(min(loo), 3), round(max(loo), 3)]
        if all(math.isfinite(x) for x in loo)
        else None,
    }


def reduce(
    exports: Path | Sequence[Path],
    band_hz: tuple[float, float] = BAND_HZ,
    compare_band_hz: tuple[float, float] = COMPARE_BAND_HZ,
) -> dict[str, Any]:
    """The threshold spectra from the exports' cases.csv (one or several studies of the same
    sines, e.g. at other speeds): per period and speed, the limit and each measure's value at
    the limit against the frequency; per period *and speed*, each measure's COV over the
    frequencies of ``band_hz`` and of ``compare_band_hz`` — the scatter a measure would show
    on records that were pure sines of random frequencies in the band — with the measures
    ranked by it and the COV difference PA − PV (:data:`PAIR`) with its range over leaving one
    frequency out; and per period the mean over speeds (``band_cov``). CAV and AI grow with a
    record's duration, which is the same for every harmonic record: their COV here is not
    comparable with the grid's (``duration_measures``)."""
    import pandas as pd

    folders = [exports] if isinstance(exports, Path) else list(exports)
    df = pd.concat([pd.read_csv(f / "cases.csv") for f in folders], ignore_index=True)
    df["freq_hz"] = _freq(df["record"])
    cols = COLUMNS
    out: dict[str, Any] = {
        "exports": [f.name for f in folders],
        "frequencies_hz": list(FREQUENCIES_HZ),
        "band_hz": list(band_hz),
        "compare_band_hz": list(compare_band_hz),
        "duration_measures": list(DURATION_MEASURES),
        "pair": list(PAIR),
        "units": UNITS,
        "spectra": [],
        "band_cov_by_speed": [],
        "band_cov": [],
    }
    for (T1, v), g in df.groupby(["period_s", "speed_kmh"]):
        g = g.sort_values("freq_hz")
        done = g[g["state"] == "done"]
        out["spectra"].append(
            {
                "period_s": float(T1),
                "speed_kmh": float(v),
                "state": {f"{f:g}": st for f, st in zip(g["freq_hz"], g["state"], strict=True)},
                "limit_pga_g": {
                    f"{f:g}": round(float(x), 4)
                    for f, x, st in zip(g["freq_hz"], g["limit_pga_g"], g["state"], strict=True)
                    if st == "done"
                },
                "threshold": {
                    m: {
                        f"{f:g}": round(float(x), 4)
                        for f, x in zip(done["freq_hz"], done[cols[m]], strict=True)
                    }
                    for m in MEASURES
                },
            }
        )
        out["band_cov_by_speed"].append(
            {
                "period_s": float(T1),
                "speed_kmh": float(v),
                "band": _band_cell(done.reset_index(drop=True), band_hz),
                "compare_band": _band_cell(done.reset_index(drop=True), compare_band_hz),
            }
        )
    for T1 in sorted({r["period_s"] for r in out["band_cov_by_speed"]}):
        cells = [r["band"] for r in out["band_cov_by_speed"] if r["period_s"] == T1]
        cells = [c for c in cells if c["cov"] is not None]
        covs = {m: round(float(np.mean([c["cov"][m] for c in cells])), 3) for m in MEASURES}
        out["band_cov"].append(
            {
                "period_s": float(T1),
                "speeds": len(cells),
                "cov": covs,
                "order_without_duration_measures": sorted(
                    (m for m in MEASURES if m not in DURATION_MEASURES), key=lambda m: covs[m]
                ),
            }
        )
    out["quasi_static_hand_check"] = quasi_static_pa_g()
    return out


def compare_grid(doc: dict[str, Any], cov_csv: Path) -> list[dict[str, Any]]:
    """Does the threshold's flatness predict the grid's ranking? Per (period, speed) of
    :func:`reduce`'s ``band_cov_by_speed`` that the grid holds: the grid's COV over records
    (docs/reproduction/cov.csv) beside the threshold's COV over the band, the three least
    variable of each, and Spearman's rank correlation of the two over the measures (the
    duration measures left out), for the band and the comparison band."""
    import pandas as pd
    from scipy.stats import spearmanr

    grid = pd.read_csv(cov_csv)
    ms = [m for m in MEASURES if m not in DURATION_MEASURES]
    rows = []
    for r in doc["band_cov_by_speed"]:
        g = grid[
            np.isclose(grid["period_s"], r["period_s"]) & (grid["speed_kmh"] == r["speed_kmh"])
        ]
        if g.empty:
            continue
        gc = g.set_index("measure")["cov"]
        row: dict[str, Any] = {
            "period_s": r["period_s"],
            "speed_kmh": r["speed_kmh"],
            "grid_top3": sorted(ms, key=lambda m: float(gc[m]))[:3],
            "grid_cov": {m: round(float(gc[m]), 3) for m in ms},
        }
        for key in ("band", "compare_band"):
            cell = r[key]
            if cell["cov"] is None:
                row[key] = None
                continue
            rho = spearmanr([cell["cov"][m] for m in ms], [float(gc[m]) for m in ms]).statistic
            row[key] = {
                "threshold_top3": cell["order_without_duration_measures"][:3],
                "rank_correlation": round(float(rho), 3),
            }
        rows.append(row)
    return rows


NARROW_BAND_FROM_S = 0.5  # from this period on the bridge filters a record into a narrow band


def compare_resonant(folders: list[Path], limits_csv: Path) -> dict[str, Any]:
    """The resonant studies' limit states beside the grid's: per measure, period and speed, the
    grid's median limit over records (docs/reproduction/limits.csv) over the measure's value at
    the limit of the sine at 1/T1 — per period the geometric mean over speeds; summarised over
    the periods from NARROW_BAND_FROM_S on as the geometric mean (and 5–95 % range) of the ratio
    and the Pearson correlation of the logs of the two across those periods at each speed (mean
    over the speeds; the fall of every limit with speed is left out): whether the grid's limits
    follow the train's threshold at the bridge's own frequency. The periods are those both
    hold."""
    import pandas as pd

    res = pd.concat([pd.read_csv(f / "cases.csv") for f in folders], ignore_index=True)
    res = res[res["state"] == "done"]
    lim = pd.read_csv(limits_csv)
    cols = COLUMNS
    rows = []
    for m in MEASURES:
        g = lim[lim["measure"] == m][["speed_kmh", "period_s", "median"]]
        r = res[["speed_kmh", "period_s", cols[m]]].rename(columns={cols[m]: "resonant"})
        j = g.assign(period_s=g["period_s"].round(6)).merge(
            r.assign(period_s=r["period_s"].round(6)), on=["speed_kmh", "period_s"]
        )
        j = j[(j["median"] > 0) & (j["resonant"] > 0)]
        by_period = {
            f"{T1:g}": round(float(np.exp(np.mean(np.log(x["median"] / x["resonant"])))), 3)
            for T1, x in j.groupby("period_s")
        }
        nb = j[j["period_s"] >= NARROW_BAND_FROM_S - 1e-9]
        lr = np.log(nb["median"].to_numpy() / nb["resonant"].to_numpy())
        per_speed = [
            float(np.corrcoef(np.log(x["median"]), np.log(x["resonant"]))[0, 1])
            for _, x in nb.groupby("speed_kmh")
            if len(x) >= 3
        ]
        rows.append(
            {
                "measure": m,
                "by_period": by_period,
                "narrow_band_cells": int(len(nb)),
                "geometric_mean_ratio": round(float(np.exp(lr.mean())), 3) if lr.size else None,
                "ratio_5_95": [round(float(np.exp(np.quantile(lr, q))), 3) for q in (0.05, 0.95)]
                if lr.size
                else None,
                "period_correlation": round(float(np.mean(per_speed)), 3) if per_speed else None,
            }
        )
    return {
        "grid": str(limits_csv),
        "narrow_band_from_s": NARROW_BAND_FROM_S,
        "resonant_cases": int(len(res)),
        "periods_s": sorted(float(x) for x in res["period_s"].unique()),
        "measures": rows,
        "resonant_limits": [
            {
                "period_s": float(T1),
                "limit_pga_g": {
                    f"{v:g}": round(float(x), 4)
                    for v, x in zip(g["speed_kmh"], g["limit_pga_g"], strict=True)
                },
                **{
                    m: {
                        f"{v:g}": round(float(x), 4)
                        for v, x in zip(g["speed_kmh"], g[cols[m]], strict=True)
                    }
                    for m in MEASURES
                },
            }
            for T1, g in res.groupby("period_s")
        ],
    }


FIGURE_MEASURES = ("PA", "Sa0.2", "PV", "VSI", "HI", "PSD", "PD")


def threshold_figure(doc: dict[str, Any], period_s: float = 0.1) -> Any:
    """The threshold spectra at one bridge period (from :func:`reduce`'s document): each
    measure's value at the limit against the frequency, divided by its geometric mean over the
    band, one panel per speed — a flat line is a measure at which the train derails whatever
    the frequency. matplotlib is imported here (lazily)."""
    import matplotlib.pyplot as plt

    rows = [r for r in doc["spectra"] if abs(r["period_s"] - period_s) < 1e-9]
    lo, hi = doc["band_hz"]
    ncols = min(3, len(rows))
    nrows = -(-len(rows) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.0 * ncols, 3.4 * nrows + 0.6),
                             sharey=True, squeeze=False, constrained_layout=True)  # fmt: skip
    axes = axes.ravel()
    for ax in axes[len(rows) :]:
        ax.set_visible(False)
    for ax, r in zip(axes, rows, strict=False):
        for m in FIGURE_MEASURES:
            pts = sorted((float(f), x) for f, x in r["threshold"][m].items() if x > 0)
            if len(pts) < 2:
                continue
            f = np.array([p[0] for p in pts])
            x = np.array([p[1] for p in pts])
            band = (f >= lo - 1e-9) & (f <= hi + 1e-9)
            ref = math.exp(float(np.mean(np.log(x[band])))) if band.any() else float(x[0])
            ax.plot(f, x / ref, marker="o", ms=3, label=m)
        ax.axvspan(lo, hi, color="0.9", zorder=0)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(0.08, 10.0)
        ticks = [0.1, 0.2, 0.5, 1, 2, 5, 10]
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
        ax.set_xticks([], minor=True)
        ax.set_xlabel("frequency of the sine [Hz]")
        ax.set_title(f"{r['speed_kmh']:g} km/h", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes[::ncols]:
        ax.set_ylabel(f"value at the limit / its mean over {lo:g}–{hi:g} Hz", fontsize=9)
    axes[len(rows) - 1].legend(fontsize=8, loc="best")
    fig.suptitle(
        f"The train's threshold spectra: steady sines, T1 = {period_s:g} s bridge, 8-car CRH2\n"
        "(research/harmonic/threshold.py; a flat line: derails at that value at any frequency)",
        fontsize=10,
    )
    return fig


def spectra_markdown(
    doc: dict[str, Any], period_s: float, measures: Sequence[str] = ("PA", "PV", "PD", "HI")
) -> str:
    """The limit states of :func:`reduce`'s spectra at one bridge period as a Markdown table
    (docs/reproduction.md): per speed, ``measures`` at the limit against the frequency, from
    the band's lower end up ("—": safe at 1 g, or failed)."""
    rows = sorted(
        (r for r in doc["spectra"] if abs(r["period_s"] - period_s) < 1e-9),
        key=lambda r: r["speed_kmh"],
    )
    freqs = [f for f in doc["frequencies_hz"] if f >= doc["band_hz"][0] - 1e-9]
    lines = [
        "| speed | at the limit | " + " | ".join(f"{f:g} Hz" for f in freqs) + " |",
        "|---|---|" + "---|" * len(freqs),
    ]
    for r in rows:
        for i, m in enumerate(measures):
            head = f"{r['speed_kmh']:g} km/h" if i == 0 else ""
            cells = [
                f"{r['threshold'][m][f'{f:g}']:.3g}" if f"{f:g}" in r["threshold"][m] else "—"
                for f in freqs
            ]
            lines.append(f"| {head} | {m} [{doc['units'][m]}] | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def band_markdown(doc: dict[str, Any], grid: Sequence[dict[str, Any]]) -> str:
    """Per period and speed, the threshold's COV over the band and over the comparison band
    beside the grid's ranking at that speed and period (:func:`compare_grid`), as a Markdown
    table (docs/reproduction.md)."""
    lo, hi = doc["band_hz"]
    clo, chi = doc["compare_band_hz"]
    a, b = doc["pair"]
    by = {(g["period_s"], g["speed_kmh"]): g for g in grid}
    lines = [
        f"| T1 | speed | sines with a limit in {lo:g}–{hi:g} Hz | {lo:g}–{hi:g} Hz: least "
        f"variable three (COV) | {a}, {b}, PD | {a} − {b} [leaving one sine out] | "
        f"{clo:g}–{chi:g} Hz: least variable three; {a} − {b} | the grid at this speed and "
        f"period: least variable three | rank correlation with the grid's COVs, {lo:g}–{hi:g} "
        f"/ {clo:g}–{chi:g} Hz |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in doc["band_cov_by_speed"]:
        c, cc = r["band"], r["compare_band"]
        if c["cov"] is None:
            continue
        top = ", ".join(f"{m} {c['cov'][m]:.2f}" for m in c["order_without_duration_measures"][:3])
        pair = ", ".join(f"{c['cov'][m]:.2f}" for m in (a, b, "PD"))
        loo = c["pair_difference_leave_one_out"]
        diff = f"{c['pair_difference']:+.2f} " + (
            f"[{loo[0]:+.2f}, {loo[1]:+.2f}]" if loo else "[—]"
        )
        comp = (
            ", ".join(cc["order_without_duration_measures"][:3]) + f"; {cc['pair_difference']:+.2f}"
            if cc["cov"] is not None
            else "—"
        )
        g = by.get((r["period_s"], r["speed_kmh"]))
        grid_top = ", ".join(g["grid_top3"]) if g else "—"
        rho = (
            " / ".join(
                f"{g[k]['rank_correlation']:.2f}" if g.get(k) else "—"
                for k in ("band", "compare_band")
            )
            if g
            else "—"
        )
        freqs = ", ".join(f"{f:g}" for f in c["frequencies_hz"])
        lines.append(
            f"| {r['period_s']:g} s | {r['speed_kmh']:g} km/h | {freqs} | {top} | {pair} | "
            f"{diff} | {comp} | {grid_top} | {rho} |"
        )
    return "\n".join(lines)


def resonant_markdown(doc: dict[str, Any]) -> str:
    """The comparison as a Markdown table (docs/reproduction.md), the measures by how constant
    their ratio is over the narrow-band periods (the width of its 5–95 % range, least first)."""
    periods = sorted({p for r in doc["measures"] for p in r["by_period"]}, key=float)
    lo = doc["narrow_band_from_s"]
    head = (
        "| measure | grid median / resonant threshold at T1 = "
        + ", ".join(f"{p} s" for p in periods)
        + f" | over T1 ≥ {lo:g} s: geometric mean [5 %, 95 %] |"
    )
    lines = [head, "|---|---|---|"]

    def width(r: dict[str, Any]) -> float:
        return math.log(r["ratio_5_95"][1] / r["ratio_5_95"][0]) if r["ratio_5_95"] else math.inf

    for r in sorted(doc["measures"], key=width):
        cells = ", ".join(f"{r['by_period'][p]:.2f}" for p in periods if p in r["by_period"])
        gm, rng = r["geometric_mean_ratio"], r["ratio_5_95"]
        summary = f"{gm:.2f} [{rng[0]:.2f}, {rng[1]:.2f}]" if gm is not None else "—"
        lines.append(f"| {r['measure']} | {cells} | {summary} |")
    return "\n".join(lines)


def main(argv: list[str]) -> None:
    if len(argv) >= 2 and argv[0] == "records":
        print(write_records(Path(argv[1])))
    elif len(argv) >= 2 and argv[0] == "reduce":
        # reduce EXPORT... [OUT.json]
        out = Path(argv[-1]) if argv[-1].endswith(".json") else None
        doc = reduce([Path(a) for a in argv[1:] if not a.endswith(".json")])
        if out is not None:
            out.write_text(json.dumps(doc, indent=1) + "\n")
        print(band_markdown(doc, []))
    elif len(argv) >= 2 and argv[0] == "resonant":
        print("\n".join(str(p) for p in write_resonant(Path(argv[1]))))
    elif len(argv) >= 3 and argv[0] == "compare":
        # compare LIMITS_CSV OUT.json RESONANT_EXPORT...
        doc = compare_resonant([Path(a) for a in argv[3:]], Path(argv[1]))
        Path(argv[2]).write_text(json.dumps(doc, indent=1) + "\n")
        print(resonant_markdown(doc))
    else:
        print(__doc__)
        raise SystemExit(2)


if __name__ == "__main__":
    main(sys.argv[1:])
