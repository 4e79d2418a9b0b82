"""A vehicle damper as vehicle-dynamics practice models it: a Maxwell element, a series (joint,
oil) stiffness k_s in line with a damper whose force is a piecewise-linear, odd function of its
own stroke rate (a blow-off: a steep first slope up to a breakpoint, a flatter one above it), with
one internal state, the element's force. A linear dashpot is the special case of no series
stiffness and a two-point law.

The element's law lives here once, for every part that needs it (the integrator's kernel and its
numpy twin, the stability analysis, ``rq train show``), as the public CRH380A code keeps its
damper law in one function (``NonLinear_DampingForce_v4.m``).

Equations (x: the stroke between the attachment points; x_d: the damper's own stroke; F the
force, positive in extension):

    F = k_s (x − x_d),    F = f(ẋ_d)   ⇒   Ḟ = k_s (ẋ − g(F)),   g = f⁻¹

f is odd, increasing and piecewise linear, so g is too. For a linear law f(v) = c·v the element
under a harmonic stroke x = X sin ωt has, in its steady state, the in-phase (spring) and
quadrature (damping) coefficients

    K'(ω) = k_s c² ω² / (k_s² + c² ω²),    C'(ω) = c k_s² / (k_s² + c² ω²)

(:func:`maxwell_equivalent`); the corner frequency k_s / (2πc) separates the damper-like range
below it from the spring-like range above it.

Time integration (:func:`maxwell_force_step`): the trapezoidal rule on Ḟ = k_s (ẋ − g(F)), solved
exactly for F_{n+1} (the left side F + ½Δt·k_s·g(F) is piecewise linear and increasing, so one
pass over the law's segments finds the root). The rule is A-stable and second order; for the
published dampers k_s/c Δt ≪ 1 at the model's steps (k_s/c ≈ 3.6 s⁻¹ for the CRH380A yaw
damper's first stage, ≈ 700 s⁻¹ for its secondary lateral damper's second), so its lack of
L-stability does not show.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import ParameterError


@dataclass(frozen=True)
class DamperLaw:
    """An odd, increasing, piecewise-linear force–stroke-rate law F = f(v).

    ``rates_mps`` and ``forces_N`` are the law's points for v ≥ 0, starting at (0, 0), rates
    strictly increasing, forces increasing; beyond the last point the last slope continues. The
    law is odd: f(−v) = −f(v)."""

    rates_mps: tuple[float, ...]
    forces_N: tuple[float, ...]

    def __post_init__(self) -> None:
        v, f = self.rates_mps, self.forces_N
        if len(v) != len(f) or len(v) < 2:
            raise ParameterError(
                f"damper law: {len(v)} rates and {len(f)} forces; expected two or more points"
            )
        if v[0] != 0.0 or f[0] != 0.0:
            raise ParameterError("damper law: the first point must be (0 m/s, 0 N)")
        if any(not (math.isfinite(a) and math.isfinite(b)) for a, b in zip(v, f, strict=True)):
            raise ParameterError("damper law: every rate and force must be finite")
        if any(b <= a for a, b in zip(v, v[1:], strict=False)):
            raise ParameterError("damper law: the stroke rates must increase strictly")
        if any(b <= a for a, b in zip(f, f[1:], strict=False)):
            raise ParameterError("damper law: the forces must increase strictly")

    @classmethod
    def linear(cls, c_Nspm: float) -> DamperLaw:
        """A linear dashpot F = c·v [N·s/m]."""
        if not (math.isfinite(c_Nspm) and c_Nspm > 0):
            raise ParameterError(f"damper: c = {c_Nspm!r} N·s/m; expected a number > 0")
        return cls((0.0, 1.0), (0.0, float(c_Nspm)))

    @classmethod
    def blow_off(cls, c1_Nspm: float, v_break_mps: float, c2_Nspm: float) -> DamperLaw:
        """Slope c1 up to the breakpoint ``v_break_mps``, c2 above it (the published form:
        e.g. 2.4525e6 N·s/m to 0.004 m/s, then 49.95e3 N·s/m)."""
        f_break = c1_Nspm * v_break_mps
        return cls((0.0, v_break_mps, v_break_mps + 1.0), (0.0, f_break, f_break + c2_Nspm))

    @property
    def slopes_Nspm(self) -> tuple[float, ...]:
        """The law's slopes, segment by segment (the last continues beyond the last point)."""
        v, f = self.rates_mps, self.forces_N
        return tuple((f[i + 1] - f[i]) / (v[i + 1] - v[i]) for i in range(len(v) - 1))

    def force(self, rate_mps: float) -> float:
        """f(v) [N]."""
        return _odd_interp(rate_mps, self.rates_mps, self.forces_N)

    def rate(self, force_N: float) -> float:
        """g(F) = f⁻¹(F) [m/s]: the damper's own stroke rate under force F."""
        return _odd_interp(force_N, self.forces_N, self.rates_mps)


