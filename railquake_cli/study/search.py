"""The derailment-limit search of one case: bisection or Illinois on the record's PGA.

The search only sees a callable ``evaluate(pga_g) -> (unsafe, max_qp, payload)``: one model run
at that amplitude, its verdict (criterion exceeded), its max derailment coefficient Q/P and
whatever the caller wants back for the limit state (the run's track-surface acceleration).

Order (DESIGN.md §1.3, issue 4):

1. the upper bound ``pga_max_g``: safe there → *censored* (``on_safe_at_bound: censor``), or
   the bound is multiplied by ``extend_factor`` up to ``max_extensions`` times (``extend``);
2. optionally zero (``check_zero``): unsafe with no earthquake → *unsafe at zero*, no limit;
3. bracket refinement for ``steps`` halvings of the initial bracket ``[lo, hi]`` (``[0, pga_max]``,
   or the last safe / first unsafe bound after extensions): the final bracket width is
   ``(hi − lo) / 2**steps`` for both methods.

The limit is the largest amplitude found safe (the bracket's lower end, which every method keeps
safe); its evaluation's payload is returned, so no extra run is needed for the limit state. The
bracket invariant (lower end safe, upper end unsafe) holds whatever the response, so for a
non-monotone response the final bracket still contains a safe → unsafe transition.

With ``relative_tolerance`` set (bisection only), step 3 stops on the bracket's width relative
to the limit instead of a fixed number of halvings: halve ``[lo, hi]`` linearly until its lower
end is positive (at most ``steps`` halvings: the *bracketing step*; a limit below
pga_max/2**steps is then reported at that absolute resolution), then bisect geometrically
(mid = √(lo·hi)) until (hi − lo)/lo ≤ ``relative_tolerance``. Every limit then has the same
relative resolution, where a fixed count gives low limits a coarse one (issue 9).

``illinois`` is regula falsi on f(a) = max_qp(a) − qp_limit with the Illinois modification (the
retained end's f is halved when the same end is kept twice), each new point kept at least half
the target width inside the bracket (so a converged estimate straddles the root and finishes),
and a bisection step whenever two interpolation steps did not halve the bracket, or f's sign
disagrees with the verdicts (e.g. a criterion other than Q/P), or f is not finite.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

Evaluate = Callable[[float], tuple[bool, float, Any]]
"""``evaluate(pga_g) -> (unsafe, max_qp, payload)``."""

SearchStatus = Literal["done", "censored", "unsafe_at_zero"]

ON_DIVERGED = ("unsafe", "fail")
"""``search.on_diverged``'s values: a diverged run counts as unsafe, or fails the case."""

_EDGE_FRACTION = 0.25  # Illinois: guesses in the outer quarters of a wide bracket are bisected
_NEAR_END = 64.0  # ... unless the bracket is within 64 target widths (tuned, docs/performance.md)


@dataclass(frozen=True)
class SearchSettings:
    """Settings of the limit search (the study's ``search:`` section, docs/config.md).

    Attributes
    ----------
    method : ``"bisection"`` or ``"illinois"``
    steps : halvings of the initial bracket (final width = initial width / 2**steps)
    pga_max_g : upper bound of the search [g]
    on_safe_at_bound : ``"censor"`` or ``"extend"``
    extend_factor, max_extensions : how ``extend`` raises the bound
    check_zero : evaluate zero amplitude after the bound
    qp_limit : the derailment-coefficient limit f is measured from (Illinois only) [-]
    on_diverged : ``"unsafe"`` or ``"fail"``: what the caller's ``evaluate`` does with a run that
        diverged (a train displacement beyond ``solver.divergence_m``): report it unsafe (the
        search goes down, as for an exceedance) or raise (the case fails). The search itself
        only sees the verdicts.
    """

    method: str = "bisection"
    steps: int = 8
    pga_max_g: float = 1.0
    on_safe_at_bound: str = "censor"
    extend_factor: float = 2.0
    max_extensions: int = 2
    check_zero: bool = True
    qp_limit: float = 0.8
    relative_tolerance: float | None = None
    on_diverged: str = "unsafe"

    def __post_init__(self) -> None:
        if self.method not in ("bisection", "illinois"):
            raise ValueError(f"search method {self.method!r}: expected bisection or illinois")
        if self.on_diverged not in ON_DIVERGED:
            raise ValueError(f"on_diverged {self.on_diverged!r}: expected unsafe or fail")
        if self.on_safe_at_bound not in ("censor", "extend"):
            raise ValueError(f"on_safe_at_bound {self.on_safe_at_bound!r}: censor or extend")
        if not (isinstance(self.steps, int) and self.steps >= 1):
            raise ValueError(f"steps {self.steps!r}: expected an integer >= 1")
        if not (math.isfinite(self.pga_max_g) and self.pga_max_g > 0):
            raise ValueError(f"pga_max_g {self.pga_max_g!r}: expected a number > 0")
        if self.relative_tolerance is not None:
            if not (0 < self.relative_tolerance < 1):
                raise ValueError(
                    f"relative_tolerance {self.relative_tolerance!r}: expected 0 < value < 1"
                )
            if self.method != "bisection":
                raise ValueError("relative_tolerance applies to the bisection method only")

    @property
    def max_evaluations(self) -> int:
        """An upper bound on the evaluations of one search (the results file's history size)."""
        bounds = 1 + (self.max_extensions if self.on_safe_at_bound == "extend" else 0)
        zero = 1  # check_zero, or the final run at zero when nothing above it was safe
        refine = self.steps if self.method == "bisection" else 4 * self.steps + 2
        if self.relative_tolerance is not None:
            # geometric halvings from hi/lo <= 2**steps down to (1 + tol)
            ratio = self.steps * math.log(2.0)
            geo = max(1, math.ceil(math.log2(ratio / math.log1p(self.relative_tolerance))) + 1)
            refine = self.steps + geo
        return bounds + zero + refine


