"""What decides the ranking: the same reduction on subsets of the grid, on the sensitivity
studies beside the reference slices, within records (K irregularity realizations per case),
and with the censored cases put back as lower bounds."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.optimize
import scipy.stats
from numpy.typing import NDArray

from railquake_cli.errors import InputError
from railquake_cli.reduce import reduce_study
from railquake_cli.reduce.cov import noise_dominated, within_record_cov
from railquake_cli.results import CASE_CENSORED, CASE_DONE
from research.reproduction.paper import PAPER_WINNERS
from research.reproduction.stats import done_values, finite_or_none, record_cov, spearman

# ------------------------------------------------------------------------------------------
# which part of the set-up decides the ranking: the same reduction on subsets of the grid


def _subsets(res: Any) -> list[tuple[str, NDArray[np.bool_], NDArray[np.bool_]]]:
    """(label, record mask, speed mask) of the sensitivity subsets."""
    recs = res.records
    n_rec = len(recs)
    speeds = np.asarray(res.speeds_kmh, dtype=float)
    every_speed = np.ones(speeds.size, bool)
    all_recs = np.ones(n_rec, bool)
    epi = np.array([np.nan if r.distance_epicentral_km is None else r.distance_epicentral_km
                    for r in recs])  # fmt: skip
    in_range = (epi >= 10.0) & (epi <= 60.0)
    first = np.zeros(n_rec, bool)
    seen: set[Any] = set()
    for i, r in enumerate(recs):
        key = r.rsn if r.rsn is not None else r.id.rsplit("_", 1)[0]
        if key not in seen:
            seen.add(key)
            first[i] = True
    return [
        ("all 44 components, all speeds", all_recs, every_speed),
        ("speeds below 400 km/h", all_recs, speeds < 400),
        (f"epicentral distance 10–60 km, the paper's range ({int(in_range.sum())} components)",
         in_range, every_speed),
        (f"one component per recording ({int(first.sum())})", first, every_speed),
        (f"10–60 km, one component per recording, below 400 km/h "
         f"({int((in_range & first).sum())} components)", in_range & first, speeds < 400),
    ]  # fmt: skip


def subset_rankings(res: Any, n_bootstrap: int = 1000, seed: int = 0) -> list[dict[str, Any]]:
    """Per period and subset: the three measures with the smallest mean COV over speeds, each
    with its chance of ranking first (record resampling), and where the paper's measure for the
    period (:data:`PAPER_WINNERS`) ranks."""
    out: list[dict[str, Any]] = []
    for label, rec_mask, speed_mask in _subsets(res):
        if rec_mask.sum() < 3 or speed_mask.sum() < 1:
            continue
        red = reduce_study(
            res.measure_values[rec_mask][:, speed_mask],
            res.state[rec_mask][:, speed_mask],
            np.asarray(res.speeds_kmh)[speed_mask],
            res.periods_s,
            res.measures,
            res.units,
            n_bootstrap=n_bootstrap,
            seed=seed,
        )
        rk = red.ranking
        for k, t in enumerate(res.periods_s):
            order = [res.measures[i] for i in rk.order[k]]
            pb = red.bootstrap.p_best_period[k] if red.bootstrap is not None else None
            top = [
                {"measure": m, "mean_cov": finite_or_none(rk.mean_cov[k, res.measures.index(m)]),
                 "p_best": None if pb is None else finite_or_none(pb[res.measures.index(m)])}
                for m in order[:3]
            ]  # fmt: skip
            paper = PAPER_WINNERS.get(round(float(t), 1))
            out.append(
                {
                    "subset": label,
                    "period_s": float(t),
                    "top3": top,
                    "paper_measure": paper,
                    "paper_rank": None if paper is None else order.index(paper) + 1,
                    "paper_p_best": None
                    if pb is None or paper is None
                    else finite_or_none(pb[res.measures.index(paper)]),
                }
            )
    return out


# ------------------------------------------------------------------------------------------
# sensitivity studies: the same reduction on another set-up, beside the reference slices


def _period_ranking(
    res: Any, rec_mask: NDArray[np.bool_], speeds: Sequence[float], period_s: float,
    n_bootstrap: int, seed: int,
) -> dict[str, Any]:  # fmt: skip
    """Mean COV over ``speeds`` per measure at one period, order, chance of ranking first."""
    j = [int(np.flatnonzero(np.isclose(res.speeds_kmh, v))[0]) for v in speeds]
    k = int(np.flatnonzero(np.isclose(res.periods_s, period_s))[0])
    red = reduce_study(
        res.measure_values[rec_mask][:, j][:, :, [k]],
        res.state[rec_mask][:, j][:, :, [k]],
        np.asarray(speeds, dtype=float),
        [period_s],
        res.measures,
        res.units,
        n_bootstrap=n_bootstrap,
        seed=seed,
    )
    rk = red.ranking
    pb = red.bootstrap.p_best_period[0] if red.bootstrap is not None else None
    return {
        "mean_cov": np.asarray(rk.mean_cov[0], dtype=float),
        "order": [res.measures[i] for i in rk.order[0]],
        "p_best": None if pb is None else np.asarray(pb, dtype=float),
    }


def sensitivity_comparison(
    ref: Any, alt: Any, label: str, n_bootstrap: int = 1000, seed: int = 0
) -> list[dict[str, Any]]:
    """Per period that both hold: the ranking of the reference slices and of the sensitivity
    study ``alt`` on the same speeds (and, where ``alt``'s records are among the reference's,
    the same records), the rank correlation of the two orders of the 15 mean COVs, the mean
    COV over the measures, where the paper's measure ranks in each, and — for the same records
    — the per-case ratio of the limits (alt / reference) over the cases done in both."""
    speeds = [float(v) for v in alt.speeds_kmh if np.any(np.isclose(ref.speeds_kmh, v))]
    same_records = set(alt.record_ids) <= set(ref.record_ids)
    ref_mask = (
        np.array([r in set(alt.record_ids) for r in ref.record_ids])
        if same_records
        else np.ones(len(ref.record_ids), bool)
    )
    alt_mask = np.ones(len(alt.record_ids), bool)
    rows: list[dict[str, Any]] = []
    for t in alt.periods_s:
        if not np.any(np.isclose(ref.periods_s, t)) or not speeds:
            continue
        a = _period_ranking(ref, ref_mask, speeds, float(t), n_bootstrap, seed)
        b = _period_ranking(alt, alt_mask, speeds, float(t), n_bootstrap, seed)
        paper = PAPER_WINNERS.get(round(float(t), 1))

        def top(r: dict[str, Any]) -> list[dict[str, Any]]:
            return [
                {"measure": m, "mean_cov": finite_or_none(r["mean_cov"][ref.measures.index(m)]),
                 "p_best": None if r["p_best"] is None
                 else finite_or_none(r["p_best"][ref.measures.index(m)])}
                for m in r["order"][:3]
            ]  # fmt: skip

        row: dict[str, Any] = {
            "sensitivity": label,
            "period_s": float(t),
            "speeds_kmh": speeds,
            "records": int(alt_mask.sum()),
            "reference_records": int(ref_mask.sum()),
            "reference_top3": top(a),
            "top3": top(b),
            "rank_correlation": spearman(a["mean_cov"], b["mean_cov"]),
            "reference_mean_cov": finite_or_none(np.nanmean(a["mean_cov"])),
            "mean_cov": finite_or_none(np.nanmean(b["mean_cov"])),
            # every measure's mean COV over the shared speeds (the sensitivity figure's lines)
            "reference_mean_covs": {
                m: finite_or_none(a["mean_cov"][i]) for i, m in enumerate(ref.measures)
            },
            "mean_covs": {m: finite_or_none(b["mean_cov"][i]) for i, m in enumerate(ref.measures)},
            "paper_measure": paper,
            "reference_paper_rank": None if paper is None else a["order"].index(paper) + 1,
            "paper_rank": None if paper is None else b["order"].index(paper) + 1,
            "limit_ratio": None,
        }
        if same_records:
            k_ref = int(np.flatnonzero(np.isclose(ref.periods_s, t))[0])
            k_alt = int(np.flatnonzero(np.isclose(alt.periods_s, t))[0])
            ratios = []
            for i, rid in enumerate(alt.record_ids):
                i_ref = ref.record_ids.index(rid)
                for v in speeds:
                    ja = int(np.flatnonzero(np.isclose(alt.speeds_kmh, v))[0])
                    jr = int(np.flatnonzero(np.isclose(ref.speeds_kmh, v))[0])
                    if (alt.state[i, ja, k_alt] == CASE_DONE
                            and ref.state[i_ref, jr, k_ref] == CASE_DONE):  # fmt: skip
                        x, y = alt.limit_pga_g[i, ja, k_alt], ref.limit_pga_g[i_ref, jr, k_ref]
                        if y > 0:
                            ratios.append(x / y)
            if ratios:
                q = np.quantile(ratios, [0.05, 0.5, 0.95])
                row["limit_ratio"] = {"cases": len(ratios), "q05": finite_or_none(q[0]),
                                      "median": finite_or_none(q[1]), "q95": finite_or_none(q[2])}  # fmt: skip
        rows.append(row)
    return rows


# ------------------------------------------------------------------------------------------
# the within-record noise: K irregularity realizations per case


def realization_noise(res: Any, n_bootstrap: int = 1000, seed: int = 0) -> list[dict[str, Any]]:
    """Per period of a study with K > 1 realizations (the cases hold each record's median
    realization): the three measures with the smallest between-record COV (mean over speeds)
    with their chance of ranking first, the mean within-record COV over the realizations of
    the same measures and of all 15, and the measures whose between-record COV does not exceed
    their within-record COV at some speed (``rq rank``'s *noise dominated*)."""
    if res.realizations <= 1 or res.realization_measures is None:
        raise InputError(f"{res.path}: not a study with realizations (K > 1)")
    wc = within_record_cov(res.realization_measures, res.realization_state)  # (n_v, n_T, n_m)
    between = record_cov(done_values(res))  # (n_v, n_T, n_m)
    mask = np.ones(len(res.record_ids), bool)
    rows = []
    for k, t in enumerate(res.periods_s):
        r = _period_ranking(res, mask, [float(v) for v in res.speeds_kmh], float(t),
                            n_bootstrap, seed)  # fmt: skip
        within = np.nanmean(wc[:, k, :], axis=0)
        at_some_speed = np.any(noise_dominated(between[:, k, :], wc[:, k, :]), axis=0)
        noisy = [m for i, m in enumerate(res.measures) if at_some_speed[i]]
        rows.append(
            {
                "period_s": float(t),
                "speeds_kmh": [float(v) for v in res.speeds_kmh],
                "records": len(res.record_ids),
                "realizations": int(res.realizations),
                "top3": [
                    {
                        "measure": m,
                        "between_cov": finite_or_none(r["mean_cov"][res.measures.index(m)]),
                        "within_cov": finite_or_none(within[res.measures.index(m)]),
                        "p_best": None
                        if r["p_best"] is None
                        else finite_or_none(r["p_best"][res.measures.index(m)]),
                    }
                    for m in r["order"][:3]
                ],  # fmt: skip
                "mean_between_cov": finite_or_none(np.nanmean(r["mean_cov"])),
                "mean_within_cov": finite_or_none(np.nanmean(within)),
                "noise_dominated": noisy,
            }
        )
    return rows


# ------------------------------------------------------------------------------------------
# censoring: the cases safe at the search bound, left out of the COVs, put back as lower bounds


def censored_lognormal(
    observed: NDArray[np.float64], lower_bounds: NDArray[np.float64]
) -> tuple[float, float] | None:
    """Maximum-likelihood (μ, σ) of a log-normal sample of which ``observed`` are values and
    ``lower_bounds`` right-censored observations (the value is above the bound): the Tobit
    likelihood Σ log φ((ln x − μ)/σ)/σ + Σ log(1 − Φ((ln c − μ)/σ)). Without censored values it
    is the sample mean and the ddof-0 standard deviation of ln x, exactly. None with fewer than
    two observed values or non-positive ones."""
    xo = np.asarray(observed, dtype=float)
    co = np.asarray(lower_bounds, dtype=float)
    if xo.size < 2 or not (np.all(xo > 0) and np.all(co > 0)):
        return None
    x, c = np.log(xo), np.log(co)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(c))):
        return None
    mu0, sd0 = float(np.mean(x)), float(np.std(x))
    if c.size == 0 or sd0 == 0.0:
        return mu0, sd0

    def nll(p: NDArray[np.float64]) -> float:
        mu, ls = p
        s = math.exp(ls)
        return -float(
            np.sum(scipy.stats.norm.logpdf(x, mu, s)) + np.sum(scipy.stats.norm.logsf(c, mu, s))
        )

    fit = scipy.optimize.minimize(nll, [mu0, math.log(sd0)], method="Nelder-Mead",
                                  options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 4000})  # fmt: skip
    return float(fit.x[0]), float(math.exp(fit.x[1]))