def _odd_interp(x: float, xs: Sequence[float], ys: Sequence[float]) -> float:
    """The odd, piecewise-linear function through (xs, ys) for x ≥ 0, extended by its last
    slope (:func:`odd_interp`, the kernels' one form, run by the interpreter)."""
    return float(odd_interp.py_func(x, xs, ys, len(xs)))


@dataclass(frozen=True)
class MaxwellDamper:
    """A damper with series stiffness: ``series_stiffness_Npm`` in line with ``law``
    (None: no series stiffness, the law acts on the stroke rate directly)."""

    law: DamperLaw
    series_stiffness_Npm: float | None = None

    def __post_init__(self) -> None:
        k = self.series_stiffness_Npm
        if k is not None and not (math.isfinite(k) and k > 0):
            raise ParameterError(
                f"damper: series_stiffness_Npm = {k!r}; expected a number > 0 or none"
            )

    @property
    def corner_hz(self) -> float:
        """k_s / (2π c₁): below it the element acts mostly as a damper, above it as a spring
        (c₁ the law's first slope; inf without series stiffness)."""
        if self.series_stiffness_Npm is None:
            return math.inf
        return self.series_stiffness_Npm / (2.0 * math.pi * self.law.slopes_Nspm[0])


def maxwell_equivalent(k_Npm: float, c_Nspm: float, omega_rps: float) -> tuple[float, float]:
    """(K', C'): the in-phase stiffness [N/m] and the quadrature damping [N·s/m] of a linear
    Maxwell element (series k, dashpot c) under a harmonic stroke of circular frequency ω, in
    its steady state: K' = k c²ω²/(k² + c²ω²), C' = c k²/(k² + c²ω²)."""
    d = k_Npm * k_Npm + (c_Nspm * omega_rps) ** 2
    return k_Npm * (c_Nspm * omega_rps) ** 2 / d, c_Nspm * k_Npm * k_Npm / d


def maxwell_force_step(
    damper: MaxwellDamper, force_N: float, rate0_mps: float, rate1_mps: float, dt_s: float
) -> float:
    """The element's force after one step of Δt (trapezoidal rule, solved exactly) from force
    F_n with stroke rates ẋ_n = ``rate0_mps`` and ẋ_{n+1} = ``rate1_mps``; without series
    stiffness the law's force at ẋ_{n+1}.

    F_{n+1} + h·g(F_{n+1}) = F_n + h·(ẋ_n + ẋ_{n+1} − g(F_n)),   h = ½Δt·k_s.

    The same arithmetic as the integrator's kernels (:func:`force_step`, run here by the Python
    interpreter)."""
    k = damper.series_stiffness_Npm
    law = damper.law
    if k is None:
        return law.force(rate1_mps)
    v, f = np.asarray(law.rates_mps), np.asarray(law.forces_N)
    return float(force_step.py_func(force_N, rate0_mps, rate1_mps, dt_s, k, v, f, v.size))


@numba.njit(cache=True, inline="always")
def odd_interp(x, xs, ys, n):  # noqa: ANN001, ANN201
    """The odd, piecewise-linear function through the first ``n`` points (xs, ys) for x ≥ 0,
    extended by its last slope (the kernels' form of :func:`_odd_interp`)."""
    s = 1.0 if x >= 0 else -1.0
    a = abs(x)
    i = 0
    while i < n - 2 and a > xs[i + 1]:
        i += 1
    slope = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i])
    return s * (ys[i] + slope * (a - xs[i]))


