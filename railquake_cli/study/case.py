"""One case of a study: its task (everything the case needs, picklable, sent to a worker) and
its run.

For a case (record i, speed j, period k) :func:`run_case` builds one
:class:`~railquake_cli.model.run.PreparedCase` (set up once, run ~10 times), runs the limit search
of :mod:`railquake_cli.study.search` on it, conditions the limit-state track-surface motion
(``measures:`` low-pass / resampling, :mod:`railquake_cli.measures.conditioning`) and computes its
measures with T1 = the case's period. With K realizations it does so K times and keeps the
realization at the study's quantile. It never raises: a failure is a failed
:class:`~railquake_cli.results.CaseResult`. The tasks are built once, by
:mod:`railquake_cli.study.plan`; the engine (:mod:`railquake_cli.study.engine`) fans them out.
"""

from __future__ import annotations

import dataclasses
import math
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import RunDiverged, RunFailure
from railquake_cli.measures.conditioning import Conditioning, condition_motion
from railquake_cli.results import (
    CASE_CENSORED,
    CASE_DONE,
    CASE_FAILED,
    CASE_UNSAFE_AT_ZERO,
    LIMIT_MODE_DIVERGED,
    CaseResult,
)
from railquake_cli.results.schema import as_stored
from railquake_cli.study.search import SearchSettings, find_limit


@dataclass(frozen=True)
class CaseTask:
    """Everything one case needs, picklable (sent to a worker)."""

    index: tuple[int, int, int]
    record_id: str
    accel_g: NDArray[np.float64]
    dt_s: float
    speed_kmh: float
    period_s: float
    window_s: tuple[float, float]
    params: Any  # ModelParams
    settings: SearchSettings
    measure_options: Any  # MeasureOptions
    conditioning: Conditioning
    stop_on_exceed: bool
    tail_s: float = 8.0
    realizations: int = 1
    vary: tuple[str, ...] = ("irregularity",)
    realization_quantile: float = 0.5
    definition: Any = None  # MeasureDefinition (None: the default)
    geometry_table_max_bytes: int | None = None
    """The largest geometry table the case keeps [bytes] (``execution.geometry_table_max_mib``;
    None: the model's default). Changes no result, only memory and speed."""
    safe_stop: Any = None
    """The safe-run stop (``model.safe_stop.SafeRunStop``; ``search.safe_run_stop``), None: off."""
    vertical_accel_g: NDArray[np.float64] | None = None
    """The vertical component of the record's recording [g] (``ground.vertical: record``)."""
    spatial: Any = None
    """The spatially varying transverse input (``model.spatial_input.SpatialInput``;
    ``ground.spatial``), None: uniform."""
    support_accel_g: Any = None
    """The given motions of the supports [g] (n_supports, n; ``ground.spatial.support_records``),
    None: generated from the record by ``spatial``."""

    @property
    def label(self) -> str:
        return f"{self.record_id} {self.speed_kmh:g} km/h T1 {self.period_s:g} s"

    def prepare(self, k: int = 0) -> Any:
        """The case's :class:`~railquake_cli.model.run.PreparedCase` for realization ``k``
        (:func:`realization_setup`)."""
        from railquake_cli.model.run import prepare_case

        params, offset = realization_setup(self.params, k, self.realizations, self.vary)
        spatial = self.spatial
        if spatial is not None and k > 0 and "ground_motion" in self.vary:
            # another realization of the supports' conditional simulation
            spatial = dataclasses.replace(spatial, realization=k)
        return prepare_case(
            params,
            self.accel_g,
            self.dt_s,
            self.speed_kmh,
            self.period_s,
            self.window_s,
            self.tail_s,
            entry_offset_m=offset,
            geometry_table_max_bytes=self.geometry_table_max_bytes,
            safe_stop=self.safe_stop,
            vertical_accel_g=self.vertical_accel_g,
            spatial=spatial,
            support_accel_g=self.support_accel_g,
        )


def realization_seed(seed: int, k: int) -> int:
    """The track-irregularity seed of realization ``k``: the study's own seed for k = 0 (so a
    study with one realization is the single-sample study), otherwise the first 32-bit word of
    ``numpy.random.SeedSequence([seed, k])`` (reproducible, and independent streams)."""
    if k == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(k)]).generate_state(1, dtype=np.uint32)[0])


def realization_setup(params: Any, k: int, n: int, vary: tuple[str, ...]) -> tuple[Any, float]:
    """(model parameters, train entry offset [m]) of realization k of n: the irregularity seed
    from :func:`realization_seed` when ``irregularity`` is varied, the train's starting position
    moved by k/n of a span when ``entry_phase`` is varied (k = 0: the study's own set-up)."""
    if k == 0:
        return params, 0.0
    if "irregularity" in vary:
        track = params.track.with_overrides({"seed": realization_seed(params.track.seed, k)})
        params = dataclasses.replace(params, track=track)
    offset = (k / n) * params.bridge.span_m if "entry_phase" in vary else 0.0
    return params, float(offset)


