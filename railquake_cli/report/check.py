"""``rq check``: a designer's track-surface record measured as the study measured its limit
states, and compared with the limit of the same definition.

:func:`check_track_record` reads the record (an AT2 or CSV acceleration, optionally its VT2 and
DT2), conditions it as the study conditioned its track accelerations (unless told not to, or it
was exported by ``rq track`` and is already conditioned), computes the measure with the study's
measure options and T1 = T, and returns a :class:`TrackCheck`: the verdict, the limit at that
speed and period, the derailment probability and how each was obtained. Its
:meth:`TrackCheck.document` is what ``rq check --json`` prints; ``report.tables.check_table`` the
table. Errors are railquake errors (InputError, RecordError: exit 2 at the CLI); nothing here
prints.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from railquake_cli.report.documents import interpolation_note, measure_at_period
from railquake_cli.results.track import TRACK_TITLE_PREFIX

if TYPE_CHECKING:
    from railquake_cli.reduce import CheckVerdict, SpeedLimit, StudyReduction
    from railquake_cli.reduce.bootstrap import DerailmentProbability
    from railquake_cli.results import StudyResults

CONDITIONS = ("auto", "study", "none")
"""``condition`` of :func:`check_track_record`: as the study except files written by ``rq track``
(auto), as the study (study), not at all (none)."""


@dataclass(frozen=True)
class TrackCheck:
    """A track-surface record against the limit at one period and speed."""

    measure: str
    measure_from: str
    """Where the measure comes from: ``--measure`` or the recommended band at the period."""
    unit: str
    period_s: float
    speed_kmh: float
    verdict: CheckVerdict
    limit: SpeedLimit
    """The limit's statistics at the speed (and the studied speed that governs it)."""
    interpolated: bool
    interpolation_note: str | None
    """Between which studied periods the limit is interpolated (None: a studied period)."""
    probability: DerailmentProbability
    record: str
    """The record's path, as given."""
    described: str
    """The record's path with its format and unit (``deck.csv (CSV, g)``)."""
    dt_s: float
    npts: int
    measure_options: str
    """Whose measure options were used, in words."""
    conditioning: str
    """How the record was conditioned, in words."""
    velocity_given: bool
    """Velocity and displacement were given (VT2, DT2), not integrated from rest."""
    results: str

    def document(self) -> dict[str, Any]:
        """What ``rq check --json`` prints (before NaN becomes null)."""
        verdict, pd = self.verdict, self.probability
        return {
            "measure": self.measure,
            "value": verdict.value,
            "limit": verdict.limit,
            "ratio": verdict.ratio,
            "exceeded": verdict.exceeded,
            "p_derailment": pd.p,
            "p_derailment_ci90": list(pd.ci90),
            "fragility_theta": pd.theta,
            "fragility_beta": pd.beta,
            "unit": self.unit,
            "period_s": self.period_s,
            "speed_kmh": self.speed_kmh,
            "governing_speed_kmh": self.limit.governing_speed_kmh,
            "measure_from": self.measure_from,
            "interpolated": self.interpolated,
            "record": self.record,
            "dt_s": self.dt_s,
            "npts": self.npts,
            "measure_options": self.measure_options,
            "conditioning": self.conditioning,
            "velocity_displacement": "given" if self.velocity_given else "integrated from rest",
            "results": self.results,
        }


def check_track_record(
    res: StudyResults,
    red: StudyReduction,
    track_record: str,
    period_s: float,
    speed_kmh: float,
    *,
    measure: str | None = None,
    units: str | None = None,
    condition: str = "auto",
    velocity_path: str | None = None,
    displacement_path: str | None = None,
) -> TrackCheck:
    """Measure ``track_record`` as the study of ``res`` measured its limit states and compare it
    with the limit at ``period_s`` and ``speed_kmh`` (``red``: ``reduce_results(res)``).

    ``measure``: instead of the recommended band's at the period; ``units``: of a CSV record's
    acceleration column (``g`` or ``m/s2``); ``condition``: one of :data:`CONDITIONS`;
    ``velocity_path``, ``displacement_path``: the record's VT2 and DT2 (both or neither), whose
    peaks are then PV and PD instead of the acceleration's integrals from rest.
    """
    import numpy as np

    from railquake_cli.measures import intensity_measures
    from railquake_cli.records import (
        check_measurable,
        read_track_record,
        read_velocity_displacement,
    )
    from railquake_cli.reduce import check_against_limit, limits_at_period
    from railquake_cli.reduce.bootstrap import derailment_probability
    from railquake_cli.study.stored import study_conditioning, study_measure_options

    name, origin = measure_at_period(red, period_s, measure)
    at = limits_at_period(red.limits, period_s, name)
    lim = at.at_speed(speed_kmh)
    accel, dt, described, title = read_track_record(track_record, units)
    check_measurable(accel, dt, period_s, track_record)
    vel, disp = read_velocity_displacement(velocity_path, displacement_path, accel.size, dt)
    options, options_note = study_measure_options(res)
    cond, cond_note = study_conditioning(res)
    exported = title.startswith(TRACK_TITLE_PREFIX)
    if condition == "none" or (condition == "auto" and exported):
        cond = None
        cond_note = "none" + (" (exported by `rq track`: already conditioned)" if exported else "")
    if cond is not None:
        from railquake_cli.measures.conditioning import condition_motion

        if vel is not None and disp is not None:
            (accel, vel, disp), dt = condition_motion((accel, vel, disp), dt, cond)
        else:
            (accel,), dt = condition_motion((accel,), dt, cond)
    values = intensity_measures(accel, dt, period_s, options, velocity_mps=vel, displacement_m=disp)
    verdict = check_against_limit(values[name], lim.minimum)
    note = interpolation_note(at, red.limits.periods_s)
    pd = derailment_probability(
        red.used_values,
        int(np.flatnonzero(red.limits.speeds_kmh == lim.governing_speed_kmh)[0]),
        (at.point.lower_index, at.point.upper_index),
        at.point.weight,
        red.limits.measure_index(name),
        float(values[name]),
    )
    return TrackCheck(
        measure=name,
        measure_from=origin,
        unit=at.unit,
        period_s=period_s,
        speed_kmh=speed_kmh,
        verdict=verdict,
        limit=lim,
        interpolated=at.point.interpolated,
        interpolation_note=note,
        probability=pd,
        record=str(track_record),
        described=described,
        dt_s=dt,
        npts=int(len(accel)),
        measure_options=options_note,
        conditioning=cond_note,
        velocity_given=vel is not None,
        results=str(res.path),
    )
