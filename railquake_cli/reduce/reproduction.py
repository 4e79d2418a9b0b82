"""The reproduction of the reference study (Liu et al. 2021) from ``rq``'s results (issue 13).

The reference grid (``configs/reference.yaml``: 44 far-field components × 7 speeds × 10 periods)
takes longer than one working session on a 2-core machine, so ``make reproduce`` runs it in
*period slices*, one study per bridge period (the cases are independent: a case's result does
not depend on which other cases its study holds), exports each finished slice with
``rq export --csv`` into ``docs/reproduction/cases/T<period>/`` (the per-case table: limits,
the 15 measures at each limit state, states, record metadata), and reduces whatever slices are
there. The reduced results quoted by docs/reproduction.md are computed here from those tables:

- :func:`read_slices` merges the exported slices into one :class:`StudyResults` (the arrays the
  reductions read; no histories or track records);
- :func:`reduce_reproduction` writes the COV table with record-bootstrap intervals, the ranking
  with ties and chances of ranking first, the recommended bands, the limit tables (the paper's
  minimum over records and the median), the claims table and the figures.

Each claim of the paper (its Sections 4–5 and numbered conclusions) is a statistic computed on
the merged table, with a 90 % percentile interval from resampling the records (the same
resamples for every claim, seeded), and a verdict: ``agree`` when the interval lies on the
paper's side, ``disagree`` when it lies on the other, ``cannot tell`` when it straddles, or
``not run yet`` when the periods the claim needs have no slice yet.
"""

from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import InputError

PERIOD_ORDER = (0.3, 0.9, 1.5, 0.1, 1.9, 0.5, 1.3, 0.7, 1.1, 1.7)
"""The order ``make reproduce`` runs the slices in: one period per band of the paper first."""

PAPER_BANDS = ((0.1, 0.5, "HI"), (0.5, 1.3, "PSD"), (1.3, 1.9, "PD"))
"""The paper's Eq. (8)."""

PAPER_WINNERS = {0.1: "HI", 0.3: "HI", 0.5: "HI", 0.7: "PD", 0.9: "PSD", 1.1: "PSD"}
PAPER_WINNERS.update({1.3: "PD", 1.5: "PD", 1.7: "PD", 1.9: "PD"})
"""The per-period best measure the paper's Section 4 and Figure 8 name."""

PAPER_BINS = ((5.0, 6.5, 8.0), (10.0, 30.0, 60.0))
"""The paper's cloud-chart bins: magnitude and epicentral distance [km] edges (Section 3)."""

SPECTRAL = ("SaT1", "SvT1", "SdT1", "PSA", "PSV", "PSD")
"""The response-spectrum measures of the paper's "spectrum type" remark."""

N_BOOT = 1000
SEED = 20210401


def slice_name(period_s: float) -> str:
    return f"T{period_s:.1f}"


def slice_study_text(reference_text: str, period_s: float) -> str:
    """``configs/reference.yaml`` with its periods replaced by the one period of a slice."""
    pattern = re.compile(r"^periods_s:.*$", re.MULTILINE)
    if len(pattern.findall(reference_text)) != 1:
        raise InputError("reference study: expected exactly one `periods_s:` line")
    text = pattern.sub(f"periods_s: [{period_s:g}]", reference_text)
    return re.sub(r"^name:.*$", f"name: reference-{slice_name(period_s)}", text, flags=re.M)


# ------------------------------------------------------------------------------------------
# reading the exported slices


def _float(text: str) -> float:
    return float(text) if text != "" else math.nan


def _read_csv(path: Path) -> list[dict[str, str]]:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            return list(csv.DictReader(fh))
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from None


def read_slices(folder: str | Path) -> Any:
    """Merge the exported slices under ``folder`` (``T*/cases.csv`` + ``records.csv``) into a
    :class:`~railquake_cli.results.StudyResults` over their periods (sorted)."""
    root = Path(folder)
    slices = sorted(p for p in root.glob("T*") if (p / "cases.csv").is_file())
    if not slices:
        raise InputError(f"{root}: no exported slices (T*/cases.csv); run `make reproduce`")
    return _read_exports(root, slices, "reference (period slices)")


def read_export(folder: str | Path, name: str = "") -> Any:
    """One study exported by ``rq export --csv`` (``cases.csv`` + ``records.csv`` in
    ``folder``) as a :class:`~railquake_cli.results.StudyResults`."""
    root = Path(folder)
    if not (root / "cases.csv").is_file():
        raise InputError(f"{root}: no cases.csv (the output of `rq export --csv`)")
    return _read_exports(root, [root], name or root.name)