@numba.njit(cache=True, inline="always")
def force_step(force, rate0, rate1, dt, k, rates, forces, n):  # noqa: ANN001, ANN201, PLR0913
    """One trapezoidal step of a Maxwell element (series stiffness ``k``, law through the first
    ``n`` points of ``rates``/``forces``), solved exactly: the integrator's kernels, the numpy
    twin and :func:`maxwell_force_step` all call it. F + h·g(F) is odd, increasing and piecewise
    linear with breakpoints at the law's forces: one pass over its segments finds the root."""
    h = 0.5 * dt * k
    rhs = force + h * (rate0 + rate1 - odd_interp(force, forces, rates, n))
    s = 1.0 if rhs >= 0 else -1.0
    r = abs(rhs)
    i = 0
    while i < n - 2 and r > forces[i + 1] + h * rates[i + 1]:
        i += 1
    inv_slope = (rates[i + 1] - rates[i]) / (forces[i + 1] - forces[i])  # dg/dF on the segment
    # F + h·(v_i + inv_slope·(F − f_i)) = r
    return s * (r - h * (rates[i] - inv_slope * forces[i])) / (1.0 + h * inv_slope)


def maxwell_force_history(
    damper: MaxwellDamper, stroke_rate_mps: NDArray[np.float64], dt_s: float, force0_N: float = 0.0
) -> NDArray[np.float64]:
    """The element's force at every sample of a stroke-rate history (:func:`maxwell_force_step`
    from ``force0_N``)."""
    v = np.asarray(stroke_rate_mps, dtype=np.float64)
    out = np.empty(v.size)
    f = float(force0_N) if damper.series_stiffness_Npm is not None else damper.law.force(v[0])
    out[0] = f
    for n in range(1, v.size):
        f = maxwell_force_step(damper, f, float(v[n - 1]), float(v[n]), dt_s)
        out[n] = f
    return out


def damper_document(damper: MaxwellDamper) -> dict[str, object]:
    """A damper as ``rq train show --json`` lists it (CLI.md): its series stiffness (None: none)
    and its law as [stroke rate m/s, force N] points for v ≥ 0 (a linear dashpot: two points)."""
    return {
        "series_stiffness_Npm": damper.series_stiffness_Npm,
        "law": [[v, f] for v, f in zip(damper.law.rates_mps, damper.law.forces_N, strict=True)],
    }


LAW_POINTS_MAX = 8
"""The most points a damper law may have (the kernels hold every law in a fixed-width row)."""


def damper_from_config(value: Any, where: str) -> MaxwellDamper | None:
    """A damper from its config form (docs/config.md, ``train``): None, a MaxwellDamper, or a
    mapping ``{series_stiffness_Npm: k or null, law: …}`` whose law is one of

    - ``{c_Nspm: c}``: a linear dashpot;
    - ``{slopes_Nspm: [c1, c2, …], breakpoints_mps: [v1, …]}``: slope c1 up to v1, c2 above it …;
    - ``[[0, 0], [v1, F1], …]``: the law's points [stroke rate m/s, force N] for v ≥ 0.

    A law with more than one slope needs a series stiffness (a stiff dashpot without one cannot
    be integrated with the suspension's factorised step; every published blow-off damper has
    one). ParameterError naming ``where`` otherwise."""
    if value is None or isinstance(value, MaxwellDamper):
        return value
    if not isinstance(value, Mapping):
        raise ParameterError(
            f"{where} = {value!r}: expected a mapping {{series_stiffness_Npm: …, law: …}} or null"
        )
    unknown = sorted(set(value) - {"series_stiffness_Npm", "law"})
    if unknown or "law" not in value:
        raise ParameterError(
            f"{where}: keys {', '.join(sorted(value))}; expected series_stiffness_Npm and law"
        )
    law = _law_from_config(value["law"], f"{where}.law")
    k = value.get("series_stiffness_Npm")
    if k is not None and (isinstance(k, bool) or not isinstance(k, int | float)):
        raise ParameterError(f"{where}.series_stiffness_Npm = {k!r}: expected a number > 0 or null")
    try:
        damper = MaxwellDamper(law, None if k is None else float(k))
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None
    if k is None and len(law.slopes_Nspm) > 1:
        raise ParameterError(
            f"{where}: a law with {len(law.slopes_Nspm)} slopes needs series_stiffness_Npm "
            "(a blow-off damper is a Maxwell element)"
        )
    return damper


