"""The reduction of ``make reproduce``: from the merged slices (and the sensitivity studies
exported beside them) the reduced results of docs/reproduction/ — the COV table, the ranking,
the limit tables, the claims and the sensitivity tables as CSV/JSON, and the figures — and
the harmonic-threshold mechanism check where its exports are committed."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from railquake_cli.report import plots
from railquake_cli.report.documents import rank_document, reduce_results, selection_chart_data
from research.harmonic import threshold
from research.reproduction.claims import claims, leaders, second_sample_claims
from research.reproduction.document import (
    BAND_BEGIN,
    BAND_END,
    RESONANT_BEGIN,
    RESONANT_END,
    SPECTRA_BEGIN,
    SPECTRA_END,
    replace_block,
)
from research.reproduction.figures import paper_limits_figure, sensitivity_figure
from research.reproduction.paper import PAPER_BINS, SECOND_SAMPLE_STUDY
from research.reproduction.sensitivity import (
    censoring_sensitivity,
    realization_noise,
    sensitivity_comparison,
    subset_rankings,
)
from research.reproduction.stats import done_values, plain


def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        for r in rows:
            w.writerow(
                ["" if x is None else (f"{x:.6g}" if isinstance(x, float) else x) for x in r]
            )


def reduce_reproduction(
    res: Any,
    out_dir: str | Path,
    figures: bool = True,
    n_bootstrap: int = 2000,
    seed: int = 0,
    sensitivities: Sequence[tuple[str, str, Any]] = (),
    realizations: Any | None = None,
    study_name: str = "reference (period slices)",
    results_label: str = "the merged period slices (cases/T*/)",
) -> dict[str, Any]:
    """Write the reduced results of the reproduction into ``out_dir`` (``study_name`` names the
    study in the figures' captions, ``results_label`` the results in ``ranking.json``): ``cov.csv`` (COV with
    the 90 % BCa interval of ``rq rank`` per speed, period and measure), ``ranking.json`` (the
    ``rq rank --json`` document), ``limits.csv`` (per speed, period and measure: the paper's
    limit — the minimum over records —, the 5 % and 50 % quantiles, records used),
    ``claims.json`` / ``claims.csv``, ``leaders.json`` (:func:`~.claims.leaders`: per period
    and per recommended band, the measures tied within noise with the least variable one),
    ``sensitivity.json`` (:func:`sensitivity_comparison` of
    each of ``sensitivities``, from :func:`read_sensitivities`) and, with ``figures``, the
    figures under ``figures/``; with ``realizations`` (the K = 3 study, :func:`read_export`),
    ``realizations.json`` (:func:`realization_noise`); ``censoring.json``
    (:func:`censoring_sensitivity`); with the near-field study among ``sensitivities``,
    ``claims-nearfield.json`` (:func:`second_sample_claims`). Returns the claims, subsets,
    leaders, sensitivity, realization, censoring and second-sample rows and the file names
    written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    red = reduce_results(res, n_bootstrap=n_bootstrap, seed=seed)
    rank = rank_document(res, red, 3)
    rank["results"] = results_label  # not a machine's path
    (out / "ranking.json").write_text(json.dumps(plain(rank), indent=1) + "\n")
    rows = []
    for m in res.measures:
        for j, v in enumerate(res.speeds_kmh):
            for k, t in enumerate(res.periods_s):
                c = rank["cov"][m][j][k]
                ci = rank.get("cov_ci90", {}).get(m, [[[None, None]]])[j][k]
                rows.append([float(v), float(t), m, c, ci[0], ci[1]])
    _write_csv(out / "cov.csv", ["speed_kmh", "period_s", "measure", "cov", "ci90_lo",
                                 "ci90_hi"], rows)  # fmt: skip
    v = done_values(res)
    lrows = []
    for mi, m in enumerate(res.measures):
        for j, sp in enumerate(res.speeds_kmh):
            for k, t in enumerate(res.periods_s):
                x = v[:, j, k, mi]
                x = x[np.isfinite(x)]
                if x.size == 0:
                    lrows.append([float(sp), float(t), m, res.units[m], None, None, None, 0])
                    continue
                lrows.append([float(sp), float(t), m, res.units[m], float(x.min()),
                              float(np.quantile(x, 0.05)), float(np.median(x)), int(x.size)])  # fmt: skip
    _write_csv(out / "limits.csv", ["speed_kmh", "period_s", "measure", "unit",
                                    "min_over_records", "q05", "median", "records"], lrows)  # fmt: skip
    cl = claims(res)
    (out / "claims.json").write_text(json.dumps(plain(cl), indent=1, ensure_ascii=False) + "\n")
    lead = leaders(res, rank.get("bands") or ())
    (out / "leaders.json").write_text(json.dumps(plain(lead), indent=1, ensure_ascii=False) + "\n")
    subsets = subset_rankings(res)
    (out / "subsets.json").write_text(
        json.dumps(plain(subsets), indent=1, ensure_ascii=False) + "\n"
    )
    _write_csv(out / "claims.csv", ["id", "claim", "statistic", "value", "ci90_lo", "ci90_hi",
                                    "verdict", "note"],
               [[c["id"], c["claim"], c["statistic"], c.get("value"),
                 (c.get("ci90") or [None, None])[0], (c.get("ci90") or [None, None])[1],
                 c["verdict"], c.get("note", "")] for c in cl])  # fmt: skip
    sens: list[dict[str, Any]] = []
    for name, what, alt in sensitivities:
        for row in sensitivity_comparison(res, alt, name):
            sens.append({**row, "changes": what})
    (out / "sensitivity.json").write_text(
        json.dumps(plain(sens), indent=1, ensure_ascii=False) + "\n"
    )
    censoring = censoring_sensitivity(res)
    (out / "censoring.json").write_text(
        json.dumps(plain(censoring), indent=1, ensure_ascii=False) + "\n"
    )
    written = ["ranking.json", "cov.csv", "limits.csv", "claims.json", "claims.csv",
               "leaders.json", "subsets.json", "sensitivity.json", "censoring.json"]  # fmt: skip
    second: list[dict[str, Any]] = []
    for name, _, alt in sensitivities:
        if name == SECOND_SAMPLE_STUDY:
            second = second_sample_claims(res, alt)
            (out / f"claims-{name}.json").write_text(
                json.dumps(plain(second), indent=1, ensure_ascii=False) + "\n"
            )
            written.append(f"claims-{name}.json")
    noise: list[dict[str, Any]] = []
    if realizations is not None:
        noise = realization_noise(realizations)
        (out / "realizations.json").write_text(
            json.dumps(plain(noise), indent=1, ensure_ascii=False) + "\n"
        )
        written.append("realizations.json")
    if figures:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig_dir = out / "figures"
        fig_dir.mkdir(exist_ok=True)
        points, distance_label, _ = selection_chart_data(res)
        bins = PAPER_BINS  # the paper's cloud chart (its Fig. 5), to show what the set covers
        caption = plots.study_caption(study_name, [r.source for r in res.records])
        for name, fig in plots.build_figures(
            red, points, bins, None, "reference", distance_label, caption
        ):
            fig.savefig(fig_dir / f"{name}.png", dpi=110)
            plt.close(fig)
            written.append(f"figures/{name}.png")
        fig = paper_limits_figure(res, caption)
        fig.savefig(fig_dir / "paper-limits.png", dpi=110)
        plt.close(fig)
        written.append("figures/paper-limits.png")
        if sens:
            fig = sensitivity_figure(sens)
            fig.savefig(fig_dir / "sensitivity.png", dpi=110)
            plt.close(fig)
            written.append("figures/sensitivity.png")
    # the tables of docs/reproduction.md are made from what the JSON files hold (rounded)
    return {
        "claims": plain(cl),
        "leaders": plain(lead),
        "subsets": plain(subsets),
        "sensitivity": plain(sens),
        "realizations": plain(noise),
        "censoring": plain(censoring),
        "second_sample": plain(second),
        "written": written,
    }