def _read_exports(root: Path, slices: Sequence[Path], name: str) -> Any:
    from railquake_cli.measures import MEASURE_NAMES, MEASURE_UNITS
    from railquake_cli.records import RecordMeta
    from railquake_cli.results import STATE_NAMES, StudyResults
    from railquake_cli.results.export import measure_column

    rows: list[dict[str, str]] = []
    for s in slices:
        rows.extend(_read_csv(s / "cases.csv"))
    rec_rows = _read_csv(slices[0] / "records.csv")
    ids = [r["record"] for r in rec_rows]
    speeds = sorted({float(r["speed_kmh"]) for r in rows})
    periods = sorted({float(r["period_s"]) for r in rows})
    shape = (len(ids), len(speeds), len(periods))
    by_name = {v: int(k) for k, v in STATE_NAMES.items()}
    state = np.zeros(shape, dtype=np.int8)
    limit = np.full(shape, np.nan)
    qp = np.full(shape, np.nan)
    nev = np.zeros(shape, dtype=np.int16)
    wall = np.full(shape, np.nan)
    values = np.full((*shape, len(MEASURE_NAMES)), np.nan)
    mode = np.full(shape, "", dtype=object)
    cols = [measure_column(m, MEASURE_UNITS[m]) for m in MEASURE_NAMES]
    index = {r: i for i, r in enumerate(ids)}
    for r in rows:
        try:
            i = index[r["record"]]
        except KeyError:
            raise InputError(
                f"{root}: record {r['record']} is not in {slices[0]}/records.csv"
            ) from None
        j = speeds.index(float(r["speed_kmh"]))
        k = periods.index(float(r["period_s"]))
        state[i, j, k] = by_name.get(r["state"], 0)
        limit[i, j, k] = _float(r["limit_pga_g"])
        qp[i, j, k] = _float(r["max_qp_at_limit"])
        nev[i, j, k] = int(r["n_evaluations"] or 0)
        wall[i, j, k] = _float(r["wall_s"])
        values[i, j, k] = [_float(r[c]) for c in cols]
        mode[i, j, k] = r.get("limit_mode", "")

    def meta(r: dict[str, str]) -> Any:
        def opt(name: str, kind: Callable[[str], Any]) -> Any:
            v = r.get(name, "")
            return kind(v) if v != "" else None

        return RecordMeta(
            id=r["record"],
            source=r.get("source", ""),
            dt_s=float(r["dt_s"]),
            npts=int(r["npts"]),
            rsn=opt("rsn", int),
            event=opt("event", str),
            year=opt("year", int),
            magnitude=opt("magnitude", float),
            distance_epicentral_km=opt("distance_epicentral_km", float),
            distance_rupture_km=opt("distance_rupture_km", float),
            distance_jb_km=opt("distance_jb_km", float),
            vs30_mps=opt("vs30_mps", float),
            fault_type=opt("fault_type", str),
            station=opt("station", str),
            component=opt("component", str),
        )

    return StudyResults(
        path=root,
        name=name,
        records=[meta(r) for r in rec_rows],
        record_pga_g=np.array([_float(r.get("record_pga_g", "")) for r in rec_rows]),
        speeds_kmh=np.array(speeds),
        periods_s=np.array(periods),
        measures=tuple(MEASURE_NAMES),
        units=dict(MEASURE_UNITS),
        state=state,
        limit_pga_g=limit,
        max_qp_at_limit=qp,
        measure_values=values,
        n_evaluations=nev,
        wall_s=wall,
        messages={},
        config_sha256="",
        config_canonical="",
        rq_version="",
        study_yaml="",
        status="complete" if np.all(state != 0) else "partial",
        created_at="",
        sessions=(),
        format_version=0,
        limit_mode=mode.astype(str),
        **_read_realizations(slices, ids, speeds, periods, cols, by_name),
    )


def _read_realizations(
    slices: Sequence[Path],
    ids: Sequence[str],
    speeds: Sequence[float],
    periods: Sequence[float],
    cols: Sequence[str],
    by_name: dict[str, int],
) -> dict[str, Any]:
    """The realization arrays of :class:`StudyResults` from the exports' ``realizations.csv``
    (K > 1 realizations; all slices or none have one); ``{}`` without."""
    files = [s / "realizations.csv" for s in slices if (s / "realizations.csv").is_file()]
    if not files:
        return {}
    if len(files) != len(slices):
        raise InputError(f"{slices[0].parent}: realizations.csv in some exports only")
    rows: list[dict[str, str]] = []
    for f in files:
        rows.extend(_read_csv(f))
    k = 1 + max(int(r["realization"]) for r in rows)
    shape = (len(ids), len(speeds), len(periods), k)
    state = np.zeros(shape, dtype=np.int8)
    limit = np.full(shape, np.nan)
    values = np.full((*shape, len(cols)), np.nan)
    chosen = np.full(shape[:3], -1, dtype=np.int8)
    index = {r: i for i, r in enumerate(ids)}
    for r in rows:
        i = index[r["record"]]
        j = speeds.index(float(r["speed_kmh"]))
        t = periods.index(float(r["period_s"]))
        q = int(r["realization"])
        state[i, j, t, q] = by_name.get(r["state"], 0)
        limit[i, j, t, q] = _float(r["limit_pga_g"])
        values[i, j, t, q] = [_float(r[c]) for c in cols]
        if r.get("chosen") == "1":
            chosen[i, j, t] = q
    return {
        "realizations": k,
        "realization_limit_pga_g": limit,
        "realization_state": state,
        "realization_measures": values,
        "realization_chosen": chosen,
    }


# ------------------------------------------------------------------------------------------
# statistics with record-bootstrap intervals


def _done_values(res: Any) -> NDArray[np.float64]:
    """(n_rec, n_v, n_T, n_m) measure values of done cases, NaN elsewhere."""
    from railquake_cli.results import CASE_DONE

    v = np.array(res.measure_values, dtype=float)
    v[res.state != CASE_DONE] = np.nan
    return v


