"""The train's running range (DESIGN.md §2.1): the linear critical speed, and the quiet, irregular
bridge per speed — the subcritical hunting that the eigenvalues miss (``rq train stability``).

The quiet-bridge run is a study case with no earthquake: the train crosses the bridge of period
T1 (default 0.3 s) on the study's track irregularity for ``duration_s``, the ground at rest. Per
speed it reports the largest Q/P, the wheel–rail lateral displacement's rms (worst wheelset,
the largest 2-s rms in the second half of the run, where a limit cycle has settled: about 8 mm
in the hunting limit cycle of crh2-liu2021 at 400 km/h, 2–6 mm without it), the dominant
frequency of that motion, and the instability criterion of EN 14363 / UIC 518: the sliding rms
over 100 m of track of the sum of a wheelset's guiding forces ΣY, band-passed to f0 ± 2 Hz
(f0 the dominant frequency of ΣY), against (ΣY)_lim / 2 with Prud'homme's
(ΣY)_lim = 10 kN + 2·Q0/3 (2·Q0 the static axle load in kN). That criterion is written for
measured forces; the knife-edge model's hunting is a flange-to-flange limit cycle whose ΣY can
stay below it (crh2-liu2021 at 400 km/h: 14.8 kN against 22.1 kN while the wheelsets swing
across the whole clearance), so a second criterion flags the limit cycle itself: the 2-s rms of
the wheel–rail lateral displacement at least clearance/√2, the rms of a sine whose amplitude
reaches the flange. ``hunting`` is either criterion; ``unsafe`` is the derailment criterion
(Q/P) exceeded in the run.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

QUIET_PERIOD_S = 0.3
QUIET_DURATION_S = 60.0
SIGMA_Y_WINDOW_M = 100.0  # EN 14363 / UIC 518: sliding rms over 100 m
SIGMA_Y_STEP_M = 10.0  # ... in steps of 10 m
SIGMA_Y_BAND_HZ = 2.0  # band-pass f0 ± 2 Hz
RMS_WINDOW_S = 2.0


@dataclass(frozen=True)
class QuietRun:
    """One speed on the quiet, irregular bridge."""

    speed_kmh: float
    max_qp: float
    time_of_max_s: float
    rms_dy_mm: float  # largest 2-s rms of the wheel–rail lateral displacement, second half
    dominant_hz: float
    sigma_y_rms_kN: float  # largest sliding 100-m rms of ΣY (band-passed f0 ± 2 Hz), any wheelset
    sigma_y_limit_kN: float  # (ΣY)_lim / 2
    sigma_y_exceeded: bool
    limit_cycle: bool  # rms_dy >= flange clearance / √2
    hunting: bool
    unsafe: bool

    def as_dict(self) -> dict[str, Any]:
        return {k: _plain(v) for k, v in dataclasses.asdict(self).items()}


def _plain(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def sigma_y_limit_kN(params: Any) -> float:
    """(ΣY)_lim / 2 = (10 + 2·Q0/3) / 2 kN, 2·Q0 = the static axle load [kN]."""
    axle_kN = 2.0 * params.train.static_wheel_load_N / 1e3
    return 0.5 * (10.0 + axle_kN / 3.0)


def sliding_rms_band(
    x: NDArray[np.float64], dt_s: float, speed_mps: float, f0_hz: float
) -> NDArray[np.float64]:
    """The sliding rms over :data:`SIGMA_Y_WINDOW_M` of track, every :data:`SIGMA_Y_STEP_M`, of
    ``x`` band-passed to f0 ± :data:`SIGMA_Y_BAND_HZ` (an FFT mask: zero outside the band)."""
    spec = np.fft.rfft(x - x.mean())
    f = np.fft.rfftfreq(x.size, dt_s)
    spec[(f < f0_hz - SIGMA_Y_BAND_HZ) | (f > f0_hz + SIGMA_Y_BAND_HZ)] = 0.0
    y = np.fft.irfft(spec, n=x.size)
    n = max(1, int(round(SIGMA_Y_WINDOW_M / speed_mps / dt_s)))
    step = max(1, int(round(SIGMA_Y_STEP_M / speed_mps / dt_s)))
    if n >= y.size:
        return np.array([float(np.sqrt(np.mean(y**2)))])
    c = np.concatenate([[0.0], np.cumsum(y**2)])
    starts = np.arange(0, y.size - n + 1, step)
    return np.sqrt((c[starts + n] - c[starts]) / n)


def dominant_frequency(x: NDArray[np.float64], dt_s: float) -> float:
    """The frequency of the largest FFT amplitude of ``x`` without its mean [Hz]."""
    if x.size < 4:
        return math.nan
    a = np.abs(np.fft.rfft(x - x.mean()))
    f = np.fft.rfftfreq(x.size, dt_s)
    return float(f[int(np.argmax(a[1:])) + 1])


def window_rms(dy_m: NDArray[np.float64], step_s: float, start: int = 0) -> list[float]:
    """The rms of the wheel–rail lateral displacement ``dy_m`` (samples × wheelsets, at
    ``step_s``) over consecutive :data:`RMS_WINDOW_S` windows from sample ``start``: per window
    the worst wheelset's [m]. Only whole windows, except one shorter window where not even one
    fits."""
    n2 = max(1, int(round(RMS_WINDOW_S / step_s)))
    return [
        float(np.sqrt(np.mean(dy_m[i : i + n2] ** 2, axis=0)).max())
        for i in range(start, max(start + 1, len(dy_m) - n2 + 1), n2)
    ]


def quiet_run(
    params: Any,
    speed_kmh: float,
    period_s: float = QUIET_PERIOD_S,
    duration_s: float = QUIET_DURATION_S,
) -> QuietRun:
    """The train on the quiet, irregular bridge at one speed (see the module's docstring)."""
    return quiet_run_with_histories(params, speed_kmh, period_s, duration_s)[0]


def quiet_run_with_histories(
    params: Any,
    speed_kmh: float,
    period_s: float = QUIET_PERIOD_S,
    duration_s: float = QUIET_DURATION_S,
) -> tuple[QuietRun, dict[str, NDArray[np.float64]]]:
    """:func:`quiet_run` and the run's histories (``time_s``, ``wheel_rail_dy_m``, ``Q_N``, ...:
    :class:`~railquake_cli.model.run.RunResult`), for a study that reads more of the run."""
    from railquake_cli.model.run import prepare_case

    dt = 0.01
    record = np.zeros(int(round(duration_s / dt)) + 1)
    record[1] = 1.0  # any nonzero record: it is scaled to a PGA of 0, only its length counts
    case = prepare_case(params, record, dt, speed_kmh, period_s, None, tail_s=0.0)
    run = case.run(0.0, stop_on_exceed=False, histories=True)
    h = run.histories or {}
    t, dy, q = h["time_s"], h["wheel_rail_dy_m"], h["Q_N"]
    step = float(t[1] - t[0])
    rms = window_rms(dy, step, len(t) // 2)
    worst = int(np.argmax(np.abs(dy).max(axis=0)))
    v = speed_kmh / 3.6
    sigma = 0.0
    # ΣY of wheelset g: the left wheel's outward force minus the right wheel's (Q_i outward)
    for g in range(q.shape[1] // 2):
        s = (q[:, 2 * g] - q[:, 2 * g + 1]) / 1e3
        f0 = dominant_frequency(s, step)
        if math.isfinite(f0):
            sigma = max(sigma, float(sliding_rms_band(s, step, v, f0).max()))
    limit = sigma_y_limit_kN(params)
    cycle = max(rms) >= params.contact.flange_clearance_m / math.sqrt(2.0)
    quiet = QuietRun(
        speed_kmh=float(speed_kmh),
        max_qp=float(run.max_qp),
        time_of_max_s=float(run.time_of_max_s),
        rms_dy_mm=1e3 * max(rms),
        dominant_hz=dominant_frequency(dy[:, worst], step),
        sigma_y_rms_kN=sigma,
        sigma_y_limit_kN=limit,
        sigma_y_exceeded=sigma > limit,
        limit_cycle=bool(cycle),
        hunting=bool(sigma > limit or cycle),
        unsafe=bool(run.criterion_exceeded),
    )
    return quiet, h


def stability_report(
    params: Any,
    speeds_kmh: Sequence[float],
    period_s: float = QUIET_PERIOD_S,
    duration_s: float = QUIET_DURATION_S,
    v_max_kmh: float = 800.0,
) -> dict[str, Any]:
    """The ``rq train stability`` document: the linear critical speed (eigenvalues of one car
    on rigid, smooth track; None when stable to ``v_max_kmh``), its frequency and mode, and a
    :class:`QuietRun` per speed."""
    from railquake_cli.model.stability import critical_speed

    cs = critical_speed(params.train, params.contact, v_max=v_max_kmh)
    stable = not math.isfinite(cs.speed_kmh)
    runs = [quiet_run(params, float(v), period_s, duration_s) for v in speeds_kmh]
    return {
        "linear_critical_speed_kmh": None if stable else round(cs.speed_kmh, 1),
        "linear_stable_to_kmh": v_max_kmh if stable else None,
        "hunting_frequency_hz": None if stable else round(cs.frequency_hz, 3),
        "hunting_mode": list(cs.dominant_dofs),
        "quiet_bridge": {
            "period_s": period_s,
            "duration_s": duration_s,
            "track": dataclasses.asdict(params.track),
            "cars": params.train.cars,
        },
        "sigma_y_limit_kN": round(sigma_y_limit_kN(params), 3),
        "speeds": [r.as_dict() for r in runs],
        "runs_without_hunting_to_kmh": _clean_to(runs),
    }


def _clean_to(runs: Sequence[QuietRun]) -> float | None:
    """The highest speed up to which every quiet run (in increasing speed) neither hunts nor
    derails (None: the first one does)."""
    best = None
    for r in sorted(runs, key=lambda r: r.speed_kmh):
        if r.hunting or r.unsafe:
            break
        best = r.speed_kmh
    return best


SETTABLE_SECTIONS = ("train", "contact", "track")


def preset_params(preset_name: str, settings: Sequence[tuple[str, Any]] = ()) -> Any:
    """The model parameters of train preset ``preset_name`` with ``settings``
    (``("train.c_yaw_Nspm", 2e5)``, ...; sections :data:`SETTABLE_SECTIONS`) applied field by
    field; InputError naming a bad key or value."""
    from railquake_cli.errors import InputError, ParameterError
    from railquake_cli.model.presets import load_preset

    params = load_preset(preset_name).model_params()
    by: dict[str, dict[str, Any]] = {}
    for key, value in settings:
        section, _, name = key.partition(".")
        if section not in SETTABLE_SECTIONS or not name or "." in name:
            raise InputError(
                f"--set {key}: expected SECTION.KEY=VALUE with SECTION one of "
                f"{', '.join(SETTABLE_SECTIONS)}"
            )
        by.setdefault(section, {})[name] = value
    parts = {}
    for section, values in by.items():
        try:
            parts[section] = getattr(params, section).with_overrides(values)
        except ParameterError as exc:
            raise InputError(f"--set: {exc}") from None
    return dataclasses.replace(params, **parts)
