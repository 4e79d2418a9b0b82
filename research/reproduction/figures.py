"""The reproduction's own figures (the report's figures of the merged table are
:mod:`railquake_cli.report.plots`'): the paper's Figure 9 analogue and the sensitivity studies
beside the reference slices. matplotlib is imported inside the functions."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from research.reproduction.paper import PAPER_BANDS
from research.reproduction.stats import done_values


def paper_limits_figure(res: Any, subtitle: str = "") -> Any:
    """The analogue of the paper's Figure 9: the limits of the paper's measures (HI on
    0.1–0.5 s, PSD on 0.5–1.3 s, PD on 1.3–1.9 s; Eq. 8) against the period, one line per
    speed — the minimum over records (the paper's limit, solid) and the median (dotted)."""
    from matplotlib.figure import Figure

    v = done_values(res)
    periods = np.asarray(res.periods_s, dtype=float)
    fig = Figure(figsize=(13.0, 4.2), layout="constrained")
    axes = fig.subplots(1, 3)
    colors = [f"C{i}" for i in range(len(res.speeds_kmh))]
    for ax, (lo, hi, m) in zip(axes, PAPER_BANDS, strict=True):
        mi = list(res.measures).index(m)
        ks = np.nonzero((periods >= lo - 1e-9) & (periods <= hi + 1e-9))[0]
        for j, sp in enumerate(res.speeds_kmh):
            x = v[:, j, ks, mi]
            with np.errstate(invalid="ignore"), _warnings_off():
                mins = np.nanmin(x, axis=0) if x.size else np.zeros(0)
                meds = np.nanmedian(x, axis=0) if x.size else np.zeros(0)
            ax.plot(periods[ks], mins, "o-", color=colors[j], label=f"{sp:g} km/h")
            ax.plot(periods[ks], meds, "x:", color=colors[j], alpha=0.7)
        ax.set_title(f"{lo:g}–{hi:g} s: {m}")
        ax.set_xlabel("Bridge period T$_1$ [s]")
        ax.set_ylabel(f"{m} limit [{res.units[m]}]")
        ax.set_xlim(lo - 0.05, hi + 0.05)
        ax.grid(alpha=0.3)
        if not ks.size:
            ax.text(0.5, 0.5, "not run yet", transform=ax.transAxes, ha="center", va="center")
    axes[0].legend(title="speed", fontsize=8)
    title = "Limits of the paper's measures (Eq. 8): minimum over records (solid), median (dotted)"
    fig.suptitle(f"{title}\n{subtitle}" if subtitle else title, fontsize=10)
    return fig


def sensitivity_figure(rows: Sequence[dict[str, Any]]) -> Any:
    """The sensitivity studies beside the reference slices, from :func:`sensitivity_comparison`'s
    rows: per period a study holds (five panels a row), every measure's mean COV over the
    shared speeds, ordered by the reference's (black); each study in its own colour (the same
    in every panel), with the reference on its own speeds and records (dotted, once per distinct
    line) where those differ."""
    from matplotlib.figure import Figure

    periods = sorted({float(r["period_s"]) for r in rows})
    studies = list(dict.fromkeys(str(r["sensitivity"]) for r in rows))
    n = max(1, len(periods))
    ncols = min(5, n)
    nrows = -(-n // ncols)
    fig = Figure(figsize=(max(8.0, 4.2 * ncols + 1.0), 4.6 * nrows + 0.4), layout="constrained")
    grid = fig.subplots(nrows, ncols, squeeze=False)
    axes = list(grid.ravel())
    for ax in axes[len(periods) :]:
        ax.set_visible(False)
    for ax, t in zip(axes, periods, strict=False):
        here = [r for r in rows if float(r["period_s"]) == t]
        names = list(here[0]["reference_mean_covs"])
        first = np.array([_nan(here[0]["reference_mean_covs"][m]) for m in names])
        order = np.argsort(first)
        x = np.arange(order.size)
        drawn: list[NDArray[np.float64]] = []
        for r in here:
            c = studies.index(str(r["sensitivity"]))
            a = np.array([_nan(r["reference_mean_covs"][m]) for m in names])
            b = np.array([_nan(r["mean_covs"][m]) for m in names])
            label = (f"reference ({r['reference_records']} rec.; "
                     f"{', '.join(f'{v:g}' for v in r['speeds_kmh'])} km/h)")  # fmt: skip
            if not drawn:
                ax.plot(x, a[order], "ko-", lw=2, label=label)
                drawn.append(a)
            elif not any(np.allclose(a, d, equal_nan=True) for d in drawn):
                ax.plot(x, a[order], "o:", color=f"C{c}", alpha=0.8, label=label)
                drawn.append(a)
            ax.plot(x, b[order], "s--", color=f"C{c}",
                    label=f"{r['sensitivity']} ({r['records']} rec.)")  # fmt: skip
        ax.set_xticks(x, [names[i] for i in order], rotation=60, fontsize=8)
        ax.set_title(f"T$_1$ = {t:g} s")
        ax.set_ylabel("mean COV over speeds [-]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(
        "Sensitivity studies beside the reference slices (far-field set, whole record)\n"
        "mean COV of each measure over the shared speeds, ordered by the reference's; lower "
        "is better",
        fontsize=10,
    )
    return fig


def _nan(x: float | None) -> float:
    return math.nan if x is None else float(x)


class _warnings_off:
    def __enter__(self) -> None:
        import warnings

        self._ctx = warnings.catch_warnings()
        self._ctx.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc: Any) -> None:
        self._ctx.__exit__(None, None, None)
