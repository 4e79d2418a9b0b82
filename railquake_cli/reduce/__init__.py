"""railquake_cli.reduce: from limit-state measures to design limits (DESIGN.md §1.5, §5).

Pure functions over arrays (the CLI reads the results file and passes arrays in):

* :mod:`.cov` COV over records per (speed, period, measure), with case counts;
* :mod:`.ranking` ranking per (speed, period) and per period (mean COV over speeds);
* :mod:`.bootstrap` bootstrap intervals of the COVs, chances of ranking first, ties;
* :mod:`.bands` the optimal contiguous period bands (exact dynamic programming);
* :mod:`.limits` limit tables (minimum, percentiles, fragility), interpolation, checks;
* :mod:`.fragility` lognormal fragility fits;
* :mod:`.plots` the study's figures (matplotlib imported lazily, Agg backend).

Definitions: docs/reduce.md.
"""

from railquake_cli.reduce.bands import Band, BandResult, band_for_period, optimal_bands
from railquake_cli.reduce.bootstrap import CovBootstrap, bootstrap_cov
from railquake_cli.reduce.cov import (
    CASE_CENSORED,
    CASE_DONE,
    CASE_FAILED,
    CASE_PENDING,
    CASE_UNSAFE_AT_ZERO,
    CaseCounts,
    CovTable,
    cov_table,
)
from railquake_cli.reduce.fragility import LognormalFit, fit_lognormal, fragility_probability
from railquake_cli.reduce.limits import (
    CheckVerdict,
    LimitsAtPeriod,
    LimitTable,
    SpeedLimit,
    check_against_limit,
    limit_table,
    limits_at_period,
    locate_period,
    locate_speed,
)
from railquake_cli.reduce.ranking import PeriodRanking, rank_cov, rank_periods
from railquake_cli.reduce.summary import StudyReduction, reduce_study

__all__ = [
    "CASE_CENSORED",
    "CASE_DONE",
    "CASE_FAILED",
    "CASE_PENDING",
    "CASE_UNSAFE_AT_ZERO",
    "Band",
    "BandResult",
    "CaseCounts",
    "CheckVerdict",
    "CovBootstrap",
    "CovTable",
    "LimitTable",
    "LimitsAtPeriod",
    "LognormalFit",
    "PeriodRanking",
    "SpeedLimit",
    "StudyReduction",
    "band_for_period",
    "bootstrap_cov",
    "check_against_limit",
    "cov_table",
    "fit_lognormal",
    "fragility_probability",
    "limit_table",
    "limits_at_period",
    "locate_period",
    "locate_speed",
    "optimal_bands",
    "rank_cov",
    "rank_periods",
    "reduce_study",
]
