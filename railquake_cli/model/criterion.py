"""How the derailment coefficient is evaluated over time (docs/model.md, "How the criterion is
evaluated"): the reference implementation of the kernels' evaluation, on a given Q/P history.

The kernels (``integrator.run_kernel_numba`` and its twin) evaluate Q/P step by step inside the
run; this function applies the same rules to a whole history ``qp[step, wheel]`` so that the
rules can be tested on synthetic spikes of known length and checked against the kernels:

* ``instantaneous``: the criterion is exceeded at a step where any wheel's Q/P exceeds the limit
  (the reference study; ``min_steps`` > 1 additionally asks that to hold on ``min_steps``
  consecutive steps, any wheel);
* ``min_duration``: the same with ``min_steps`` = the window in steps;
* ``moving_average``: each wheel's Q/P is averaged over the last ``window_steps`` steps (fewer
  at the start of the window) before it is compared with the limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class CriterionVerdict:
    """``exceeded``; ``max_value`` the largest evaluated Q/P (averaged for moving_average);
    ``first_step`` the step at which the criterion first counted as exceeded (-1: never)."""

    exceeded: bool
    max_value: float
    first_step: int


def evaluate_qp(
    qp: NDArray[np.float64], limit: float, min_steps: int = 1, window_steps: int = 1
) -> CriterionVerdict:
    """Evaluate a Q/P history (steps × wheels) as the kernels do (see the module docstring)."""
    x = np.asarray(qp, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    n = max(int(window_steps), 1)
    if n > 1:
        c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x]), axis=0)
        idx = np.arange(1, x.shape[0] + 1)
        lo = np.maximum(idx - n, 0)
        x = (c[idx] - c[lo]) / (idx - lo)[:, None]
    over = np.any(x > limit, axis=1)
    run = 0
    first = -1
    for s, o in enumerate(over):
        run = run + 1 if o else 0
        if o and run >= max(int(min_steps), 1):
            first = s
            break
    return CriterionVerdict(
        exceeded=first >= 0, max_value=float(x.max()) if x.size else 0.0, first_step=first
    )
