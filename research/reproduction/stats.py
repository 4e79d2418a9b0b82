"""Statistics of the per-record values with record-bootstrap intervals: the COV over records,
least-squares slopes, the seeded record resamples (the same for every statistic), the verdict
of an interval against the paper's side, the measures against the least variable one by the
library's paired rule (:func:`leader_rows`: :mod:`railquake_cli.reduce.paired`, whose record
draws for a seed are :class:`Bootstrap`'s), and the plain-JSON form of the results."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.reduce.bootstrap import observed_cov
from railquake_cli.reduce.paired import BETTER, TIE, WORSE, paired_cov_difference
from railquake_cli.results import CASE_DONE

N_BOOT = 1000
SEED = 20210401


def done_values(res: Any) -> NDArray[np.float64]:
    """(n_rec, n_v, n_T, n_m) measure values of done cases, NaN elsewhere."""
    v = np.array(res.measure_values, dtype=float)
    v[res.state != CASE_DONE] = np.nan
    return v


def record_cov(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """COV over the record axis (ddof 1), NaN where fewer than 2 values."""
    with np.errstate(invalid="ignore", divide="ignore"):
        n = np.sum(np.isfinite(v), axis=0)
        mean = np.nanmean(v, axis=0)
        sd = np.nanstd(v, axis=0, ddof=1)
    out = sd / mean
    out[n < 2] = np.nan
    return out


def slope(x: NDArray[np.float64], y: NDArray[np.float64], axis: int) -> NDArray[np.float64]:
    """Least-squares slope of y against x along ``axis`` (x broadcast)."""
    y = np.moveaxis(y, axis, -1)
    xm = x - x.mean()
    return np.sum(xm * (y - y.mean(axis=-1, keepdims=True)), axis=-1) / np.sum(xm * xm)


class Bootstrap:
    """Point values and percentile intervals of statistics of the per-record values, from
    ``n`` record resamples (seeded; the same resamples for every statistic)."""

    def __init__(self, values: NDArray[np.float64], n: int = N_BOOT, seed: int = SEED) -> None:
        self.values = values
        rng = np.random.default_rng(seed)
        n_rec = values.shape[0]
        self.idx = rng.integers(0, n_rec, size=(n, n_rec))

    def __call__(self, stat: Callable[..., Any], level: float = 0.90) -> dict[str, Any]:
        import warnings

        with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            point = np.asarray(stat(self.values), dtype=float)
            draws = np.array([np.asarray(stat(self.values[i]), dtype=float) for i in self.idx])
            lo = np.nanpercentile(draws, 100 * (1 - level) / 2, axis=0)
            hi = np.nanpercentile(draws, 100 * (1 + level) / 2, axis=0)
        return {"value": point, "lo": lo, "hi": hi, "draws": draws}


LEVEL = 0.90
"""The two-sided level of every interval of the reproduction."""


def leader_rows(
    values: NDArray[np.float64],
    names: Sequence[str],
    candidates: Sequence[str],
    n_boot: int = N_BOOT,
    seed: int = SEED,
    level: float = LEVEL,
) -> list[dict[str, Any]]:
    """The ``candidates`` against the least variable of them, by the library's paired rule
    (DESIGN §1.5, :func:`railquake_cli.reduce.paired.paired_cov_difference`; docs/reduce.md).

    ``values`` (n_rec, *cells, m) are the per-record values of the ``names`` (NaN: no part);
    a measure's statistic is the mean over the cells of its COV over records (NaN when a cell
    has none). The *leader* is the candidate with the smallest statistic. For each candidate,
    in order of its statistic: ``mean_cov``, ``diff`` (its statistic minus the leader's),
    ``ci90`` (the paired record bootstrap's ``level`` interval of that difference, ``n_boot``
    resamples, ``seed``), ``versus_leader`` (the rule's verdict: ``worse``, ``better``,
    ``tie within noise``, ``too few records``; ``leader`` for the leader) and ``tied``: true
    for the leader and for a tie within noise."""
    x = np.asarray(values, dtype=float)
    n_rec, n_m = x.shape[0], x.shape[-1]
    with np.errstate(invalid="ignore"):
        point = observed_cov(x.reshape(n_rec, -1)).reshape(-1, n_m).mean(axis=0)
    idx = [
        names.index(m) for m in candidates if m in names and math.isfinite(point[names.index(m)])
    ]
    if not idx:
        return []
    lead = min(idx, key=lambda i: float(point[i]))
    out = []
    for i in sorted(idx, key=lambda i: float(point[i])):
        if i == lead:
            diff, lo, hi, verdict = 0.0, 0.0, 0.0, LEADER
        else:
            diff, lo, hi, verdict = paired_cov_difference(
                x[..., i], x[..., lead], n_boot, seed, level
            )
        out.append(
            {
                "measure": names[i],
                "mean_cov": finite_or_none(point[i]),
                "diff": finite_or_none(diff),
                "ci90": [finite_or_none(lo), finite_or_none(hi)],
                "versus_leader": verdict,
                "tied": verdict in (LEADER, TIE),
            }
        )
    return out


LEADER = "leader"
"""``versus_leader`` of the leader itself in :func:`leader_rows`."""


def tie_verdict(rows: Sequence[dict[str, Any]], paper: str) -> str:
    """The verdict on "``paper`` is the best measure" from :func:`leader_rows`' rows (the
    library's verdict of the paper's measure against the leader, in the claims' words):
    ``agree`` when it is the leader (or better than it), ``tie within noise`` when tied,
    ``disagree`` when worse, ``cannot tell`` with too few records or no value."""
    row = next((r for r in rows if r["measure"] == paper), None)
    if row is None:
        return "cannot tell"
    return {LEADER: "agree", BETTER: "agree", TIE: "tie within noise", WORSE: "disagree"}.get(
        row["versus_leader"], "cannot tell"
    )


def side_verdict(lo: float, hi: float, side: str, threshold: float = 0.0) -> str:
    """``agree`` when [lo, hi] lies on the paper's side of ``threshold``, ``disagree`` when on
    the other, ``cannot tell`` when it straddles it."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "cannot tell"
    above = lo > threshold
    below = hi < threshold
    if side == ">":
        return "agree" if above else "disagree" if below else "cannot tell"
    return "agree" if below else "disagree" if above else "cannot tell"


def finite_or_none(x: Any) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def spearman(a: NDArray[np.float64], b: NDArray[np.float64]) -> float | None:
    """Spearman's rank correlation of two score vectors (NaNs dropped pairwise)."""
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 3:
        return None
    ra = np.argsort(np.argsort(a[ok])).astype(float)
    rb = np.argsort(np.argsort(b[ok])).astype(float)
    return finite_or_none(np.corrcoef(ra, rb)[0, 1])


def plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, (np.floating, float)):
        f = float(x)
        return round(f, 6) if math.isfinite(f) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.ndarray):
        return plain(x.tolist())
    return x