def _numbers(value: Any, where: str) -> list[float]:
    if not isinstance(value, list | tuple) or not value:
        raise ParameterError(f"{where} = {value!r}: expected a list of numbers")
    out = []
    for x in value:
        if isinstance(x, bool) or not isinstance(x, int | float):
            raise ParameterError(f"{where} = {value!r}: expected a list of numbers")
        out.append(float(x))
    return out


def _law_from_config(value: Any, where: str) -> DamperLaw:
    try:
        if isinstance(value, Mapping):
            keys = set(value)
            if keys == {"c_Nspm"}:
                (c,) = _numbers([value["c_Nspm"]], f"{where}.c_Nspm")
                return DamperLaw.linear(c)
            if keys == {"slopes_Nspm", "breakpoints_mps"} or keys == {"slopes_Nspm"}:
                slopes = _numbers(value["slopes_Nspm"], f"{where}.slopes_Nspm")
                breaks = (
                    _numbers(value["breakpoints_mps"], f"{where}.breakpoints_mps")
                    if value.get("breakpoints_mps")
                    else []
                )
                if len(breaks) != len(slopes) - 1:
                    raise ParameterError(
                        f"{len(slopes)} slopes and {len(breaks)} breakpoints; expected one "
                        "breakpoint fewer than slopes"
                    )
                if any(c <= 0 for c in slopes):
                    raise ParameterError("every slope must be > 0")
                rates, forces = [0.0], [0.0]
                for c, v in zip(
                    slopes, [*breaks, (breaks[-1] if breaks else 0.0) + 1.0], strict=True
                ):
                    forces.append(forces[-1] + c * (v - rates[-1]))
                    rates.append(v)
                law = DamperLaw(tuple(rates), tuple(forces))
            else:
                raise ParameterError(
                    f"keys {', '.join(sorted(keys))}; expected c_Nspm, or slopes_Nspm with "
                    "breakpoints_mps"
                )
        elif isinstance(value, list | tuple):
            pts = [_numbers(p, where) for p in value]
            if any(len(p) != 2 for p in pts):
                raise ParameterError("expected [stroke rate m/s, force N] pairs")
            law = DamperLaw(tuple(p[0] for p in pts), tuple(p[1] for p in pts))
        else:
            raise ParameterError(
                f"{value!r}: expected {{c_Nspm: …}}, {{slopes_Nspm: […], breakpoints_mps: […]}} "
                "or a list of [stroke rate m/s, force N] points"
            )
    except ParameterError as exc:
        msg = str(exc)
        raise ParameterError(msg if msg.startswith(where) else f"{where}: {msg}") from None
    if len(law.rates_mps) > LAW_POINTS_MAX:
        raise ParameterError(f"{where}: {len(law.rates_mps)} points; at most {LAW_POINTS_MAX}")
    return law


def law_arrays(
    dampers: Sequence[MaxwellDamper],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """The kernels' form of Maxwell elements: series stiffnesses (n,), the laws' rates and forces
    (n, LAW_POINTS_MAX, padded) and their point counts (n,)."""
    n = len(dampers)
    k = np.zeros(n)
    v = np.zeros((n, LAW_POINTS_MAX))
    f = np.zeros((n, LAW_POINTS_MAX))
    npts = np.zeros(n, dtype=np.int64)
    for i, d in enumerate(dampers):
        if d.series_stiffness_Npm is None:
            raise ValueError("law_arrays: only Maxwell elements (with a series stiffness)")
        k[i] = d.series_stiffness_Npm
        m = len(d.law.rates_mps)
        v[i, :m] = d.law.rates_mps
        f[i, :m] = d.law.forces_N
        npts[i] = m
    return k, v, f, npts