def _cov(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """COV over the record axis (ddof 1), NaN where fewer than 2 values."""
    with np.errstate(invalid="ignore", divide="ignore"):
        n = np.sum(np.isfinite(v), axis=0)
        mean = np.nanmean(v, axis=0)
        sd = np.nanstd(v, axis=0, ddof=1)
    out = sd / mean
    out[n < 2] = np.nan
    return out


def _slope(x: NDArray[np.float64], y: NDArray[np.float64], axis: int) -> NDArray[np.float64]:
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


def _verdict(lo: float, hi: float, side: str, threshold: float = 0.0) -> str:
    """``agree`` when [lo, hi] lies on the paper's side of ``threshold``, ``disagree`` when on
    the other, ``cannot tell`` when it straddles it."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "cannot tell"
    above = lo > threshold
    below = hi < threshold
    if side == ">":
        return "agree" if above else "disagree" if below else "cannot tell"
    return "agree" if below else "disagree" if above else "cannot tell"


def _f(x: Any) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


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
        row.update(value=_f(b["value"]), ci90=[_f(b["lo"]), _f(b["hi"])])
    row["verdict"] = verdict
    if note:
        row["note"] = note
    row.update(extra)
    return row


def claims(res: Any, n_boot: int = N_BOOT, seed: int = SEED) -> list[dict[str, Any]]:
    """Every quantitative or qualitative claim of the paper, rq's statistic for it with a 90 %
    record-bootstrap interval, and the verdict (see the module docstring)."""
    v = _done_values(res)
    boot = Bootstrap(v, n_boot, seed)
    speeds = np.asarray(res.speeds_kmh, dtype=float)
    periods = np.round(np.asarray(res.periods_s, dtype=float), 6)
    names = list(res.measures)
    m_idx = {m: i for i, m in enumerate(names)}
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
            c = _cov(w)  # (v, T, m)
            return float(np.nanmean(_slope(x, c, axis=0)))

        b = boot(c1)
        per_m = _slope(x, _cov(v), axis=0)  # (T, m)
        frac_up = float(np.nanmean(per_m > 0))
        add("C1", "COV grows with train speed (conclusion 1)",
            "mean slope of COV over speed [per 100 km/h], all measures and periods", b,
            _verdict(float(b["lo"]), float(b["hi"]), ">"),
            f"{100 * frac_up:.0f} % of the (measure, period) slopes are positive")  # fmt: skip
        sel = speeds < 400
        if speeds.size > np.count_nonzero(sel) >= 2:
            # without the top speed, where the train comes close to Q/P = 0.8 on the quiet
            # track (docs/reproduction.md): is the growth the earthquake's or the track's?
            xs = x[sel]
            b = boot(lambda w: float(np.nanmean(_slope(xs, _cov(w[:, sel]), axis=0))))
            add("C1b", "COV grows with train speed, below 400 km/h",
                "the same slope over the speeds below 400 km/h", b,
                _verdict(float(b["lo"]), float(b["hi"]), ">"),
                "at 400 km/h the train nears or exceeds Q/P = 0.8 without earthquake")  # fmt: skip
    # C2: most COVs > 0.25, many > 0.5, some > 1.0
    b = boot(lambda w: float(np.nanmean(_cov(w) > 0.25)))
    add("C2a", "most COVs are greater than 0.25 (Section 4, conclusion 1)",
        "fraction of the COVs (measure × speed × period) above 0.25", b,
        _verdict(float(b["lo"]), float(b["hi"]), ">", 0.5))  # fmt: skip
    b = boot(lambda w: float(np.nanmean(_cov(w) > 0.5)))
    add("C2b", "many COVs are greater than 0.5, some above 1.0",
        "fraction of the COVs above 0.5", b,
        "agree" if float(b["lo"]) > 0.1 else "disagree" if float(b["hi"]) < 0.1 else "cannot tell",
        "'many' read as more than 10 %; largest COV "
        f"{np.nanmax(_cov(v)):.2f}")  # fmt: skip
    # C3: HI best in 0.1–0.5 s; C6: the paper's bands (mean COV over speeds and the band)
    for lo_p, hi_p, paper in PAPER_BANDS:
        band = [p for p in (0.1, 0.3, 0.5, 0.7, 0.9, 1.1, 1.3, 1.5, 1.7, 1.9) if lo_p <= p <= hi_p]
        cid = f"C6 {lo_p:g}–{hi_p:g} s"
        claim = f"{paper} is the best measure for {lo_p:g}–{hi_p:g} s (Eq. 8, conclusion 3)"
        got = [p for p in band if round(p, 6) in have]
        if not got:
            add(cid, claim, "chance that the paper's measure has the smallest mean COV", None,
                "not run yet", f"needs T1 = {', '.join(f'{p:g}' for p in band)} s")  # fmt: skip
            continue
        ks = pk(got)

        def best(w: NDArray[np.float64], ks: NDArray[np.int64] = ks) -> float:
            c = np.nanmean(_cov(w)[:, ks, :], axis=(0, 1))
            return float(np.nanargmin(c))

        b = boot(best)
        draws = b["draws"].astype(int)
        p_paper = float(np.mean(draws == m_idx[paper]))
        winner = names[int(b["value"])]
        counts = np.bincount(draws, minlength=len(names)) / draws.size
        top = sorted(((float(counts[i]), names[i]) for i in range(len(names))), reverse=True)[:3]
        verdict = "agree" if winner == paper and p_paper >= 0.5 else (
            "disagree" if p_paper < 0.05 else "cannot tell")  # fmt: skip
        missing = need(band)
        add(cid, claim, "chance that the paper's measure has the smallest mean COV (speeds × "
            "periods of the band)", None, verdict if not missing else verdict + " (partial)",
            ("periods not run yet: " + ", ".join(f"{p:g}" for p in missing)) if missing else "",
            value=p_paper, rq_best=winner,
            p_best={n: round(p, 3) for p, n in top})  # fmt: skip
    # C6b: the per-period winners of the paper's Figure 8
    for p in (0.1, 0.3, 0.5, 0.7, 0.9, 1.1, 1.3, 1.5, 1.7, 1.9):
        paper = PAPER_WINNERS[p]
        cid = f"C7 {p:g} s"
        claim = f"{paper} ranks first at T1 = {p:g} s (Figure 8)"
        if round(p, 6) not in have:
            add(cid, claim, "chance of the smallest mean COV", None, "not run yet")
            continue
        k = int(pk([p])[0])
        b = boot(lambda w, k=k: float(np.nanargmin(np.nanmean(_cov(w)[:, k, :], axis=0))))
        draws = b["draws"].astype(int)
        p_paper = float(np.mean(draws == m_idx[paper]))
        winner = names[int(b["value"])]
        p_win = float(np.mean(draws == int(b["value"])))
        verdict = "agree" if winner == paper and p_paper >= 0.5 else (
            "disagree" if p_paper < 0.05 else "cannot tell")  # fmt: skip
        add(cid, claim, "chance that the paper's measure has the smallest mean COV", None,
            verdict, value=p_paper, rq_best=winner, rq_best_p=p_win)  # fmt: skip
    # C3b: HI's COV increases beyond 0.5 s
    ps = [p for p in (0.5, 0.7, 0.9, 1.1, 1.3, 1.5, 1.7, 1.9) if round(p, 6) in have]
    if len(ps) >= 2:
        ks = pk(ps)
        x = np.array(ps)
        b = boot(lambda w: float(_slope(x, np.nanmean(_cov(w)[:, ks, m_idx["HI"]], axis=0), 0)))
        add("C3", "HI's COV increases with the period beyond 0.5 s (conclusion 2)",
            "slope of HI's mean COV over periods ≥ 0.5 s [per s]", b,
            _verdict(float(b["lo"]), float(b["hi"]), ">"),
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
            b = boot(lambda w, mi=mi: float(_slope(x, np.nanmean(_cov(w)[:, ks, mi], 0), 0)))
            side = ">" if m == "PSA" else "<"
            add(f"C4 {m}", f"{m}'s COV {'does not decrease' if m == 'PSA' else 'decreases'} "
                "with the period (conclusion 2)", f"slope of {m}'s mean COV over the periods "
                "run [per s]", b, _verdict(float(b["lo"]), float(b["hi"]), side))  # fmt: skip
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
            c = np.nanmean(_cov(w)[:, ks, :], axis=(0, 1))
            return float(1 + np.sum(c < c[mi]))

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
            b = boot(lambda w, k=k, fn=fn: float(np.nanmean(_slope(
                x_v, np.log(fn(w[:, :, k, mi], axis=0)), 0))))  # fmt: skip
            out.append(_claim_row(f"C8 HI speed ({kind})",
                           "HI's limit decreases with train speed (conclusion 4)",
                           f"slope of log({kind} HI limit over records) over speed, per 100 km/h, "
                           "mean over T1 in 0.1–0.5 s", b,
                           _verdict(float(b["lo"]), float(b["hi"]), "<")))  # fmt: skip
        if len(hi_ps) >= 2:
            k = ks(hi_ps)
            x = np.array(hi_ps)
            b = boot(lambda w, k=k, x=x, fn=fn: float(np.nanmean(_slope(
                x, np.log(fn(w[:, :, k, mi], axis=0)), 1))))  # fmt: skip
            out.append(_claim_row(f"C8 HI period ({kind})",
                           "HI's limit increases with the period in 0.1–0.5 s (conclusion 4)",
                           f"slope of log({kind} HI limit) over period [per s], mean over speeds",
                           b, _verdict(float(b["lo"]), float(b["hi"]), ">"),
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
# writing the reduced results


def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        for r in rows:
            w.writerow(
                ["" if x is None else (f"{x:.6g}" if isinstance(x, float) else x) for x in r]
            )


def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (np.floating, float)):
        f = float(x)
        return round(f, 6) if math.isfinite(f) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    return x


def paper_limits_figure(res: Any, subtitle: str = "") -> Any:
    """The analogue of the paper's Figure 9: the limits of the paper's measures (HI on
    0.1–0.5 s, PSD on 0.5–1.3 s, PD on 1.3–1.9 s; Eq. 8) against the period, one line per
    speed — the minimum over records (the paper's limit, solid) and the median (dotted)."""
    from matplotlib.figure import Figure

    v = _done_values(res)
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


def reduce_reproduction(
    res: Any,
    out_dir: str | Path,
    figures: bool = True,
    n_bootstrap: int = 2000,
    seed: int = 0,
    sensitivities: Sequence[tuple[str, str, Any]] = (),
    realizations: Any | None = None,
) -> dict[str, Any]:
    """Write the reduced results of the reproduction into ``out_dir``: ``cov.csv`` (COV with
    the 90 % BCa interval of ``rq rank`` per speed, period and measure), ``ranking.json`` (the
    ``rq rank --json`` document), ``limits.csv`` (per speed, period and measure: the paper's
    limit — the minimum over records —, the 5 % and 50 % quantiles, records used),
    ``claims.json`` / ``claims.csv``, ``sensitivity.json`` (:func:`sensitivity_comparison` of
    each of ``sensitivities``, from :func:`read_sensitivities`) and, with ``figures``, the
    figures under ``figures/``; with ``realizations`` (the K = 3 study, :func:`read_export`),
    ``realizations.json`` (:func:`realization_noise`); ``censoring.json``
    (:func:`censoring_sensitivity`); with the near-field study among ``sensitivities``,
    ``claims-nearfield.json`` (:func:`second_sample_claims`). Returns the claims, subsets,
    sensitivity, realization, censoring and second-sample rows and the file names written."""
    from railquake_cli.report.documents import rank_document, reduce_results

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    red = reduce_results(res, n_bootstrap=n_bootstrap, seed=seed)
    rank = rank_document(res, red, 3)
    rank["results"] = "the merged period slices (cases/T*/)"  # not a machine's path
    (out / "ranking.json").write_text(json.dumps(_plain(rank), indent=1) + "\n")
    rows = []
    for m in res.measures:
        for j, v in enumerate(res.speeds_kmh):
            for k, t in enumerate(res.periods_s):
                c = rank["cov"][m][j][k]
                ci = rank.get("cov_ci90", {}).get(m, [[[None, None]]])[j][k]
                rows.append([float(v), float(t), m, c, ci[0], ci[1]])
    _write_csv(out / "cov.csv", ["speed_kmh", "period_s", "measure", "cov", "ci90_lo",
                                 "ci90_hi"], rows)  # fmt: skip
    v = _done_values(res)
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
    (out / "claims.json").write_text(json.dumps(_plain(cl), indent=1, ensure_ascii=False) + "\n")
    subsets = subset_rankings(res)
    (out / "subsets.json").write_text(
        json.dumps(_plain(subsets), indent=1, ensure_ascii=False) + "\n"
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
        json.dumps(_plain(sens), indent=1, ensure_ascii=False) + "\n"
    )
    censoring = censoring_sensitivity(res)
    (out / "censoring.json").write_text(
        json.dumps(_plain(censoring), indent=1, ensure_ascii=False) + "\n"
    )
    written = ["ranking.json", "cov.csv", "limits.csv", "claims.json", "claims.csv",
               "subsets.json", "sensitivity.json", "censoring.json"]  # fmt: skip
    second: list[dict[str, Any]] = []
    for name, _, alt in sensitivities:
        if name == SECOND_SAMPLE_STUDY:
            second = second_sample_claims(res, alt)
            (out / f"claims-{name}.json").write_text(
                json.dumps(_plain(second), indent=1, ensure_ascii=False) + "\n"
            )
            written.append(f"claims-{name}.json")
    noise: list[dict[str, Any]] = []
    if realizations is not None:
        noise = realization_noise(realizations)
        (out / "realizations.json").write_text(
            json.dumps(_plain(noise), indent=1, ensure_ascii=False) + "\n"
        )
        written.append("realizations.json")
    if figures:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from railquake_cli.report import plots
        from railquake_cli.report.documents import selection_chart_data

        fig_dir = out / "figures"
        fig_dir.mkdir(exist_ok=True)
        points, distance_label, _ = selection_chart_data(res)
        bins = PAPER_BINS  # the paper's cloud chart (its Fig. 5), to show what the set covers
        caption = plots.study_caption("reference (period slices)", [r.source for r in res.records])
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
        "claims": _plain(cl),
        "subsets": _plain(subsets),
        "sensitivity": _plain(sens),
        "realizations": _plain(noise),
        "censoring": _plain(censoring),
        "second_sample": _plain(second),
        "written": written,
    }


CLAIMS_BEGIN = "<!-- claims table: generated by scripts/reproduce.py reduce; do not edit -->"
CLAIMS_END = "<!-- end of claims table -->"


def _num(x: Any) -> str:
    if x is None:
        return "—"
    if isinstance(x, float):
        return f"{x:.3g}"
    return str(x)


def claims_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The claims table of docs/reproduction.md (between :data:`CLAIMS_BEGIN` and
    :data:`CLAIMS_END`), from :func:`claims` or ``claims.json``."""
    lines = [
        "| id | the paper says | rq's statistic | rq | 90 % interval | verdict | note |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in rows:
        ci = c.get("ci90")
        interval = f"{_num(ci[0])} … {_num(ci[1])}" if ci else "—"
        value = _num(c.get("value"))
        if c.get("rq_best"):
            p = c.get("rq_best_p")
            best = f"rq's best: {c['rq_best']}" + (f" (p {p:.2f})" if p is not None else "")
            value = f"{value}; {best}" if c.get("value") is not None else best
        note = str(c.get("note", ""))
        if c.get("p_best"):
            note = (
                (note + "; " if note else "")
                + "p_best: "
                + ", ".join(f"{k} {v:.2f}" for k, v in c["p_best"].items())
            )
        lines.append(
            f"| {c['id']} | {c['claim']} | {c['statistic']} | {value} | {interval} | "
            f"**{c['verdict']}** | {note} |"
        )
    return "\n".join(lines)


def update_document(
    doc: Path,
    rows: Sequence[dict[str, Any]],
    subsets: Sequence[dict[str, Any]] | None = None,
    sensitivity: Sequence[dict[str, Any]] | None = None,
    realizations: Sequence[dict[str, Any]] | None = None,
    censoring: Sequence[dict[str, Any]] | None = None,
    second_sample: Sequence[dict[str, Any]] | None = None,
) -> bool:
    """Replace the claims table (and the subsets, sensitivity, realizations, censoring and
    second-sample claims tables) of ``doc`` between their markers; True when it changed."""
    text = doc.read_text(encoding="utf-8")
    new = _replace_block(text, CLAIMS_BEGIN, CLAIMS_END, claims_markdown(rows), doc)
    if subsets is not None:
        new = _replace_block(new, SUBSETS_BEGIN, SUBSETS_END, subsets_markdown(subsets), doc)
    if sensitivity is not None:
        new = _replace_block(
            new, SENSITIVITY_BEGIN, SENSITIVITY_END, sensitivity_markdown(sensitivity), doc
        )
    if realizations:
        new = _replace_block(
            new, REALIZATIONS_BEGIN, REALIZATIONS_END, realizations_markdown(realizations), doc
        )
    if censoring is not None:
        new = _replace_block(
            new, CENSORING_BEGIN, CENSORING_END, censoring_markdown(censoring), doc
        )
    if second_sample:
        new = _replace_block(
            new, SECOND_SAMPLE_BEGIN, SECOND_SAMPLE_END, second_sample_markdown(second_sample), doc
        )
    if new != text:
        doc.write_text(new, encoding="utf-8")
        return True
    return False


# ------------------------------------------------------------------------------------------
# which part of the set-up decides the ranking: the same reduction on subsets of the grid

SUBSETS_BEGIN = "<!-- subsets table: generated by scripts/reproduce.py reduce; do not edit -->"
SUBSETS_END = "<!-- end of subsets table -->"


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
    from railquake_cli.reduce import reduce_study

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
                {"measure": m, "mean_cov": _f(rk.mean_cov[k, res.measures.index(m)]),
                 "p_best": None if pb is None else _f(pb[res.measures.index(m)])}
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
                    else _f(pb[res.measures.index(paper)]),
                }
            )
    return out


def _top3_cell(top3: Sequence[dict[str, Any]]) -> str:
    """A top-3 cell, e.g. PA 0.156 (0.61), Sa0.2 0.186 (0): measure, mean COV, chance first."""
    return ", ".join(f"{x['measure']} {_num(x['mean_cov'])} ({_num(x['p_best'])})" for x in top3)


def subsets_markdown(rows: Sequence[dict[str, Any]]) -> str:
    lines = [
        "| T1 | records and speeds | smallest mean COV (chance of ranking first) | the paper's "
        "measure: rank (chance) |",
        "|---|---|---|---|",
    ]
    for r in rows:
        top = _top3_cell(r["top3"])
        paper = (
            f"{r['paper_measure']}: {r['paper_rank']} ({_num(r['paper_p_best'])})"
            if r["paper_measure"]
            else "—"
        )
        lines.append(f"| {r['period_s']:g} s | {r['subset']} | {top} | {paper} |")
    return "\n".join(lines)


def _replace_block(text: str, begin: str, end: str, body: str, doc: Path) -> str:
    if begin not in text or end not in text:
        raise InputError(f"{doc}: no markers ({begin!r} … {end!r})")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{begin}\n{body}\n{end}{tail}"


# ------------------------------------------------------------------------------------------
# sensitivity studies: the same reduction on another set-up, beside the reference slices

SENSITIVITY_BEGIN = (
    "<!-- sensitivity table: generated by scripts/reproduce.py reduce; do not edit -->"
)
SENSITIVITY_END = "<!-- end of sensitivity table -->"

#: the sensitivity studies `make reproduce`'s reduction knows: folder under
#: docs/reproduction/sensitivity/ (an `rq export --csv` of the study) and what it changes
SENSITIVITY_STUDIES = (
    ("window-arias", "criterion window: each record's Arias 5–95 % interval, not the whole record"),
    ("small-magnitude", "records: 52 real PEER components of 17 M 5.2–6.5 events (the paper's "
     "lower magnitude bin), not the 44 far-field ones (M 6.5–7.6)"),
    ("nearfield", "records: the 28 near-field no-pulse components, not the 44 far-field ones"),
    ("bumpstops", "train: a secondary lateral bump stop per bogie (40 mm free play, 1e6 N/m; "
     "unsourced placeholder values), not none"),
)  # fmt: skip


def _spearman(a: NDArray[np.float64], b: NDArray[np.float64]) -> float | None:
    """Spearman's rank correlation of two score vectors (NaNs dropped pairwise)."""
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 3:
        return None
    ra = np.argsort(np.argsort(a[ok])).astype(float)
    rb = np.argsort(np.argsort(b[ok])).astype(float)
    return _f(np.corrcoef(ra, rb)[0, 1])


def _period_ranking(
    res: Any, rec_mask: NDArray[np.bool_], speeds: Sequence[float], period_s: float,
    n_bootstrap: int, seed: int,
) -> dict[str, Any]:  # fmt: skip
    """Mean COV over ``speeds`` per measure at one period, order, chance of ranking first."""
    from railquake_cli.reduce import reduce_study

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
    from railquake_cli.results import CASE_DONE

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
                {"measure": m, "mean_cov": _f(r["mean_cov"][ref.measures.index(m)]),
                 "p_best": None if r["p_best"] is None
                 else _f(r["p_best"][ref.measures.index(m)])}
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
            "rank_correlation": _spearman(a["mean_cov"], b["mean_cov"]),
            "reference_mean_cov": _f(np.nanmean(a["mean_cov"])),
            "mean_cov": _f(np.nanmean(b["mean_cov"])),
            # every measure's mean COV over the shared speeds (the sensitivity figure's lines)
            "reference_mean_covs": {m: _f(a["mean_cov"][i]) for i, m in enumerate(ref.measures)},
            "mean_covs": {m: _f(b["mean_cov"][i]) for i, m in enumerate(ref.measures)},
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
                row["limit_ratio"] = {"cases": len(ratios), "q05": _f(q[0]),
                                      "median": _f(q[1]), "q95": _f(q[2])}  # fmt: skip
        rows.append(row)
    return rows


def read_sensitivities(folder: str | Path) -> list[tuple[str, str, Any]]:
    """(name, what it changes, results) of the exported sensitivity studies present under
    ``folder`` (docs/reproduction/sensitivity/<name>/), in :data:`SENSITIVITY_STUDIES` order."""
    root = Path(folder)
    return [
        (name, what, read_export(root / name, name))
        for name, what in SENSITIVITY_STUDIES
        if (root / name / "cases.csv").is_file()
    ]


def sensitivity_markdown(rows: Sequence[dict[str, Any]]) -> str:
    lines = [
        "| sensitivity | T1 | reference: smallest mean COV (chance first) | sensitivity study: "
        "smallest mean COV (chance first) | rank correlation of the 15 | mean COV of the 15: "
        "reference → study | the paper's measure: rank reference → study | limit / reference "
        "limit: median [5 %, 95 %] (cases) |",
        "|---|---|---|---|---|---|---|---|",
    ]

    for r in rows:
        lr = r["limit_ratio"]
        ratio = (
            f"{_num(lr['median'])} [{_num(lr['q05'])}, {_num(lr['q95'])}] ({lr['cases']})"
            if lr
            else "— (other records)"
        )
        paper = (
            f"{r['paper_measure']}: {r['reference_paper_rank']} → {r['paper_rank']}"
            if r["paper_measure"]
            else "—"
        )
        lines.append(
            f"| {r['sensitivity']} | {r['period_s']:g} s | {_top3_cell(r['reference_top3'])} | "
            f"{_top3_cell(r['top3'])} | {_num(r['rank_correlation'])} | "
            f"{_num(r['reference_mean_cov'])} → {_num(r['mean_cov'])} | {paper} | {ratio} |"
        )
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------
# the within-record noise: K irregularity realizations per case

REALIZATIONS_BEGIN = (
    "<!-- realizations table: generated by scripts/reproduce.py reduce; do not edit -->"
)
REALIZATIONS_END = "<!-- end of realizations table -->"
REALIZATIONS_STUDY = "realizations"  # docs/reproduction/sensitivity/realizations/


def realization_noise(res: Any, n_bootstrap: int = 1000, seed: int = 0) -> list[dict[str, Any]]:
    """Per period of a study with K > 1 realizations (the cases hold each record's median
    realization): the three measures with the smallest between-record COV (mean over speeds)
    with their chance of ranking first, the mean within-record COV over the realizations of
    the same measures and of all 15, and the measures whose between-record COV does not exceed
    their within-record COV at some speed (``rq rank``'s *noise dominated*)."""
    from railquake_cli.reduce.cov import noise_dominated, within_record_cov

    if res.realizations <= 1 or res.realization_measures is None:
        raise InputError(f"{res.path}: not a study with realizations (K > 1)")
    wc = within_record_cov(res.realization_measures, res.realization_state)  # (n_v, n_T, n_m)
    between = _cov(_done_values(res))  # (n_v, n_T, n_m)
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
                        "between_cov": _f(r["mean_cov"][res.measures.index(m)]),
                        "within_cov": _f(within[res.measures.index(m)]),
                        "p_best": None
                        if r["p_best"] is None
                        else _f(r["p_best"][res.measures.index(m)]),
                    }
                    for m in r["order"][:3]
                ],  # fmt: skip
                "mean_between_cov": _f(np.nanmean(r["mean_cov"])),
                "mean_within_cov": _f(np.nanmean(within)),
                "noise_dominated": noisy,
            }
        )
    return rows


