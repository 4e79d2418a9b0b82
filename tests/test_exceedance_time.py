"""research.window.exceedance_time: the Husid curve and its times against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from research.window.exceedance_time import husid, husid_time


def test_the_husid_curve_of_a_constant_motion_is_linear_in_time():
    dt = 0.01
    h = husid(np.full(1001, 0.3), dt)
    t = np.arange(1001) * dt
    np.testing.assert_allclose(h, t / t[-1], rtol=0, atol=1e-12)
    assert husid_time(h, dt, 0.95) == pytest.approx(9.5, abs=dt)


def test_the_husid_curve_of_a_linear_ramp_is_cubic():
    """a(t) = t on [0, T]: ∫a² = t³/3, so H(t) = (t/T)³ and H reaches f at T·f^(1/3)."""
    dt, n = 1e-3, 10_001
    t = np.arange(n) * dt
    h = husid(t.copy(), dt)
    np.testing.assert_allclose(h, (t / t[-1]) ** 3, atol=1e-6)
    assert husid_time(h, dt, 0.5) == pytest.approx(t[-1] * 0.5 ** (1 / 3), abs=2 * dt)
