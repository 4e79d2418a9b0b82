"""What a study will cost before it runs: the cost model behind ``rq plan`` and the time left of
``rq status`` (docs/performance.md, "The cost model").

A case is a limit search: a few train–bridge runs of one prepared case. A run integrates the
coupled segment (the pre-roll and the criterion window) at the solver's step; a *safe* run goes
to the window's end, an *unsafe* one (bisection) stops at its first exceedance. The cost of one
integration step is the train's (per car) plus the bridge's lateral modes' (every step integrates
and projects all of them; their number grows with the bridge, i.e. with speed × coupled time)::

    run_s  = scale · steps · (us_per_car_step · cars + us_per_mode_step · lateral_modes) · 1e-6
    case_s = case_overhead_s + run_s · (E[safe runs] + unsafe_fraction · E[unsafe runs])  (× K)

``us_per_car_step`` and ``us_per_mode_step`` are the kernel's measured per-car and per-mode
costs; ``scale`` (the calibration machine's speed on that model, for this rq's kernel) and
``unsafe_fraction`` are fitted to the per-case wall times of committed results
(:func:`~railquake_cli.study.cost_calibration.fit_scale`); the expected numbers of safe and unsafe runs come from the search settings
(:func:`expected_runs`) with the outcome mix of the reference grid (how many cases are censored,
unsafe at zero, and how many refinement runs are safe). The wall-clock at ``j`` workers adds the
start-up and the last cases' tail (:func:`wall_seconds`); ``--max-time`` slices follow
(:func:`slices_needed`). :data:`~railquake_cli.study.cost_calibration.CALIBRATION` holds the constants
with where they come from;
``research/costmodel/`` refits them from the committed exports and checks the predictions
against the measured wall times recorded in docs/.

Everything here is arithmetic on a resolved study (:func:`estimate_plan`) or on a results file's
stored configuration (:func:`case_inputs_from_stored`); nothing runs a simulation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.study.cost_calibration import CALIBRATION, CostCalibration
from railquake_cli.study.search import SearchSettings

# --------------------------------------------------------------------------------------------
# one run: its steps and its bridge


@dataclass(frozen=True)
class RunShape:
    """What one run of a case integrates (as ``model.run.PreparedCase`` sets it up).

    Attributes
    ----------
    coupled_s : the coupled segment, pre-roll and criterion window [s]
    steps : its integration steps
    dt_s : the step [s] (the solver's, made a whole fraction of the record's sample interval)
    cars : cars of the train
    spans : spans of the bridge (the train, its travel and the spare spans at each end)
    lateral_modes : the bridge's global lateral modes (every step integrates all of them)
    """

    coupled_s: float
    steps: int
    dt_s: float
    cars: int
    spans: int
    lateral_modes: int

    def unit_cost_s(self, cal: CostCalibration) -> float:
        """The kernel time of this run to its end on the per-step model, before ``scale`` [s]."""
        per_step = cal.us_per_car_step * self.cars + cal.us_per_mode_step * self.lateral_modes
        return self.steps * per_step * 1e-6


def run_shape(
    params: Any,
    record_dt_s: float,
    window_s: tuple[float, float],
    speed_kmh: float,
    entry_offset_m: float = 0.0,
    spatial: Any = None,
    duration_s: float = math.inf,
) -> RunShape:
    """The steps and the bridge of a run of ``params`` (``ModelParams``) over the criterion
    window ``window_s`` of a record sampled at ``record_dt_s`` (``duration_s`` long) at
    ``speed_kmh``: the same arithmetic as ``model.run.PreparedCase`` (the step a whole fraction
    of the record's interval and of the track output's, the pre-roll whole record samples; under
    a travelling wave ``spatial`` the window the train meets, ``model.run.coupled_window``)."""
    from railquake_cli.model.ground_input import coupled_window, spans_for_window
    from railquake_cli.model.track_record import samples_and_steps

    sol, bridge, train = params.solver, params.bridge, params.train
    window_s = coupled_window(
        params, record_dt_s, duration_s, window_s, speed_kmh, entry_offset_m, spatial
    )
    _, m = samples_and_steps(record_dt_s, sol.dt_s)
    dt = record_dt_s / m
    i0 = int(round(window_s[0] / record_dt_s))
    i1 = int(round(window_s[1] / record_dt_s))
    n_pre = int(math.ceil(sol.preroll_s / record_dt_s - 1e-9))
    steps = (n_pre + i1 - i0) * m
    needed = spans_for_window(params, record_dt_s, window_s, speed_kmh, entry_offset_m)
    spans = bridge.n_spans if bridge.n_spans is not None else needed
    lateral = (spans - 1) + spans * bridge.modes_lateral
    return RunShape(
        coupled_s=steps * dt,
        steps=steps,
        dt_s=dt,
        cars=int(train.cars),
        spans=int(spans),
        lateral_modes=int(lateral),
    )


# --------------------------------------------------------------------------------------------
# one search: how many runs, safe and unsafe


@dataclass(frozen=True)
class RunMix:
    """The expected runs of one limit search (one realization).

    Attributes
    ----------
    safe : expected runs that go to the window's end
    unsafe : expected runs that are unsafe (stopped at their first exceedance with bisection)
    maximum : the runs of the longest search the settings allow
    stop_unsafe : unsafe runs stop at their first exceedance (bisection); Illinois runs them
        to the end
    """

    safe: float
    unsafe: float
    maximum: int
    stop_unsafe: bool

    @property
    def total(self) -> float:
        return self.safe + self.unsafe


def refinement_runs(settings: SearchSettings) -> float:
    """The expected refinement runs of a search that brackets a limit (after the bound and the
    zero run): ``steps`` halvings for bisection; with ``relative_tolerance``, about 2.5 linear
    halvings (the reference grid's limits lie at 0.1–0.4 of the bound) then the geometric
    halvings from a ratio of 2 down to 1 + tolerance; Illinois ``steps + 2`` (measured 8–15
    runs per case for 6–8 steps, docs/performance.md, "Bisection vs Illinois")."""
    if settings.relative_tolerance is not None:
        geo = math.ceil(math.log2(math.log(2.0) / math.log1p(settings.relative_tolerance)))
        return min(2.5, float(settings.steps)) + max(1, geo)
    if settings.method == "illinois":
        return float(settings.steps + 2)
    return float(settings.steps)


def expected_runs(settings: SearchSettings, cal: CostCalibration | None = None) -> RunMix:
    """The expected safe and unsafe runs of one search with ``settings`` (docs/performance.md,
    "The cost model"), with the calibration's outcome mix:

    * censored (safe at the bound, share ``p_censored``): the bound, safe; with
      ``on_safe_at_bound: extend`` the next bound, unsafe, then the refinement;
    * unsafe at zero (``p_unsafe_at_zero``): the bound and the zero run (``check_zero``), or
      the bound, every halving and the zero run, all unsafe;
    * the others: the bound (unsafe), the zero run (safe, ``check_zero``), and the refinement,
      a share ``p_safe_refinement`` of it safe.
    """
    cal = cal or CALIBRATION
    refine = refinement_runs(settings)
    q = cal.p_safe_refinement
    p_c, p_z = cal.p_censored, cal.p_unsafe_at_zero
    p_d = 1.0 - p_c - p_z
    zero = 1.0 if settings.check_zero else 0.0
    if settings.on_safe_at_bound == "extend" and settings.max_extensions > 0:
        censored = (1.0 + q * refine, 1.0 + (1.0 - q) * refine)
    else:
        censored = (1.0, 0.0)
    at_zero = (0.0, 2.0 if settings.check_zero else settings.steps + 2.0)
    done = (zero + q * refine, 1.0 + (1.0 - q) * refine)
    safe = p_c * censored[0] + p_z * at_zero[0] + p_d * done[0]
    unsafe = p_c * censored[1] + p_z * at_zero[1] + p_d * done[1]
    return RunMix(
        safe=safe,
        unsafe=unsafe,
        maximum=int(settings.max_evaluations),
        stop_unsafe=settings.method == "bisection",
    )


# --------------------------------------------------------------------------------------------
# a case and a study


@dataclass(frozen=True)
class CaseInput:
    """What the cost of one case depends on."""

    index: tuple[int, int, int]
    speed_kmh: float
    shape: RunShape
    runs: RunMix
    realizations: int = 1
    safe_share: float = 1.0
    """The share of the coupled segment a safe run integrates: 1, or with the safe-run stop
    (``search.safe_run_stop``) its earliest time plus the quiet time over the segment (a safe
    run that is not quiet by then goes on: an estimate from below for such runs)."""


@dataclass(frozen=True)
class CaseCost:
    """One case's expected cost."""

    index: tuple[int, int, int]
    speed_kmh: float
    runs: float
    """Expected runs (all realizations)."""
    coupled_s: float
    """Expected simulated coupled seconds (safe runs whole, unsafe ones their share) [s]."""
    steps: float
    """Expected integration steps."""
    cost_s: float
    """Expected wall time of the case on a worker [s]."""


def case_cost(
    case: CaseInput, cal: CostCalibration | None = None, machine_factor: float = 1.0
) -> CaseCost:
    """The expected cost of one case (:class:`CaseCost`) on a machine ``machine_factor`` times
    as slow as the calibration's."""
    cal = cal or CALIBRATION
    f = cal.unsafe_fraction if case.runs.stop_unsafe else 1.0
    k = max(1, int(case.realizations))
    whole_runs = case.runs.safe * case.safe_share + f * case.runs.unsafe
    run_s = cal.scale * machine_factor * case.shape.unit_cost_s(cal)
    return CaseCost(
        index=case.index,
        speed_kmh=case.speed_kmh,
        runs=k * case.runs.total,
        coupled_s=k * whole_runs * case.shape.coupled_s,
        steps=k * whole_runs * case.shape.steps,
        cost_s=k * (cal.case_overhead_s * machine_factor + whole_runs * run_s),
    )


def wall_seconds(costs_s: Sequence[float], workers: int, startup_s: float) -> float:
    """The wall-clock of cases costing ``costs_s`` [s] on ``workers`` processes [s]: the
    start-up, then the cases shared out (each worker takes the next case when it is free), the
    workers' last cases ending at spread-out times: ``startup + max(Σ/j + mean·(j/(j+1) − ½),
    longest)`` (the expected last of j finishes spread over a case's length, beyond their
    mean), or ``startup + longest`` when every case has a worker of its own. (The committed
    308-case slices: Σ case wall / (2 · wall) = 0.999; the 16-case bench study 0.86–0.94.)"""
    n = len(costs_s)
    if n == 0:
        return 0.0
    total = float(sum(costs_s))
    longest = float(max(costs_s))
    j = max(1, int(workers))
    if n <= j:
        return startup_s + longest
    tail = (total / n) * (j / (j + 1) - 0.5)
    return startup_s + max(total / j + tail, longest)


def slices_needed(
    costs_s: Sequence[float], workers: int, max_time_s: float | None, startup_s: float
) -> int | None:
    """How many ``rq run --max-time`` runs the cases need: each starts cases for
    ``max_time_s`` after its start-up and finishes the ones running then (half a case per
    worker on average), so it does ``j · (max_time − startup + mean / 2)`` of case time. 1
    without ``max_time_s``; None when ``max_time_s`` does not cover the start-up."""
    n = len(costs_s)
    if max_time_s is None or n == 0:
        return 1 if n or max_time_s is None else 0
    if max_time_s <= startup_s:
        return None
    total = float(sum(costs_s))
    j = max(1, min(int(workers), n))
    if wall_seconds(costs_s, j, startup_s) <= max_time_s:
        return 1
    per_slice = j * (max_time_s - startup_s + 0.5 * total / n)
    return max(1, math.ceil(total / per_slice - 1e-9))


@dataclass(frozen=True)
class SpeedCost:
    """The cost of one speed's cases."""

    speed_kmh: float
    cases: int
    runs: float
    coupled_s: float
    core_hours: float


@dataclass(frozen=True)
class StudyEstimate:
    """A study's expected cost (:func:`estimate_cases`)."""

    cases: int
    realizations: int
    runs_expected: float
    runs_max: int
    coupled_seconds: float
    """Expected simulated coupled seconds (safe runs whole, unsafe ones their share) [s]."""
    coupled_seconds_whole: float
    """The same if every expected run went to its window's end [s]."""
    steps: float
    core_hours: float
    workers: int
    wall_hours: float
    parallel_efficiency: float
    """Σ case time / (workers · wall)."""
    max_time_s: float | None
    slices: int | None
    case_mean_s: float
    case_max_s: float
    by_speed: tuple[SpeedCost, ...]
    machine_factor: float
    machine_source: str
    """``stored`` (the calibration machine), ``measured`` (``--calibrate``) or ``given``."""
    calibration: CostCalibration = field(default_factory=lambda: CALIBRATION)


def estimate_cases(
    cases: Sequence[CaseInput],
    workers: int,
    max_time_s: float | None = None,
    cal: CostCalibration | None = None,
    machine_factor: float = 1.0,
    machine_source: str = "stored",
) -> StudyEstimate:
    """The expected cost of ``cases`` at ``workers`` processes (:class:`StudyEstimate`)."""
    cal = cal or CALIBRATION
    costs = [case_cost(c, cal, machine_factor) for c in cases]
    case_s = [c.cost_s for c in costs]
    total = float(sum(case_s))
    n = len(costs)
    j = max(1, int(workers))
    startup = cal.startup_s * machine_factor
    wall = wall_seconds(case_s, j, startup)
    speeds: dict[float, list[CaseCost]] = {}
    for c in costs:
        speeds.setdefault(c.speed_kmh, []).append(c)
    whole = sum(max(1, c.realizations) * c.runs.total * c.shape.coupled_s for c in cases)
    return StudyEstimate(
        cases=n,
        realizations=max((c.realizations for c in cases), default=1),
        runs_expected=float(sum(c.runs for c in costs)),
        runs_max=int(sum(max(1, c.realizations) * c.runs.maximum for c in cases)),
        coupled_seconds=float(sum(c.coupled_s for c in costs)),
        coupled_seconds_whole=float(whole),
        steps=float(sum(c.steps for c in costs)),
        core_hours=total / 3600.0,
        workers=j,
        wall_hours=wall / 3600.0,
        parallel_efficiency=total / (min(j, max(n, 1)) * wall) if wall > 0 else math.nan,
        max_time_s=max_time_s,
        slices=slices_needed(case_s, j, max_time_s, startup),
        case_mean_s=total / n if n else math.nan,
        case_max_s=max(case_s) if case_s else math.nan,
        by_speed=tuple(
            SpeedCost(
                speed_kmh=v,
                cases=len(cs),
                runs=float(sum(c.runs for c in cs)),
                coupled_s=float(sum(c.coupled_s for c in cs)),
                core_hours=float(sum(c.cost_s for c in cs)) / 3600.0,
            )
            for v, cs in sorted(speeds.items())
        ),
        machine_factor=machine_factor,
        machine_source=machine_source,
        calibration=cal,
    )


def case_inputs_from_tasks(
    tasks: Mapping[tuple[int, int, int], Any], cal: CostCalibration | None = None
) -> list[CaseInput]:
    """The cost inputs of a resolved study's tasks (``StudyPlan.tasks``: ``CaseTask``)."""
    out = []
    mixes: dict[Any, RunMix] = {}
    for idx, t in tasks.items():
        mix = mixes.get(t.settings)
        if mix is None:
            mix = mixes[t.settings] = expected_runs(t.settings, cal)
        if not t.stop_on_exceed and mix.stop_unsafe:
            mix = RunMix(mix.safe, mix.unsafe, mix.maximum, stop_unsafe=False)
        out.append(
            CaseInput(
                index=idx,
                speed_kmh=float(t.speed_kmh),
                shape=run_shape(
                    t.params,
                    float(t.dt_s),
                    tuple(t.window_s),
                    float(t.speed_kmh),
                    spatial=t.spatial,
                    duration_s=(len(t.accel_g) - 1) * float(t.dt_s),
                ),
                runs=mix,
                realizations=int(t.realizations),
                safe_share=safe_share(t),
            )
        )
    return out


def safe_share(task: Any) -> float:
    """:attr:`CaseInput.safe_share` of a ``CaseTask``."""
    stop = getattr(task, "safe_stop", None)
    if stop is None:
        return 1.0
    from railquake_cli.model.safe_stop import earliest_stop_s

    p = task.params
    t_stop = earliest_stop_s(
        stop, task.accel_g, float(task.dt_s), float(task.period_s), p.bridge.damping_ratio
    )
    start = float(task.window_s[0]) - p.solver.preroll_s
    length = float(task.window_s[1]) - start
    if not math.isfinite(t_stop) or length <= 0:
        return 1.0
    return min(1.0, max(0.0, (t_stop + stop.quiet_s - start) / length))


def estimate_plan(
    plan: Any,
    workers: int,
    max_time_s: float | None = None,
    cal: CostCalibration | None = None,
    machine_factor: float = 1.0,
    machine_source: str = "stored",
) -> StudyEstimate:
    """The expected cost of a resolved study (``study.plan.StudyPlan``) at ``workers``."""
    return _estimate_tasks(plan.tasks, workers, max_time_s, cal, machine_factor, machine_source)


def _estimate_tasks(
    tasks: Mapping[Any, Any],
    workers: int,
    max_time_s: float | None,
    cal: CostCalibration | None,
    machine_factor: float,
    machine_source: str,
) -> StudyEstimate:
    """:func:`estimate_cases` of a study's ``CaseTask`` mapping."""
    return estimate_cases(
        case_inputs_from_tasks(tasks, cal), workers, max_time_s, cal, machine_factor, machine_source
    )


def estimate_other_stop(
    plan: Any,
    workers: int,
    max_time_s: float | None = None,
    cal: CostCalibration | None = None,
    machine_factor: float = 1.0,
    machine_source: str = "stored",
) -> StudyEstimate | None:
    """The same study's estimate with ``search.safe_run_stop`` the other way: with the default
    rule (within the train's running range, as a run applies it) when the study has it off,
    without it when on; None where the search gives the rule nothing to do (Illinois runs every
    run to its end)."""
    import dataclasses

    if not plan.tasks or plan.settings.method != "bisection":
        return None
    on = any(t.safe_stop is not None for t in plan.tasks.values())
    if on:
        tasks = {k: dataclasses.replace(t, safe_stop=None) for k, t in plan.tasks.items()}
    else:
        from railquake_cli.study.config import SafeRunStopConfig
        from railquake_cli.study.plan import running_range_kmh

        rule = SafeRunStopConfig().rule()
        range_kmh = running_range_kmh(plan.study)
        tasks = {
            k: dataclasses.replace(t, safe_stop=rule if t.speed_kmh <= range_kmh + 1e-9 else None)
            for k, t in plan.tasks.items()
        }
    return _estimate_tasks(tasks, workers, max_time_s, cal, machine_factor, machine_source)


# --------------------------------------------------------------------------------------------
# a study stored in a results file: the time left


def stored_window(window: Any, dt_s: float, npts: int) -> tuple[tuple[float, float], bool]:
    """A record's criterion window [s] from a ``window:`` section (``WindowConfig``) without its
    samples, and whether it is exact: a fixed start and duration, and the whole record (capped
    at ``max_duration_s``), are; an Arias interval is approximated by the whole record (capped),
    an upper bound (``rq status`` scales the model to the file's finished cases, which absorbs
    it)."""
    total = (int(npts) - 1) * float(dt_s)
    if window.start_s is not None and window.duration_s is not None:
        return (float(window.start_s), float(window.start_s + window.duration_s)), True
    exact = not (window.arias_from > 0 or window.arias_to < 1)
    end = total
    if window.max_duration_s is not None:
        end = min(end, float(window.max_duration_s))
    return (0.0, end), exact


def case_inputs_from_stored(
    study: Any,
    records: Sequence[Any],
    speeds_kmh: Sequence[float],
    n_periods: int,
    cal: CostCalibration | None = None,
) -> tuple[list[CaseInput], bool]:
    """The cost inputs of every case of a study read back from its results file
    (``study.stored.stored_study``, records not opened: its parameters, window and search)
    over the file's grid (its records' ``RecordMeta``: ``dt_s``, ``npts``; its speeds; its
    number of periods); and whether every window is exact (:func:`stored_window`)."""
    from railquake_cli.study.plan import search_settings

    mix = expected_runs(search_settings(study), cal)
    spatial = study.config.ground.spatial.spatial_input()
    if study.config.search.method != "bisection":
        mix = RunMix(mix.safe, mix.unsafe, mix.maximum, stop_unsafe=False)
    k = int(study.config.search.realizations)
    out: list[CaseInput] = []
    exact = True
    for i, meta in enumerate(records):
        window, ok = stored_window(study.config.window, float(meta.dt_s), int(meta.npts))
        exact = exact and ok
        for j, v in enumerate(speeds_kmh):
            shape = run_shape(
                study.params,
                float(meta.dt_s),
                window,
                float(v),
                spatial=spatial,
                duration_s=(int(meta.npts) - 1) * float(meta.dt_s),
            )
            for kk in range(int(n_periods)):
                out.append(CaseInput((i, j, kk), float(v), shape, mix, k))
    return out, exact


@dataclass(frozen=True)
class Remaining:
    """The time left of a partial study (:func:`remaining_estimate`)."""

    cases_pending: int
    core_hours: float
    workers: int
    wall_hours: float
    ratio: float
    """The finished cases' measured time over the model's, shrunk towards 1 (the model as
    calibrated) by :data:`PRIOR_CASES` cases: what the pending cases' model time is scaled
    by."""
    cases_measured: int
    windows_exact: bool


PRIOR_CASES = 8.0
"""How many finished cases weigh as much as the calibration in :func:`remaining_estimate`."""


def remaining_estimate(
    cases: Sequence[CaseInput],
    pending: NDArray[np.bool_],
    measured_s: NDArray[np.float64],
    workers: int,
    windows_exact: bool = True,
    cal: CostCalibration | None = None,
) -> Remaining:
    """The time left of a study whose cases ``pending`` (bool over (record, speed, period)) are
    not finished, from the model scaled to the finished cases' measured wall times
    ``measured_s`` (NaN where unknown): ratio = (Σ measured + n0·m̄) / (Σ model + n0·m̄) over
    the finished cases with a time, m̄ their mean model time, n0 = :data:`PRIOR_CASES`."""
    cal = cal or CALIBRATION
    model = np.full(pending.shape, np.nan)
    for c in cases:
        model[c.index] = case_cost(c, cal).cost_s
    done = ~pending & np.isfinite(measured_s) & np.isfinite(model)
    n_done = int(np.count_nonzero(done))
    if n_done:
        m_bar = float(model[done].mean())
        ratio = (float(measured_s[done].sum()) + PRIOR_CASES * m_bar) / (
            float(model[done].sum()) + PRIOR_CASES * m_bar
        )
    else:
        ratio = 1.0
    left = [float(x) * ratio for x in model[pending & np.isfinite(model)]]
    j = max(1, int(workers))
    wall = wall_seconds(left, j, cal.startup_s * ratio) if left else 0.0
    return Remaining(
        cases_pending=int(np.count_nonzero(pending)),
        core_hours=float(sum(left)) / 3600.0,
        workers=j,
        wall_hours=wall / 3600.0,
        ratio=ratio,
        cases_measured=n_done,
        windows_exact=windows_exact,
    )