def realizations_markdown(rows: Sequence[dict[str, Any]]) -> str:
    lines = [
        "| T1 | smallest between-record COV: measure between / within (chance first) | mean "
        "over the 15: between / within | between ≤ within at some speed |",
        "|---|---|---|---|",
    ]
    for r in rows:
        top = ", ".join(
            f"{x['measure']} {_num(x['between_cov'])} / {_num(x['within_cov'])} "
            f"({_num(x['p_best'])})"
            for x in r["top3"]
        )
        noisy = ", ".join(r["noise_dominated"]) or "none"
        lines.append(
            f"| {r['period_s']:g} s | {top} | {_num(r['mean_between_cov'])} / "
            f"{_num(r['mean_within_cov'])} | {noisy} |"
        )
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------
# censoring: the cases safe at the search bound, left out of the COVs, put back as lower bounds

CENSORING_BEGIN = "<!-- censoring table: generated by scripts/reproduce.py reduce; do not edit -->"
CENSORING_END = "<!-- end of censoring table -->"


def censored_lognormal(
    observed: NDArray[np.float64], lower_bounds: NDArray[np.float64]
) -> tuple[float, float] | None:
    """Maximum-likelihood (μ, σ) of a log-normal sample of which ``observed`` are values and
    ``lower_bounds`` right-censored observations (the value is above the bound): the Tobit
    likelihood Σ log φ((ln x − μ)/σ)/σ + Σ log(1 − Φ((ln c − μ)/σ)). Without censored values it
    is the sample mean and the ddof-0 standard deviation of ln x, exactly. None with fewer than
    two observed values or non-positive ones."""
    import scipy.optimize
    import scipy.stats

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


