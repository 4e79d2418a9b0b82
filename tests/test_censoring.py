"""The censored-case sensitivity of the reproduction (docs/reproduction.md, "The censored
cases"): the Tobit log-normal estimator against closed forms and a simulation, and the
reduction on the committed slices against a direct computation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from research.reproduction.exports import read_slices
from research.reproduction.sensitivity import (
    censored_lognormal,
    censoring_sensitivity,
    lognormal_cov,
)

CASES = Path(__file__).resolve().parents[1] / "docs" / "reproduction" / "cases"


def test_without_censored_values_it_is_the_sample_mean_and_sd_of_the_logs():
    x = np.array([0.2, 0.35, 0.5, 0.31, 0.44])
    mu, sd = censored_lognormal(x, np.array([]))
    assert mu == np.mean(np.log(x)) and sd == np.std(np.log(x))


def test_it_recovers_sigma_from_a_censored_sample():
    rng = np.random.default_rng(7)
    z = rng.normal(-1.0, 0.4, 4000)
    cut = np.quantile(z, 0.7)  # 30 % censored at one bound, as safe-at-1 g cases are
    obs = np.exp(z[z <= cut])
    bounds = np.full(int((z > cut).sum()), math.exp(cut))
    mu, sd = censored_lognormal(obs, bounds)
    assert abs(sd - 0.4) < 0.02 and abs(mu + 1.0) < 0.02
    # leaving the censored out underestimates both — the bias the estimator removes
    mu0, sd0 = censored_lognormal(obs, np.array([]))
    assert sd0 < 0.34 and mu0 < -1.1


def test_degenerate_inputs():
    assert censored_lognormal(np.array([0.3]), np.array([1.0])) is None
    assert censored_lognormal(np.array([0.3, -0.1]), np.array([])) is None
    assert lognormal_cov(0.0) == 0.0
    assert lognormal_cov(0.5) == pytest.approx(math.sqrt(math.exp(0.25) - 1))


@pytest.mark.skipif(not (CASES / "T1.9").is_dir(), reason="no committed T1.9 slice")
def test_censoring_rows_on_the_committed_slices():
    from railquake_cli.results import CASE_CENSORED, CASE_DONE

    res = read_slices(CASES)
    rows = censoring_sensitivity(res)
    k = int(np.flatnonzero(np.isclose(res.periods_s, 1.9))[0])
    row = next(r for r in rows if r["period_s"] == pytest.approx(1.9))
    assert row["censored"] == int((res.state[:, :, k] == CASE_CENSORED).sum())
    # periods without censored cases have no row
    for r in rows:
        kk = int(np.flatnonzero(np.isclose(res.periods_s, r["period_s"]))[0])
        assert (res.state[:, :, kk] == CASE_CENSORED).any()
    # the limits-only COV of PA is the mean over speeds of √(exp σ² − 1), σ the ddof-0 sd
    m = res.measures.index("PA")
    covs = []
    for j in range(len(res.speeds_kmh)):
        x = res.measure_values[res.state[:, j, k] == CASE_DONE, j, k, m]
        covs.append(math.sqrt(math.expm1(np.std(np.log(x)) ** 2)))
    assert row["lognormal_cov_limits_only"]["PA"] == pytest.approx(np.mean(covs), rel=1e-12)
    # with the censored cases put back the estimate stays a finite, positive COV
    assert 0 < row["lognormal_cov_with_censored"]["PA"] < 1


@pytest.mark.skipif(not (CASES / "T1.9").is_dir(), reason="no committed slices")
def test_c9_is_the_period_of_the_largest_psd_limit_over_half_to_two_seconds():
    """C9 ('PSD's limit rises with the period to 1.1 s, then falls'): its value is the median
    over speeds of the period, among those run from 0.5 to 1.9 s, of the largest median PSD
    limit — recomputed here from docs/reproduction/limits.csv."""
    import csv
    import json

    docs = CASES.parent
    with open(docs / "limits.csv", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["measure"] == "PSD"]
    by_speed: dict[float, dict[float, float]] = {}
    for r in rows:
        t = float(r["period_s"])
        if 0.5 - 1e-9 <= t <= 1.9 + 1e-9 and r["median"]:
            by_speed.setdefault(float(r["speed_kmh"]), {})[t] = float(r["median"])
    peaks = [max(d, key=d.get) for d in by_speed.values()]
    c9 = next(
        c for c in json.loads((docs / "claims.json").read_text()) if c["id"] == "C9 PSD (median)"
    )
    if c9["value"] is None:
        pytest.skip("C9 not computable on the committed slices")
    assert c9["value"] == pytest.approx(float(np.median(peaks)))
