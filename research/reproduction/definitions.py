"""The claims per measure definition (issue 22, docs/reproduction.md "The claims per definition"):
the K = 3 realizations study (configs/reproduce-noise.yaml: the 44 far-field components ×
150, 250, 350 km/h × T1 = 0.3, 0.9, 1.5 s) remeasured under every combination of

* ``motion``: absolute (the stored one) or relative to the ground,
* ``processing``: none (the stored one) or baseline_bandpass (0.1–25 Hz, order 4, linear),
* the spectrum's period range (PSA, PSV, PSD): 0.02–4 s (the stored one) or 0.1–2.5 s,

by ``rq remeasure`` (no rerun), each exported by ``rq export --csv``; then every claim of
:func:`~research.reproduction.claims.claims` on each export, the ranking claims decided by the
paired bootstrap with the realizations resampled within each record too
(:func:`railquake_cli.reduce.paired.paired_cov_difference`), beside the same interval without
the realizations resampled: how much the track's noise widens it.

    rq run configs/reproduce-noise.yaml -o out/noise/noise.h5 -j 2          # hours; resumable
    python -m research.reproduction.definitions remeasure out/noise/noise.h5 out/noise \\
        docs/reproduction/sensitivity/noise -j 2
    python -m research.reproduction.definitions reduce docs/reproduction/sensitivity/noise \\
        docs/reproduction

The exports (cases.csv, records.csv, realizations.csv per definition) are committed; the HDF5
files are not.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from research.reproduction.paper import PAPER_BANDS, PAPER_MEASURES, PAPER_WINNERS

MOTIONS = ("absolute", "relative")
PROCESSINGS = ("none", "baseline_bandpass")
RANGES_S = ((0.02, 4.0), (0.1, 2.5))
STORED = ("absolute", "none", (0.02, 4.0))
"""The definition ``rq run`` stored (the study's defaults)."""
N_BOOT = 1000
SEED = 20210401


def label(motion: str, processing: str, range_s: Sequence[float]) -> str:
    """Folder name of one definition's export, e.g. ``absolute-none-0.02-4``."""
    proc = "bandpass" if processing == "baseline_bandpass" else "none"
    return f"{motion}-{proc}-{range_s[0]:g}-{range_s[1]:g}"


def definitions() -> list[tuple[str, str, tuple[float, float]]]:
    """Every (motion, processing, range) combination, the stored one first."""
    return [(m, p, r) for m in MOTIONS for p in PROCESSINGS for r in RANGES_S]


def settings(motion: str, processing: str, range_s: Sequence[float]) -> list[tuple[str, Any]]:
    """The ``rq remeasure --set`` pairs of one definition."""
    return [
        ("measures.motion", motion),
        ("measures.processing", processing),
        ("measures.spectrum_period_range_s", [float(range_s[0]), float(range_s[1])]),
    ]


def remeasure_all(
    source: Path, work: Path, exports: Path, jobs: int = 1, include_stored: bool = True
) -> list[dict[str, Any]]:
    """Remeasure ``source`` under every definition into ``work``/<label>.h5 (the stored one is
    ``source`` itself; ``include_stored=False`` leaves its export out) and export each to
    ``exports``/<label>/ (skipping what exists)."""
    from railquake_cli.results import read_results
    from railquake_cli.results.export import write_csv
    from railquake_cli.study.remeasure import remeasure

    work.mkdir(parents=True, exist_ok=True)
    log = []
    for motion, processing, range_s in definitions():
        if not include_stored and (motion, processing, range_s) == STORED:
            continue
        name = label(motion, processing, range_s)
        h5 = source if (motion, processing, range_s) == STORED else work / f"{name}.h5"
        t0 = time.perf_counter()
        if not h5.exists():
            remeasure(source, h5, settings(motion, processing, range_s), workers=jobs)
        folder = exports / name
        if not (folder / "cases.csv").is_file():
            write_csv(read_results(h5), folder)
        log.append({"definition": name, "wall_s": round(time.perf_counter() - t0, 1)})
        print(json.dumps(log[-1]), flush=True)
    return log


def _values(res: Any) -> np.ndarray:
    from research.reproduction.stats import done_values

    return done_values(res)


def _realization_sample(res: Any) -> Any:
    """The study's realizations as a RealizationSample (None without them)."""
    if res.realization_measures is None or res.realizations <= 1:
        return None
    from railquake_cli.reduce.bootstrap import RealizationSample

    return RealizationSample(
        measures=np.asarray(res.realization_measures, dtype=float),
        limit_pga_g=np.asarray(res.realization_limit_pga_g, dtype=float),
        state=np.asarray(res.realization_state),
        quantile=0.5,
    )


def ranking_with_noise(res: Any, n_boot: int = N_BOOT, seed: int = SEED) -> list[dict[str, Any]]:
    """The ranking claims (C6 bands as far as the study's periods reach, C7 per period) on
    ``res``: the paper's measure against rq's least variable of the 15 by the mean COV over
    the speeds (and the band's periods), the paired interval of the difference with the
    realizations resampled within the records (the verdict's) and without (the records only),
    and the ratio of their widths."""
    from railquake_cli.reduce.paired import paired_cov_difference

    v = _values(res)
    names = list(res.measures)
    periods = np.round(np.asarray(res.periods_s, dtype=float), 6)
    sample = _realization_sample(res)
    the_15 = [names.index(m) for m in PAPER_MEASURES if m in names]
    groups: list[tuple[str, str, list[float]]] = []
    for lo_p, hi_p, paper in PAPER_BANDS:
        got = [float(p) for p in periods if lo_p - 1e-9 <= p <= hi_p + 1e-9]
        if got:
            groups.append((f"C6 {lo_p:g}–{hi_p:g} s", paper, got))
    for p in periods:
        groups.append((f"C7 {p:g} s", PAPER_WINNERS[round(float(p), 1)], [float(p)]))
    out = []
    for cid, paper, ps in groups:
        ks = [int(np.flatnonzero(periods == round(p, 6))[0]) for p in ps]
        cells = v[:, :, ks, :]  # (rec, v, T', m)
        with np.errstate(invalid="ignore", divide="ignore"):
            cov = np.nanstd(cells, axis=0, ddof=1) / np.nanmean(cells, axis=0)
        mean_cov = np.nanmean(cov, axis=(0, 1))
        best = min(the_15, key=lambda i: float(mean_cov[i]))
        ip = names.index(paper)
        order = sorted(the_15, key=lambda i: float(mean_cov[i]))
        row: dict[str, Any] = {
            "id": cid,
            "paper_measure": paper,
            "periods_s": ps,
            "paper_rank": 1 + order.index(ip),  # among the 15, 1 = least variable
            "rq_best": names[best],
            "paper_cov": round(float(mean_cov[ip]), 4),
            "rq_best_cov": round(float(mean_cov[best]), 4),
        }
        # the pair whose interval is the verdict's: the paper's measure against rq's best; where
        # the paper's is the best, the runner-up against it (for the widening only)
        other = ip
        if ip == best:
            other = min((i for i in the_15 if i != best), key=lambda i: float(mean_cov[i]))
            row["runner_up"] = names[other]
        plain = paired_cov_difference(cells[..., other], cells[..., best], n_boot, seed)
        row.update(diff=round(plain.observed, 4), ci90_records=[_r(plain.lo), _r(plain.hi)])
        verdict_of = plain
        if sample is not None:
            sub = sample.take_cases(1, ks).take_measures([other, best])
            noisy = paired_cov_difference(
                cells[..., other], cells[..., best], n_boot, seed, realizations=sub
            )
            row["ci90_records_and_realizations"] = [_r(noisy.lo), _r(noisy.hi)]
            w0, w1 = plain.hi - plain.lo, noisy.hi - noisy.lo
            row["widening"] = _r(w1 / w0) if w0 > 0 else None
            verdict_of = noisy
        if ip == best:
            row.update(verdict="agree", diff=0.0)
        else:
            row["verdict"] = {"worse": "disagree", "too few records": "cannot tell"}.get(
                verdict_of.verdict, verdict_of.verdict
            )
        # every measure tied with rq's best within noise (the same rule, realizations included)
        tied = []
        for i in the_15:
            if i == best:
                continue
            d = paired_cov_difference(
                cells[..., i],
                cells[..., best],
                n_boot,
                seed,
                realizations=None
                if sample is None
                else sample.take_cases(1, ks).take_measures([i, best]),
            )
            if d.verdict == "tie within noise":
                tied.append(names[i])
        row["tied_with_best"] = tied
        out.append(row)
    return out


def _r(x: float) -> float | None:
    return round(float(x), 4) if math.isfinite(x) else None


def complete_speeds(res: Any) -> Any:
    """``res`` at the speeds whose every case finished (a study stopped part-way through its
    last speed: the speeds run in order), with the realization arrays sliced alike."""
    from railquake_cli.results import CASE_PENDING

    state = np.asarray(res.state)
    keep = [j for j in range(state.shape[1]) if not np.any(state[:, j] == CASE_PENDING)]
    if len(keep) == state.shape[1]:
        return res
    return take_speeds(res, keep)


def take_speeds(res: Any, keep: Sequence[int]) -> Any:
    """``res`` at the speeds of index ``keep`` (its case and realization arrays sliced alike)."""
    from types import SimpleNamespace

    def cut(x: Any) -> Any:
        return None if x is None else np.asarray(x)[:, list(keep)]

    return SimpleNamespace(
        measures=tuple(res.measures),
        measure_values=cut(res.measure_values),
        state=cut(res.state),
        limit_pga_g=cut(getattr(res, "limit_pga_g", None)),
        speeds_kmh=np.asarray(res.speeds_kmh, dtype=float)[list(keep)],
        periods_s=np.asarray(res.periods_s, dtype=float),
        realizations=res.realizations,
        realization_measures=cut(res.realization_measures),
        realization_limit_pga_g=cut(res.realization_limit_pga_g),
        realization_state=cut(res.realization_state),
    )


def reduce_definitions(exports: Path, n_boot: int = N_BOOT) -> dict[str, Any]:
    """Every claim of :func:`~research.reproduction.claims.claims` for every definition's
    export under ``exports``, the ranking claims re-decided with the realizations resampled
    (:func:`ranking_with_noise`)."""
    from research.reproduction.claims import claims
    from research.reproduction.exports import read_export

    doc: dict[str, Any] = {"definitions": [], "n_boot": n_boot, "seed": SEED}
    for motion, processing, range_s in definitions():
        name = label(motion, processing, range_s)
        folder = exports / name
        if not (folder / "cases.csv").is_file():
            continue
        full = read_export(folder, name)
        res = complete_speeds(full)
        rows = claims(res, n_boot, SEED)
        noisy = {r["id"]: r for r in ranking_with_noise(res, n_boot)}
        verdicts = {}
        for r in rows:
            v = r["verdict"]
            if r["id"] in noisy:
                v = noisy[r["id"]]["verdict"] + (" (partial)" if "partial" in v else "")
            verdicts[r["id"]] = v
        counts = np.bincount(np.asarray(full.state).ravel(), minlength=6).tolist()
        doc["definitions"].append(
            {
                "label": name,
                "motion": motion,
                "processing": processing,
                "spectrum_period_range_s": list(range_s),
                "cases_by_state_code": counts,
                "speeds_kmh": [float(s) for s in res.speeds_kmh],
                "periods_s": [float(p) for p in res.periods_s],
                "verdicts": verdicts,
                "ranking": list(noisy.values()),
                "claims": [
                    {k: r.get(k) for k in ("id", "claim", "value", "ci90", "verdict")} for r in rows
                ],
            }
        )
    return doc


SHORT = {
    "agree": "agree",
    "disagree": "disagree",
    "tie within noise": "tie",
    "cannot tell": "?",
    "not run yet": "–",
}


def _short(v: str) -> str:
    base = v.replace(" (partial)", "")
    return SHORT.get(base, base) + ("*" if "partial" in v else "")


def markdown(doc: dict[str, Any]) -> str:
    """One table: a row per claim the subset can decide, a column per definition."""
    defs = doc["definitions"]
    if not defs:
        return "(no definition exported yet)"
    ids = [i for i, v in defs[0]["verdicts"].items() if v != "not run yet"]
    head = [
        f"{d['motion'][:3]}. / {'band-pass' if d['processing'] != 'none' else 'none'} / "
        f"{d['spectrum_period_range_s'][0]:g}–{d['spectrum_period_range_s'][1]:g} s"
        for d in defs
    ]
    lines = [
        "| claim | " + " | ".join(head) + " |",
        "|---|" + "---|" * len(defs),
    ]
    for cid in ids:
        cells = [_short(d["verdicts"].get(cid, "–")) for d in defs]
        lines.append(f"| {cid} | " + " | ".join(cells) + " |")
    rank_rows = ["", "| ranking claim: rq's best (paper − best [90 %, records and realizations]) | "
                 + " | ".join(head) + " |", "|---|" + "---|" * len(defs)]  # fmt: skip
    for r0 in defs[0]["ranking"]:
        cells = []
        for d in defs:
            r = next((x for x in d["ranking"] if x["id"] == r0["id"]), None)
            if r is None:
                cells.append("–")
            elif r["verdict"] == "agree":
                tied = ", ".join(r.get("tied_with_best", []))
                cells.append(f"**{r['rq_best']}** (the paper's){' ≈ ' + tied if tied else ''}")
            else:
                ci = r.get("ci90_records_and_realizations") or r.get("ci90_records")
                tied = ", ".join(r.get("tied_with_best", []))
                cells.append(
                    f"{r['rq_best']}{' ≈ ' + tied if tied else ''}: "
                    f"{r['diff']:+.3f} [{_fmt(ci[0])}, {_fmt(ci[1])}]"
                )
        rank_rows.append(f"| {r0['id']} ({r0['paper_measure']}) | " + " | ".join(cells) + " |")
    wide = ["", "| widening of the paired interval by the realizations (its width with / without them) | "
            + " | ".join(head) + " |", "|---|" + "---|" * len(defs)]  # fmt: skip
    for r0 in defs[0]["ranking"]:
        cells = []
        for d in defs:
            r = next((x for x in d["ranking"] if x["id"] == r0["id"]), None)
            w = None if r is None else r.get("widening")
            cells.append("–" if w is None else f"{w:.2f}")
        wide.append(f"| {r0['id']} | " + " | ".join(cells) + " |")
    return "\n".join(lines + rank_rows + wide)


def _fmt(x: float | None) -> str:
    return "–" if x is None else f"{x:+.3f}"


def main(argv: list[str]) -> int:
    if len(argv) >= 4 and argv[0] == "remeasure":
        jobs = int(argv[argv.index("-j") + 1]) if "-j" in argv else 1
        remeasure_all(Path(argv[1]), Path(argv[2]), Path(argv[3]), jobs)
        return 0
    if len(argv) == 3 and argv[0] == "reduce":
        from research.reproduction.document import DEFINITIONS_BEGIN, DEFINITIONS_END, replace_block

        doc = reduce_definitions(Path(argv[1]))
        out = Path(argv[2]) / "definitions.json"
        out.write_text(json.dumps(doc, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
        page = Path(argv[2]).parent / "reproduction.md"
        if page.is_file():
            text = page.read_text(encoding="utf-8")
            page.write_text(
                replace_block(text, DEFINITIONS_BEGIN, DEFINITIONS_END, markdown(doc), page),
                encoding="utf-8",
            )
        print(markdown(doc))
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