def _lognormal_cov(sigma: float) -> float:
    return math.sqrt(math.expm1(sigma * sigma))


def censoring_sensitivity(res: Any) -> list[dict[str, Any]]:
    """Per period with censored cases (safe at the search bound, left out of the COVs): each
    measure's log-normal COV √(exp σ² − 1), mean over the speeds, once from the cases with a
    limit only and once with the censored cases put back as lower bounds (their measures at the
    bound: every measure grows with the amplitude, so the limit state's is larger) through
    :func:`censored_lognormal`; the two orders' top three, rank correlation and the paper
    measure's rank. The same log-normal model on both sides, so the difference is the
    censoring's."""
    from railquake_cli.results import CASE_CENSORED, CASE_DONE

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
                        both[j, m, col] = _lognormal_cov(fit[1])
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
                    m: _f(mean[i, 0]) for i, m in enumerate(res.measures)
                },
                "lognormal_cov_with_censored": {
                    m: _f(mean[i, 1]) for i, m in enumerate(res.measures)
                },
                "top3_limits_only": orders[0][:3],
                "top3_with_censored": orders[1][:3],
                "rank_correlation": _spearman(mean[:, 0], mean[:, 1]),
                "paper_measure": paper,
                "paper_rank_limits_only": None if paper is None else orders[0].index(paper) + 1,
                "paper_rank_with_censored": None if paper is None else orders[1].index(paper) + 1,
            }
        )
    return out