def _realization_order(results: list[CaseResult]) -> list[int]:
    """Realizations ordered by limit (a case unsafe at zero counts as 0, a censored one as its
    bound)."""

    def key(r: int) -> float:
        res = results[r]
        if res.state == CASE_UNSAFE_AT_ZERO:
            return 0.0
        return float(res.limit_pga_g)

    return sorted(range(len(results)), key=lambda r: (key(r), r))


def run_case(task: CaseTask) -> tuple[tuple[int, int, int], CaseResult]:
    """Run one case's limit search (for each realization); never raises (a failure is a failed
    CaseResult).

    With K realizations the case's limit state is the realization at the
    ``realization_quantile`` of their limits (numpy's "lower" rule: position ⌊q·(K−1)⌋ of the
    sorted limits, so K = 3, q = 0.5 is the median one, and K = 2 the lower one): an actual run,
    whose limit, measures and track record belong together. Every realization's limit, state,
    measures and evaluation count are kept. Any failed realization fails the case."""
    if task.realizations <= 1:
        return task.index, _run_one(task, 0)
    t0 = time.perf_counter()
    results = [_run_one(task, k) for k in range(task.realizations)]
    failed = [k for k, r in enumerate(results) if r.state == CASE_FAILED]
    names = list(results[0].measures) if results[0].measures else []
    for r in results:
        if r.measures:
            names = list(r.measures)
            break
    meas = np.full((task.realizations, len(names)), np.nan)
    for k, r in enumerate(results):
        for q, m in enumerate(names):
            if m in r.measures:
                meas[k, q] = float(r.measures[m])
    extra: dict[str, Any] = dict(
        realization_limit_pga_g=np.array([r.limit_pga_g for r in results], dtype=np.float64),
        realization_state=np.array([r.state for r in results], dtype=np.int8),
        realization_n_evaluations=np.array([r.n_evaluations for r in results], dtype=np.int16),
        realization_measures=meas,
        realization_measure_names=tuple(names),
        realization_track=_realization_tracks(results),
    )
    wall = time.perf_counter() - t0
    if failed:
        k = failed[0]
        return task.index, dataclasses.replace(
            results[k],
            wall_s=wall,
            message=f"realization {k} of {task.realizations}: {results[k].message}",
            realization_chosen=k,
            **extra,
        )
    order = _realization_order(results)
    pos = int(math.floor(task.realization_quantile * (task.realizations - 1) + 1e-12))
    chosen = order[pos]
    base = results[chosen]
    note = f"realization {chosen} of {task.realizations} (quantile {task.realization_quantile:g})"
    return task.index, dataclasses.replace(
        base,
        wall_s=wall,
        message="; ".join(x for x in (note, base.message) if x),
        realization_chosen=chosen,
        **extra,
    )


def _realization_tracks(results: list[CaseResult]) -> NDArray[np.float64]:
    """(K, 6, n) every realization's stored track motion (absolute a, v, d, then relative a, v,
    d; NaN where a realization has none, e.g. one unsafe at zero)."""
    from railquake_cli.results.schema import REALIZATION_TRACK_COMPONENTS

    n = max(r.track_accel_mps2.size for r in results)
    out = np.full((len(results), 6, n), np.nan)
    for k, r in enumerate(results):
        m = r.track_accel_mps2.size
        if not m:
            continue
        for c, name in enumerate(REALIZATION_TRACK_COMPONENTS):
            x = getattr(r, name)
            if x.size == m:
                out[k, c, :m] = x
    return out