@dataclass(frozen=True)
class Evaluation:
    """One model run of the search."""

    pga_g: float
    unsafe: bool
    max_qp: float


@dataclass(frozen=True)
class SearchOutcome:
    """The result of :func:`find_limit`.

    Attributes
    ----------
    status : ``"done"``, ``"censored"`` (safe at the bound) or ``"unsafe_at_zero"``
    limit_pga_g : largest amplitude found safe [g] (the bound when censored, NaN when unsafe at 0)
    bracket_g : (largest safe, smallest unsafe) amplitude [g]; upper end inf when censored
    max_qp_at_limit : max Q/P of the run at the limit (NaN when none)
    payload : the payload of the run at the limit (None when unsafe at zero)
    history : every evaluation, in order
    """

    status: SearchStatus
    limit_pga_g: float
    bracket_g: tuple[float, float]
    max_qp_at_limit: float
    payload: Any
    history: tuple[Evaluation, ...]

    @property
    def n_evaluations(self) -> int:
        return len(self.history)

    def history_array(self) -> NDArray[np.float64]:
        """(n, 3) array: amplitude [g], max Q/P, unsafe (1.0/0.0)."""
        if not self.history:
            return np.zeros((0, 3))
        return np.array([[e.pga_g, e.max_qp, 1.0 if e.unsafe else 0.0] for e in self.history])


class _Runner:
    def __init__(self, evaluate: Evaluate) -> None:
        self._evaluate = evaluate
        self.history: list[Evaluation] = []

    def __call__(self, pga_g: float) -> tuple[bool, float, Any]:
        unsafe, max_qp, payload = self._evaluate(float(pga_g))
        unsafe = bool(unsafe)
        max_qp = float(max_qp)
        self.history.append(Evaluation(float(pga_g), unsafe, max_qp))
        return unsafe, max_qp, payload