def censoring_markdown(rows: Sequence[dict[str, Any]]) -> str:
    lines = [
        "| T1 | censored / with a limit | log-normal COV, limits only: smallest three | with the "
        "censored cases as lower bounds | rank correlation | the paper's measure: rank |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        a = ", ".join(
            f"{m} {_num(r['lognormal_cov_limits_only'][m])}" for m in r["top3_limits_only"]
        )
        b = ", ".join(
            f"{m} {_num(r['lognormal_cov_with_censored'][m])}" for m in r["top3_with_censored"]
        )
        paper = (
            f"{r['paper_measure']}: {r['paper_rank_limits_only']} → {r['paper_rank_with_censored']}"
            if r["paper_measure"]
            else "—"
        )
        lines.append(
            f"| {r['period_s']:g} s | {r['censored']} / {r['cases_with_limit']} | {a} | {b} | "
            f"{_num(r['rank_correlation'])} | {paper} |"
        )
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------
# the claims on a second record sample (the near-field set), beside the far-field grid's on
# the same speeds

SECOND_SAMPLE_STUDY = "nearfield"  # docs/reproduction/sensitivity/nearfield/
SECOND_SAMPLE_BEGIN = (
    "<!-- second-sample claims table: generated by scripts/reproduce.py reduce; do not edit -->"
)
SECOND_SAMPLE_END = "<!-- end of second-sample claims table -->"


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
        return {k: c.get(k) for k in ("value", "ci90", "verdict", "rq_best", "rq_best_p")}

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


def _claim_cell(c: dict[str, Any]) -> str:
    ci = c.get("ci90")
    value = _num(c.get("value"))
    if c.get("rq_best"):
        value = f"{value}; best {c['rq_best']}" if c.get("value") is not None else c["rq_best"]
    interval = f" [{_num(ci[0])} … {_num(ci[1])}]" if ci else ""
    return f"{value}{interval}: **{c['verdict']}**"


def second_sample_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The table of docs/reproduction.md between :data:`SECOND_SAMPLE_BEGIN` and
    :data:`SECOND_SAMPLE_END`, from :func:`second_sample_claims` or its JSON file."""
    lines = [
        "| id | the paper says | far-field grid, same speeds: rq [90 %]: verdict | near-field "
        "set: rq [90 %]: verdict | same verdict |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['id']} | {r['claim']} | {_claim_cell(r['reference'])} | "
            f"{_claim_cell(r['sample'])} | {'yes' if r['same_verdict'] else '**no**'} |"
        )
    return "\n".join(lines)