def _run_one(task: CaseTask, k: int) -> CaseResult:
    """One realization's limit search of a case (the body of :func:`run_case`)."""
    t0 = time.perf_counter()
    history: Any = None
    notes: list[str] = []
    try:
        from railquake_cli.measures.definition import (
            MeasureDefinition,
            limit_state_measures,
            vertical_measures,
        )

        case = task.prepare(k)
        nonconverged = [0, 0]
        diverged: list[float] = []
        count_diverged = task.settings.on_diverged == "unsafe"

        def unsafe_diverged(pga_g: float, exc: RunDiverged) -> tuple[bool, float, Any]:
            # search.on_diverged: unsafe — the car body left its suspension's range before the
            # criterion fired: a derailment; the limit's mode is "diverged" when it brackets it
            exceedances[float(pga_g)] = {
                "mode": LIMIT_MODE_DIVERGED,
                "wheel": "",
                "time_s": exc.time_s,
            }
            diverged.append(float(pga_g))
            return True, math.inf, None

        def evaluate(pga_g: float) -> tuple[bool, float, Any]:
            try:
                run = case.run(pga_g, stop_on_exceed=task.stop_on_exceed)
            except RunFailure as exc:
                if task.stop_on_exceed:
                    if count_diverged and isinstance(exc, RunDiverged):
                        return unsafe_diverged(pga_g, exc)
                    raise
                # run to the end (Illinois), the train left the track and the run diverged:
                # the early-stopping run gives the verdict; its max Q/P is not the run's
                try:
                    run = case.run(pga_g, stop_on_exceed=True)
                except RunDiverged as again:
                    if count_diverged:
                        return unsafe_diverged(pga_g, again)
                    raise
                if not run.criterion_exceeded:
                    raise
                exceedances[float(pga_g)] = run.exceedance
                return True, math.inf, run
            if run.nonconverged_steps:
                nonconverged[0] += run.nonconverged_steps
                nonconverged[1] += 1
            if run.criterion_exceeded:
                exceedances[float(pga_g)] = run.exceedance
            return run.criterion_exceeded, run.max_qp, run

        exceedances: dict[float, Any] = {}
        outcome = find_limit(evaluate, task.settings)
        # the limit's mode: how the criterion fired in the smallest unsafe run (the bracket's
        # upper end)
        mode = exceedances.get(float(outcome.bracket_g[1])) or {}
        history = outcome.history_array()
        if diverged:
            notes.append(
                f"{len(diverged)} of {outcome.n_evaluations} runs diverged and counted as "
                f"unsafe (search.on_diverged), the lowest at {min(diverged):g} g"
            )
        if nonconverged[0]:
            notes.append(
                f"{nonconverged[0]} integration steps did not converge in {nonconverged[1]} of "
                f"{outcome.n_evaluations} runs (solver.max_iterations)"
            )
        if outcome.status == "unsafe_at_zero":
            zero = [e for e in outcome.history if e.pga_g == 0.0]
            qp0 = zero[-1].max_qp if zero else math.nan
            what = (
                "the run diverged with no earthquake (search.on_diverged: unsafe)"
                if 0.0 in diverged
                else f"criterion exceeded with no earthquake (max Q/P {qp0:.3g})"
            )
            return CaseResult(
                state=CASE_UNSAFE_AT_ZERO,
                history=history,
                n_evaluations=outcome.n_evaluations,
                wall_s=time.perf_counter() - t0,
                message="; ".join(
                    [
                        f"{what}: the train, track irregularity or criterion is wrong for this "
                        "speed",
                        *notes,
                    ]
                ),
            )
        run = outcome.payload
        tr = case.track_record(run)
        (accel, vel, disp, r_accel, r_vel, r_disp), dt = condition_motion(
            (tr.accel_mps2, tr.velocity_mps, tr.displacement_m, *tr.relative),
            tr.dt_s,
            task.conditioning,
        )
        accel, vel, disp = as_stored(accel), as_stored(vel), as_stored(disp)
        r_accel, r_vel, r_disp = as_stored(r_accel), as_stored(r_vel), as_stored(r_disp)
        measures = limit_state_measures(
            (accel, vel, disp),
            (r_accel, r_vel, r_disp),
            dt,
            task.period_s,
            task.measure_options,
            task.definition if task.definition is not None else MeasureDefinition(),
        )
        vertical: dict[str, Any] = {}
        if tr.has_vertical:
            (v_acc, v_vel, v_disp), _ = condition_motion(
                (tr.vertical_accel_mps2, tr.vertical_velocity_mps, tr.vertical_displacement_m),
                tr.dt_s,
                task.conditioning,
            )
            v_acc, v_vel, v_disp = as_stored(v_acc), as_stored(v_vel), as_stored(v_disp)
            b = case.bridge
            period_v = 2.0 * math.pi / float(b.omega_rps[b.vert_offset])
            measures = {
                **measures,
                **vertical_measures((v_acc, v_vel, v_disp), dt, period_v, task.measure_options),
            }
            vertical = {
                "track_v_accel_mps2": v_acc,
                "track_v_velocity_mps": v_vel,
                "track_v_displacement_m": v_disp,
            }
        state = CASE_CENSORED if outcome.status == "censored" else CASE_DONE
        if state == CASE_CENSORED:
            notes.insert(0, f"safe at the search bound {outcome.limit_pga_g:g} g")
        return CaseResult(
            state=state,
            limit_pga_g=outcome.limit_pga_g,
            max_qp_at_limit=outcome.max_qp_at_limit,
            measures=measures,
            track_accel_mps2=accel,
            track_velocity_mps=vel,
            track_displacement_m=disp,
            track_rel_accel_mps2=r_accel,
            track_rel_velocity_mps=r_vel,
            track_rel_displacement_m=r_disp,
            track_dt_s=dt,
            history=history,
            n_evaluations=outcome.n_evaluations,
            wall_s=time.perf_counter() - t0,
            message="; ".join(notes),
            limit_mode=str(mode.get("mode", "")),
            limit_mode_wheel=str(mode.get("wheel", "")),
            limit_mode_time_s=float(mode.get("time_s", math.nan)),
            **vertical,
        )
    except Exception as exc:  # recorded, the study goes on
        text = str(exc).splitlines()[0] if str(exc) else ""
        where = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
        at = f" [{Path(where.filename).name}:{where.lineno}]" if where is not None else ""
        return CaseResult(
            state=CASE_FAILED,
            history=history if history is not None else np.zeros((0, 3)),
            n_evaluations=0 if history is None else int(history.shape[0]),
            wall_s=time.perf_counter() - t0,
            message=f"{type(exc).__name__}: {text}{at}",
        )
