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
from collections.abc import Sequence
from dataclasses import dataclass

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
    slope."""
    s = 1.0 if x >= 0 else -1.0
    a = abs(x)
    n = len(xs)
    i = 0
    while i < n - 2 and a > xs[i + 1]:
        i += 1
    slope = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i])
    return s * (ys[i] + slope * (a - xs[i]))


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

    F_{n+1} + h·g(F_{n+1}) = F_n + h·(ẋ_n + ẋ_{n+1} − g(F_n)),   h = ½Δt·k_s."""
    k = damper.series_stiffness_Npm
    law = damper.law
    if k is None:
        return law.force(rate1_mps)
    h = 0.5 * dt_s * k
    rhs = force_N + h * (rate0_mps + rate1_mps - law.rate(force_N))
    # F + h·g(F) = rhs: odd, increasing, piecewise linear in F with breakpoints at the law's
    # forces; find the segment of |rhs| and solve on it
    s = 1.0 if rhs >= 0 else -1.0
    r = abs(rhs)
    fs, vs = law.forces_N, law.rates_mps
    n = len(fs)
    i = 0
    while i < n - 2 and r > fs[i + 1] + h * vs[i + 1]:
        i += 1
    inv_slope = (vs[i + 1] - vs[i]) / (fs[i + 1] - fs[i])  # dg/dF on the segment
    # F + h·(v_i + inv_slope·(F − f_i)) = r
    f_new = (r - h * (vs[i] - inv_slope * fs[i])) / (1.0 + h * inv_slope)
    return s * f_new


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