def find_limit(evaluate: Evaluate, settings: SearchSettings) -> SearchOutcome:
    """Search one case's limit amplitude (see the module docstring).

    Parameters
    ----------
    evaluate
        ``evaluate(pga_g) -> (unsafe, max_qp, payload)`` for an amplitude [g] >= 0. Exceptions
        propagate (the engine records the case as failed).
    settings
        Method, steps, bounds.
    """
    run = _Runner(evaluate)
    bound = settings.pga_max_g
    unsafe, qp_hi, payload_hi = run(bound)
    lo: float = 0.0
    lo_known = False  # lo = 0 has not been evaluated yet
    qp_lo = math.nan
    payload_lo: Any = None
    extensions = 0
    while not unsafe:
        if settings.on_safe_at_bound == "censor" or extensions >= settings.max_extensions:
            return SearchOutcome(
                "censored", bound, (bound, math.inf), qp_hi, payload_hi, tuple(run.history)
            )
        lo, qp_lo, payload_lo, lo_known = bound, qp_hi, payload_hi, True
        bound *= settings.extend_factor
        extensions += 1
        unsafe, qp_hi, payload_hi = run(bound)
    hi = bound
    if not lo_known and settings.check_zero:
        zero_unsafe, qp0, payload0 = run(0.0)
        if zero_unsafe:
            return SearchOutcome(
                "unsafe_at_zero", math.nan, (math.nan, 0.0), math.nan, None, tuple(run.history)
            )
        qp_lo, payload_lo, lo_known = qp0, payload0, True

    target = (hi - lo) / 2.0**settings.steps
    if settings.relative_tolerance is not None:
        tol = settings.relative_tolerance
        n_lin = 0
        while lo <= 0.0 and n_lin < settings.steps:  # the bracketing step
            mid = 0.5 * (lo + hi)
            is_unsafe, qp, payload = run(mid)
            n_lin += 1
            if is_unsafe:
                hi, qp_hi = mid, qp
            else:
                lo, qp_lo, payload_lo, lo_known = mid, qp, payload, True
        while lo > 0.0 and (hi - lo) / lo > tol * (1 + 1e-12):
            mid = math.sqrt(lo * hi)
            is_unsafe, qp, payload = run(mid)
            if is_unsafe:
                hi, qp_hi = mid, qp
            else:
                lo, qp_lo, payload_lo, lo_known = mid, qp, payload, True
    elif settings.method == "bisection":
        for _ in range(settings.steps):
            mid = 0.5 * (lo + hi)
            is_unsafe, qp, payload = run(mid)
            if is_unsafe:
                hi, qp_hi = mid, qp
            else:
                lo, qp_lo, payload_lo, lo_known = mid, qp, payload, True
    else:
        lo, hi, qp_lo, payload_lo, lo_known = _illinois(
            run, lo, hi, qp_lo, qp_hi, payload_lo, lo_known, target, settings
        )

    if not lo_known:  # nothing above zero was safe and zero was not checked: run it now
        zero_unsafe, qp_lo, payload_lo = run(lo)
        if zero_unsafe:
            return SearchOutcome(
                "unsafe_at_zero", math.nan, (math.nan, 0.0), math.nan, None, tuple(run.history)
            )
    return SearchOutcome("done", lo, (lo, hi), qp_lo, payload_lo, tuple(run.history))


def _illinois(
    run: _Runner,
    lo: float,
    hi: float,
    qp_lo: float,
    qp_hi: float,
    payload_lo: Any,
    lo_known: bool,
    target: float,
    settings: SearchSettings,
) -> tuple[float, float, float, Any, bool]:
    limit = settings.qp_limit
    f_lo = qp_lo - limit if lo_known else math.nan
    f_hi = qp_hi - limit
    last_side = 0  # -1: lo moved last, +1: hi moved last
    widths = [hi - lo]
    cap = 3 * settings.steps + 2
    for _ in range(cap):
        width = hi - lo
        if width <= target * (1 + 1e-12):
            break
        usable = math.isfinite(f_lo) and math.isfinite(f_hi) and f_lo < 0.0 < f_hi
        stalled = len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]
        x = 0.5 * (lo + hi)
        if usable and not stalled and width > 2.0 * target:
            guess = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            # far from converged, a guess hugging an end means f is strongly curved there:
            # bisect instead (near the end the margin below makes the guess straddle the root)
            edge = _EDGE_FRACTION * width if width > _NEAR_END * target else 0.0
            if lo + edge <= guess <= hi - edge:
                margin = 0.5 * target
                x = min(max(guess, lo + margin), hi - margin)
        if stalled:
            widths.clear()
        is_unsafe, qp, payload = run(x)
        f_x = qp - limit
        if is_unsafe:
            hi, f_hi = x, f_x
            if last_side == +1:
                f_lo *= 0.5
            last_side = +1
        else:
            lo, f_lo, payload_lo, lo_known = x, f_x, payload, True
            qp_lo = qp
            if last_side == -1:
                f_hi *= 0.5
            last_side = -1
        widths.append(hi - lo)
    while hi - lo > target * (1 + 1e-12):  # cap reached (pathological f): finish by bisection
        x = 0.5 * (lo + hi)
        is_unsafe, qp, payload = run(x)
        if is_unsafe:
            hi = x
        else:
            lo, qp_lo, payload_lo, lo_known = x, qp, payload, True
    return lo, hi, qp_lo, payload_lo, lo_known