def lognormal_cov(sigma: float) -> float:
    return math.sqrt(math.expm1(sigma * sigma))


def censoring_sensitivity(res: Any) -> list[dict[str, Any]]:
    """Per period with censored cases (safe at the search bound, left out of the COVs): each
    measure's log-normal COV √(exp σ² − 1), mean over the speeds, once from the cases with a
    limit only and once with the censored cases put back as lower bounds (their measures at the
    bound: every measure grows with the amplitude, so the limit state's is larger) through
    :func:`censored_lognormal`; the two orders' top three, rank correlation and the paper
    measure's rank. The same log-normal model on both sides, so the difference is the
    censoring's."""
    v = np.asarray(res.measure_values, dtype=float)
    out: list[dict[str, Any]] = []
    for k, t in enumerate(res.periods_s):
        cens = res.state[:, :, k] == CASE_CENSORED
        if not cens.any():
            continue
        done = res.state[:, :, k] == CASE_DONE
        both = np.full((len(res.speeds_kmh), len(res.measures), 2), np.nan)
        for j in range(len(res.speeds_kmh)):
            for m in range(len(res.measures)):
                x = v[done[:, j], j, k, m]
                x = x[np.isfinite(x) & (x > 0)]
                c = v[cens[:, j], j, k, m]
                c = c[np.isfinite(c) & (c > 0)]
                for col, bounds in ((0, c[:0]), (1, c)):
                    fit = censored_lognormal(x, bounds)
                    if fit is not None:
                        both[j, m, col] = lognormal_cov(fit[1])
        mean = np.nanmean(both, axis=0)  # (measures, 2)
        orders = [
            [res.measures[i] for i in np.argsort(mean[:, col], kind="stable")] for col in (0, 1)
        ]
        paper = PAPER_WINNERS.get(round(float(t), 1))
        out.append(
            {
                "period_s": float(t),
                "censored": int(cens.sum()),
                "cases_with_limit": int(done.sum()),
                "censored_by_speed": {
                    f"{s:g}": int(cens[:, j].sum()) for j, s in enumerate(res.speeds_kmh)
                },
                "lognormal_cov_limits_only": {
                    m: finite_or_none(mean[i, 0]) for i, m in enumerate(res.measures)
                },
                "lognormal_cov_with_censored": {
                    m: finite_or_none(mean[i, 1]) for i, m in enumerate(res.measures)
                },
                "top3_limits_only": orders[0][:3],
                "top3_with_censored": orders[1][:3],
                "rank_correlation": spearman(mean[:, 0], mean[:, 1]),
                "paper_measure": paper,
                "paper_rank_limits_only": None if paper is None else orders[0].index(paper) + 1,
                "paper_rank_with_censored": None if paper is None else orders[1].index(paper) + 1,
            }
        )
    return out
