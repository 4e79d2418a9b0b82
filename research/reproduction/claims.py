"""The paper's claims (its Sections 4–5 and numbered conclusions), each a statistic computed on
the merged table with a 90 % record-bootstrap interval and a verdict (see the package's
docstring); the same claims on a second record sample beside the reference grid's."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.results import CASE_UNSAFE_AT_ZERO
from research.reproduction.paper import PAPER_BANDS, PAPER_MEASURES, PAPER_WINNERS, SPECTRAL
from research.reproduction.stats import (
    N_BOOT,
    SEED,
    Bootstrap,
    done_values,
    finite_or_none,
    leader_rows,
    record_cov,
    side_verdict,
    slope,
    tie_verdict,
)


def _claim_row(
    cid: str,
    claim: str,
    statistic: str,
    b: dict[str, Any] | None,
    verdict: str,
    note: str = "",
    **extra: Any,
) -> dict[str, Any]:
    """One row of the claims table: the statistic's value and 90 % interval from the bootstrap
    result ``b`` (none: not computed), the verdict, a note and any extra fields."""
    row: dict[str, Any] = {"id": cid, "claim": claim, "statistic": statistic}
    if b is not None:
        row.update(
            value=finite_or_none(b["value"]),
            ci90=[finite_or_none(b["lo"]), finite_or_none(b["hi"])],
        )
    row["verdict"] = verdict
    if note:
        row["note"] = note
    row.update(extra)
    return row


RANKING_STATISTIC = (
    "mean COV of the paper's measure minus that of rq's least variable of the 15, over the "
    "speeds; paired record bootstrap"
)


def ranking_claim(
    v: NDArray[np.float64],
    speeds: NDArray[np.float64],
    ks: NDArray[np.int64],
    names: Sequence[str],
    paper: str,
    n_boot: int = N_BOOT,
    seed: int = SEED,
) -> dict[str, Any]:
    """A claim "``paper`` is the best measure" at the periods ``ks`` of the per-record values
    ``v`` (rec, speed, period, measure): the mean COV of each of the paper's 15 over all speeds
    and those periods, and the library's paired rule (:func:`~.stats.leader_rows`) on the
    difference of the paper's measure to rq's leader: its 90 % interval (``value``,
    ``ci90``), the verdict (:func:`~.stats.tie_verdict`), the measures tied within noise with
    the leader, and the same difference over the speeds below 400 km/h (the train's hunting
    speed) where the grid has both."""

    def leaders(sel: NDArray[np.bool_]) -> list[dict[str, Any]]:
        return leader_rows(v[:, sel][:, :, ks, :], names, PAPER_MEASURES, n_boot, seed)

    every = np.ones(speeds.size, bool)
    rows = leaders(every)
    if not rows:  # no measure has a COV at these periods (too few limits)
        return {"value": None, "ci90": None, "verdict": "cannot tell", "rq_best": None}
    paper_row = next((r for r in rows if r["measure"] == paper), None)
    best = rows[0]
    out: dict[str, Any] = {
        "value": None if paper_row is None else paper_row["diff"],
        "ci90": None if paper_row is None else paper_row["ci90"],
        "verdict": tie_verdict(rows, paper),
        "rq_best": best["measure"],
        "rq_best_cov": best["mean_cov"],
        "paper_cov": None if paper_row is None else paper_row["mean_cov"],
        "paper_rank": None if paper_row is None else rows.index(paper_row) + 1,
        "tied_with_best": [
            {k: r[k] for k in ("measure", "diff", "ci90")} for r in rows[1:] if r["tied"]
        ],
    }
    sel = speeds < 400
    if 0 < np.count_nonzero(sel) < speeds.size:
        low = leaders(sel)
        low_paper = next((r for r in low if r["measure"] == paper), None)
        out["below_400"] = {
            "rq_best": low[0]["measure"],
            "value": None if low_paper is None else low_paper["diff"],
            "ci90": None if low_paper is None else low_paper["ci90"],
            "verdict": tie_verdict(low, paper),
        }
    return out


def claims(res: Any, n_boot: int = N_BOOT, seed: int = SEED) -> list[dict[str, Any]]:
    """Every quantitative or qualitative claim of the paper, rq's statistic for it with a 90 %
    record-bootstrap interval, and the verdict (see the module docstring)."""
    v = done_values(res)
    boot = Bootstrap(v, n_boot, seed)
    speeds = np.asarray(res.speeds_kmh, dtype=float)
    periods = np.round(np.asarray(res.periods_s, dtype=float), 6)
    names = list(res.measures)
    m_idx = {m: i for i, m in enumerate(names)}
    the_15 = np.array([m_idx[m] for m in PAPER_MEASURES if m in m_idx])
    have = set(periods.tolist())
    out: list[dict[str, Any]] = []

    def add(*args: Any, **kwargs: Any) -> None:
        out.append(_claim_row(*args, **kwargs))

    def need(ps: Sequence[float]) -> list[float]:
        return [p for p in ps if round(p, 6) not in have]

    def pk(ps: Sequence[float]) -> NDArray[np.int64]:
        return np.array([int(np.nonzero(periods == round(p, 6))[0][0]) for p in ps])

    # C1: dispersion grows with speed — mean over measures and periods of d COV / d speed
    if speeds.size >= 2:
        x = speeds / 100.0

        def c1(w: NDArray[np.float64]) -> float:
            c = record_cov(w)  # (v, T, m)
            return float(np.nanmean(slope(x, c, axis=0)))

        b = boot(c1)
        per_m = slope(x, record_cov(v), axis=0)  # (T, m)
        frac_up = float(np.nanmean(per_m > 0))
        add("C1", "COV grows with train speed (conclusion 1)",
            "mean slope of COV over speed [per 100 km/h], all measures and periods", b,
            side_verdict(float(b["lo"]), float(b["hi"]), ">"),
            f"{100 * frac_up:.0f} % of the (measure, period) slopes are positive")  # fmt: skip
        sel = speeds < 400
        if speeds.size > np.count_nonzero(sel) >= 2:
            # without the top speed, where the train comes close to Q/P = 0.8 on the quiet
            # track (docs/reproduction.md): is the growth the earthquake's or the track's?
            xs = x[sel]
            b = boot(lambda w: float(np.nanmean(slope(xs, record_cov(w[:, sel]), axis=0))))
            unsafe = int(np.count_nonzero(np.asarray(res.state)[:, ~sel] == CASE_UNSAFE_AT_ZERO))
            add("C1b", "COV grows with train speed, below 400 km/h",
                "the same slope over the speeds below 400 km/h", b,
                side_verdict(float(b["lo"]), float(b["hi"]), ">"),
                "at 400 km/h the train nears or exceeds Q/P = 0.8 without earthquake" if unsafe
                else "no case at 400 km/h is unsafe at zero: the claim without the top speed")  # fmt: skip
    # C2: most COVs > 0.25, many > 0.5, some > 1.0
    b = boot(lambda w: float(np.nanmean(record_cov(w) > 0.25)))
    add("C2a", "most COVs are greater than 0.25 (Section 4, conclusion 1)",
        "fraction of the COVs (measure × speed × period) above 0.25", b,
        side_verdict(float(b["lo"]), float(b["hi"]), ">", 0.5))  # fmt: skip
    b = boot(lambda w: float(np.nanmean(record_cov(w) > 0.5)))
    add("C2b", "many COVs are greater than 0.5, some above 1.0",
        "fraction of the COVs above 0.5", b,
        "agree" if float(b["lo"]) > 0.1 else "disagree" if float(b["hi"]) < 0.1 else "cannot tell",
        "'many' read as more than 10 %; largest COV "
        f"{np.nanmax(record_cov(v)):.2f}")  # fmt: skip
    # C6: the paper's bands (Eq. 8), C7: its per-period winners (Figure 8): the library's paired
    # rule on COV(the paper's measure) − COV(rq's least variable of the 15), the mean COV over
    # all speeds (and the band's periods), as the ranking is made
    grid = (0.1, 0.3, 0.5, 0.7, 0.9, 1.1, 1.3, 1.5, 1.7, 1.9)
    for lo_p, hi_p, paper in PAPER_BANDS:
        band = [p for p in grid if lo_p <= p <= hi_p]
        cid = f"C6 {lo_p:g}–{hi_p:g} s"
        claim = f"{paper} is the best measure for {lo_p:g}–{hi_p:g} s (Eq. 8, conclusion 3)"
        got = [p for p in band if round(p, 6) in have]
        if not got:
            add(cid, claim, RANKING_STATISTIC, None, "not run yet",
                f"needs T1 = {', '.join(f'{p:g}' for p in band)} s")  # fmt: skip
            continue
        row = ranking_claim(v, speeds, pk(got), names, paper, n_boot, seed)
        missing = need(band)
        verdict = row.pop("verdict")
        add(cid, claim, RANKING_STATISTIC + " (speeds × the band's periods)", None,
            verdict if not missing else verdict + " (partial)",
            ("periods not run yet: " + ", ".join(f"{p:g}" for p in missing)) if missing else "",
            **row)  # fmt: skip
    for p in grid:
        paper = PAPER_WINNERS[p]
        cid = f"C7 {p:g} s"
        claim = f"{paper} ranks first at T1 = {p:g} s (Figure 8)"
        if round(p, 6) not in have:
            add(cid, claim, RANKING_STATISTIC, None, "not run yet")
            continue
        row = ranking_claim(v, speeds, pk([p]), names, paper, n_boot, seed)
        verdict = row.pop("verdict")
        add(cid, claim, RANKING_STATISTIC, None, verdict, **row)
    # C3b: HI's COV increases beyond 0.5 s
    ps = [p for p in (0.5, 0.7, 0.9, 1.1, 1.3, 1.5, 1.7, 1.9) if round(p, 6) in have]
    if len(ps) >= 2:
        ks = pk(ps)
        x = np.array(ps)
        b = boot(
            lambda w: float(slope(x, np.nanmean(record_cov(w)[:, ks, m_idx["HI"]], axis=0), 0))
        )
        add("C3", "HI's COV increases with the period beyond 0.5 s (conclusion 2)",
            "slope of HI's mean COV over periods ≥ 0.5 s [per s]", b,
            side_verdict(float(b["lo"]), float(b["hi"]), ">"),
            "periods: " + ", ".join(f"{p:g}" for p in ps))  # fmt: skip
    else:
        add(
            "C3",
            "HI's COV increases with the period beyond 0.5 s (conclusion 2)",
            "slope of HI's mean COV over periods ≥ 0.5 s",
            None,
            "not run yet",
        )
    # C4: spectrum measures except PSA: COV decreases with period
    ps = sorted(have)
    if len(ps) >= 2:
        x = np.array(ps)
        ks = pk(ps)
        for m in SPECTRAL:
            mi = m_idx[m]
            b = boot(lambda w, mi=mi: float(slope(x, np.nanmean(record_cov(w)[:, ks, mi], 0), 0)))
            side = ">" if m == "PSA" else "<"
            add(f"C4 {m}", f"{m}'s COV {'does not decrease' if m == 'PSA' else 'decreases'} "
                "with the period (conclusion 2)", f"slope of {m}'s mean COV over the periods "
                "run [per s]", b, side_verdict(float(b["lo"]), float(b["hi"]), side))  # fmt: skip
    # C5: SvT1 and PSD among the least variable at medium/long periods (T ≥ 0.7 s)
    ps = [p for p in (0.7, 0.9, 1.1, 1.3, 1.5, 1.7, 1.9) if round(p, 6) in have]
    for m in ("SvT1", "PSD"):
        cid = f"C5 {m}"
        claim = f"{m} has small variability in medium and long-period bridges (conclusion 2)"
        if not ps:
            add(cid, claim, "rank of the mean COV over T ≥ 0.7 s", None, "not run yet")
            continue
        ks = pk(ps)
        mi = m_idx[m]

        def rank(w: NDArray[np.float64], ks: NDArray[np.int64] = ks, mi: int = mi) -> float:
            c = np.nanmean(record_cov(w)[:, ks, :], axis=(0, 1))
            return float(1 + np.sum(c[the_15] < c[mi]))  # among the paper's 15 only

        b = boot(rank)
        add(cid, claim, f"{m}'s rank among the 15 by mean COV over T1 ≥ 0.7 s (1 = best)", b,
            "agree" if float(b["hi"]) <= 5 else "disagree" if float(b["lo"]) > 5 else
            "cannot tell", "'small' read as among the best five; periods: "
            + ", ".join(f"{p:g}" for p in ps))  # fmt: skip
    # C8–C11: the limits (the paper's limit: the minimum over records; the median beside it)
    out.extend(_limit_claims(v, speeds, periods, m_idx, boot))
    return out


def _limit_claims(
    v: NDArray[np.float64],
    speeds: NDArray[np.float64],
    periods: NDArray[np.float64],
    m_idx: dict[str, int],
    boot: Bootstrap,
) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    have = set(periods.tolist())

    def ks(ps: Sequence[float]) -> NDArray[np.int64]:
        return np.array([int(np.nonzero(periods == round(p, 6))[0][0]) for p in ps])

    x_v = speeds / 100.0
    hi_ps = [p for p in (0.1, 0.3, 0.5) if round(p, 6) in have]
    mi = m_idx["HI"]
    for kind, fn in (("minimum", np.nanmin), ("median", np.nanmedian)):
        if hi_ps:
            k = ks(hi_ps)
            b = boot(lambda w, k=k, fn=fn: float(np.nanmean(slope(
                x_v, np.log(fn(w[:, :, k, mi], axis=0)), 0))))  # fmt: skip
            out.append(_claim_row(f"C8 HI speed ({kind})",
                           "HI's limit decreases with train speed (conclusion 4)",
                           f"slope of log({kind} HI limit over records) over speed, per 100 km/h, "
                           "mean over T1 in 0.1–0.5 s", b,
                           side_verdict(float(b["lo"]), float(b["hi"]), "<")))  # fmt: skip
        if len(hi_ps) >= 2:
            k = ks(hi_ps)
            x = np.array(hi_ps)
            b = boot(lambda w, k=k, x=x, fn=fn: float(np.nanmean(slope(
                x, np.log(fn(w[:, :, k, mi], axis=0)), 1))))  # fmt: skip
            out.append(_claim_row(f"C8 HI period ({kind})",
                           "HI's limit increases with the period in 0.1–0.5 s (conclusion 4)",
                           f"slope of log({kind} HI limit) over period [per s], mean over speeds",
                           b, side_verdict(float(b["lo"]), float(b["hi"]), ">"),
                           "periods: " + ", ".join(f"{p:g}" for p in hi_ps)))  # fmt: skip
        else:
            out.append(_claim_row(f"C8 HI period ({kind})",
                           "HI's limit increases with the period in 0.1–0.5 s (conclusion 4)",
                           "slope over period", None, "not run yet"))  # fmt: skip
        # PSD: rises with the period to 1.1 s, then falls: the period of the largest limit over
        # 0.5–1.9 s must lie in 0.9–1.3 s (a peak at 1.3 s counts only when a longer period
        # was run and is below it, which the argmax over the whole range ensures)
        band = (0.5, 0.7, 0.9, 1.1, 1.3)
        psd_ps = [p for p in (*band, 1.5, 1.7, 1.9) if round(p, 6) in have]
        mp = m_idx["PSD"]
        n_band = sum(p in band for p in psd_ps)
        if n_band >= 3 and max(psd_ps) > 1.3:
            k = ks(psd_ps)
            x_p = np.array(psd_ps)
            b = boot(lambda w, k=k, fn=fn, x_p=x_p, mp=mp: float(np.nanmedian(x_p[
                np.argmax(fn(w[:, :, k, mp], axis=0), axis=1)])))  # fmt: skip
            missing = [p for p in band if p not in psd_ps]
            verdict = ("agree" if float(b["lo"]) >= 0.9 and float(b["hi"]) <= 1.3 else
                       "disagree" if float(b["hi"]) < 0.9 or float(b["lo"]) > 1.3 else
                       "cannot tell")  # fmt: skip
            out.append(_claim_row(f"C9 PSD ({kind})",
                           "PSD's limit rises with the period to 1.1 s, then falls (Section 5)",
                           f"period of the largest {kind} PSD limit over T1 = 0.5–1.9 s, median "
                           "over speeds [s] (the paper's: 1.1 s)", b,
                           verdict + (" (partial)" if missing else ""),
                           ("periods not run yet: " + ", ".join(f"{p:g}" for p in missing))
                           if missing else ""))  # fmt: skip
        else:
            out.append(_claim_row(f"C9 PSD ({kind})",
                           "PSD's limit rises with the period to 1.1 s, then falls (Section 5)",
                           "period of the largest PSD limit", None, "not run yet",
                           "needs ≥ 3 of T1 = 0.5–1.3 s and one above"))  # fmt: skip
        # PD: independent of speed above 1.7 s (speeds below 400 km/h)
        pd_ps = [p for p in (1.7, 1.9) if round(p, 6) in have]
        md = m_idx["PD"]
        sel = speeds < 400
        if pd_ps and np.count_nonzero(sel) >= 2:
            k = ks(pd_ps)
            b = boot(lambda w, k=k, fn=fn, sel=sel, md=md: float(np.nanmean(
                np.nanstd(fn(w[:, sel][:, :, k, md], axis=0), axis=0, ddof=1)
                / np.nanmean(fn(w[:, sel][:, :, k, md], axis=0), axis=0))))  # fmt: skip
            out.append(_claim_row(f"C10 PD ({kind})",
                           "PD's limit is independent of speed above 1.7 s, below 400 km/h "
                           "(Section 5)", f"COV over speeds 100–350 km/h of the {kind} PD limit, "
                           "mean over T1 ≥ 1.7 s", b,
                           "agree" if float(b["hi"]) < 0.10 else "disagree"
                           if float(b["lo"]) > 0.10 else "cannot tell",
                           "'independent' read as varying by less than 10 % (COV) over speeds"))  # fmt: skip
        else:
            out.append(_claim_row(f"C10 PD ({kind})",
                           "PD's limit is independent of speed above 1.7 s (Section 5)",
                           "COV over speeds of the PD limit", None, "not run yet"))  # fmt: skip
    return out


# ------------------------------------------------------------------------------------------
# the claims on a second record sample (the near-field set), beside the far-field grid's on
# the same speeds


def _subgrid(res: Any, speeds: Sequence[float], periods: Sequence[float]) -> Any:
    """What :func:`claims` reads of ``res`` (values, states, axes), at ``speeds`` × ``periods``
    only (each present in ``res``)."""
    from types import SimpleNamespace

    j = [int(np.flatnonzero(np.isclose(res.speeds_kmh, v))[0]) for v in speeds]
    k = [int(np.flatnonzero(np.isclose(res.periods_s, t))[0]) for t in periods]
    return SimpleNamespace(
        measure_values=np.asarray(res.measure_values)[:, j][:, :, k],
        state=np.asarray(res.state)[:, j][:, :, k],
        speeds_kmh=np.asarray(res.speeds_kmh, dtype=float)[j],
        periods_s=np.asarray(res.periods_s, dtype=float)[k],
        measures=tuple(res.measures),
    )


def second_sample_claims(
    ref: Any, alt: Any, n_boot: int = N_BOOT, seed: int = SEED
) -> list[dict[str, Any]]:
    """Every claim of :func:`claims` computed twice on the speeds both hold: on the reference
    grid (``ref``, restricted to ``alt``'s speeds, so the two statistics answer the same
    question) and on the second record sample ``alt`` (its own records, the same periods);
    one row per claim both produce, in :func:`claims` order, with ``same_verdict``."""
    speeds = [float(v) for v in alt.speeds_kmh if np.any(np.isclose(ref.speeds_kmh, v))]
    periods = [float(t) for t in alt.periods_s if np.any(np.isclose(ref.periods_s, t))]
    if not speeds or not periods:
        return []
    a = claims(_subgrid(ref, speeds, periods), n_boot, seed)
    b = {c["id"]: c for c in claims(_subgrid(alt, speeds, periods), n_boot, seed)}

    def part(c: dict[str, Any]) -> dict[str, Any]:
        return {k: c.get(k) for k in ("value", "ci90", "verdict", "rq_best")}

    rows = []
    for c in a:
        if c["id"] not in b or c["verdict"] == b[c["id"]]["verdict"] == "not run yet":
            continue
        rows.append({
            "id": c["id"], "claim": c["claim"], "statistic": c["statistic"],
            "speeds_kmh": speeds, "periods_s": periods,
            "reference": part(c), "sample": part(b[c["id"]]),
            "same_verdict": c["verdict"] == b[c["id"]]["verdict"],
        })  # fmt: skip
    return rows


# ------------------------------------------------------------------------------------------
# rq's own leaders: which of the paper's 15 tie within noise with the least variable one, per
# period and over each of `rq rank`'s recommended bands


def leaders(
    res: Any, bands: Sequence[dict[str, Any]] = (), n_boot: int = N_BOOT, seed: int = SEED
) -> dict[str, Any]:
    """Per period of ``res`` and per recommended band (``bands``: ``rq rank``'s, each with
    ``from_s``, ``to_s``, ``measure``, ``periods_s``), the paper's 15 by mean COV over the speeds
    (and the band's periods), the least variable first, and those tied with it within noise —
    the library's paired rule, as in :func:`ranking_claim` (the same resamples as
    :func:`claims`: the numbers are the claims table's); over all speeds, as the ranking and the
    claims are made, and over the speeds below 400 km/h beside it. A band's ``recommended`` are
    the measures tied with the period's leader at every period of the band (the ranking is made
    per period; pooled over the band's periods, the band's mean COV, a small but consistent
    edge can be told from zero where no single period tells it: both are given); where no
    measure is, those tied on the band's mean COV."""
    v = done_values(res)
    names = list(res.measures)
    speeds = np.asarray(res.speeds_kmh, dtype=float)
    periods = np.round(np.asarray(res.periods_s, dtype=float), 6)
    selections = [("all speeds", np.ones(speeds.size, bool))]
    if 0 < np.count_nonzero(speeds < 400) < speeds.size:
        selections.append(("below 400 km/h", speeds < 400))

    def rows(ks: NDArray[np.int64], paper: str | None = None) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for label, sel in selections:
            r = leader_rows(v[:, sel][:, :, ks, :], names, PAPER_MEASURES, n_boot, seed)
            out[label] = {
                "leader": r[0]["measure"] if r else None,
                "tied": [x for x in r if x["tied"]],
                "order": [x["measure"] for x in r],
            }
            if paper is not None:
                out[label]["paper"] = next((x for x in r if x["measure"] == paper), None)
        return out

    per_period = []
    for k, t in enumerate(periods):
        paper = PAPER_WINNERS.get(round(float(t), 1))
        per_period.append({"period_s": float(t), "paper_measure": paper,
                           **rows(np.array([k]), paper)})  # fmt: skip
    per_band = []
    for b in bands:
        ks = np.array([int(np.flatnonzero(np.isclose(periods, p))[0]) for p in b["periods_s"]])
        r = rows(ks)
        # tied with the period's leader at every period of the band (all speeds), in the
        # order of the band's mean COV
        sets = [{x["measure"] for x in per_period[k]["all speeds"]["tied"]} for k in ks]
        every = [m for m in r["all speeds"]["order"] if all(m in t for t in sets)]
        some = {m: sum(m in t for t in sets) for m in r["all speeds"]["order"]}
        some = {m: n for m, n in some.items() if 0 < n < len(sets)}
        per_band.append({
            "from_s": b["from_s"], "to_s": b["to_s"], "periods_s": list(b["periods_s"]),
            "rq_rank_measure": b["measure"], **r,
            "tied_at_every_period": every,
            "tied_at_some_periods": some,
            "recommended": every or [x["measure"] for x in r["all speeds"]["tied"]],
        })  # fmt: skip
    return {
        "speeds": [label for label, _ in selections],
        "rule": "tied with the leader when the 90 % percentile interval of the paired record "
        f"bootstrap ({n_boot} resamples, seed {seed}) of the mean-COV difference, with the "
        "small-sample expansion, holds zero (railquake_cli.reduce.paired, docs/reduce.md)",
        "measures": list(PAPER_MEASURES),
        "periods": per_period,
        "bands": per_band,
    }