HARMONIC_STUDIES = ("harmonic", "harmonic-speeds")
"""The harmonic-threshold exports under docs/reproduction/sensitivity/: the same sines at
150, 250, 350 km/h and at 100, 200, 300 km/h (research/harmonic/threshold.py)."""
HARMONIC_FIGURES = ((0.1, "harmonic-threshold.png"), (0.9, "harmonic-threshold-T0.9.png"))


def harmonic_threshold(root: Path) -> dict[str, Any]:
    """The threshold spectra of the committed harmonic exports under ``root``/sensitivity/
    (:data:`HARMONIC_STUDIES`), with their comparison with the grid's COVs (``root``/cov.csv)
    per speed and period: what ``harmonic-threshold.json`` holds."""
    sens = root / "sensitivity"
    folders = [sens / n for n in HARMONIC_STUDIES if (sens / n / "cases.csv").is_file()]
    spectra = threshold.reduce(folders)
    spectra["grid_comparison"] = threshold.compare_grid(spectra, root / "cov.csv")
    return spectra


def reduce_harmonic(root: Path, doc: Path) -> None:
    """The harmonic-threshold mechanism check (docs/reproduction.md, "Why the measures rank as
    they do"), where its exports are committed: sensitivity/harmonic/ and harmonic-speeds/ (the
    threshold spectra, set beside the grid's cov.csv per speed and period) and
    sensitivity/harmonic-resonant/T*/ (the sines at 1/T1), the latter set beside the grid's
    limits.csv; the figures and the document's spectra, band and resonant tables."""
    sens = root / "sensitivity"
    folders = [sens / n for n in HARMONIC_STUDIES if (sens / n / "cases.csv").is_file()]
    if folders:
        spectra = harmonic_threshold(root)
        (sens / "harmonic-threshold.json").write_text(json.dumps(spectra, indent=1) + "\n")
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        for period, name in HARMONIC_FIGURES:
            fig = threshold.threshold_figure(spectra, period)
            fig.savefig(root / "figures" / name, dpi=110)
            plt.close(fig)
        if doc.is_file():
            text = doc.read_text(encoding="utf-8")
            text = replace_block(text, SPECTRA_BEGIN, SPECTRA_END,
                                 threshold.spectra_markdown(spectra, 0.1), doc)  # fmt: skip
            text = replace_block(text, BAND_BEGIN, BAND_END, threshold.band_markdown(
                spectra, spectra["grid_comparison"]), doc)  # fmt: skip
            doc.write_text(text, encoding="utf-8")
    folders = sorted((sens / "harmonic-resonant").glob("T*/cases.csv"))
    if folders:
        cmp = threshold.compare_resonant([f.parent for f in folders], root / "limits.csv")
        cmp["grid"] = "docs/reproduction/limits.csv"
        (sens / "harmonic-resonant.json").write_text(json.dumps(cmp, indent=1) + "\n")
        if doc.is_file():
            text = doc.read_text(encoding="utf-8")
            table = threshold.resonant_markdown(cmp)
            new = replace_block(text, RESONANT_BEGIN, RESONANT_END, table, doc)
            doc.write_text(new, encoding="utf-8")
