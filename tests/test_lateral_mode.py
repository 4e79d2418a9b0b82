"""``rq simulate``'s mode of the maximum Q/P (issue 10): wheel lift, flange climb or lateral
(tread) force."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from railquake_cli.model.contact import QP_LIFTED
from railquake_cli.study.simulate import MAX_MODES, mode_of_max

GAP = 0.010


def _result(qp: float, wheel: str, dy: float, histories: bool = True):
    times = np.arange(0.0, 1.0, 0.01)
    dy_hist = np.zeros((times.size, 8))  # 2 cars x 4 wheelsets
    dy_hist[50, 5] = dy  # car2/ws2 at t = 0.5 s
    hist = {"time_s": times, "wheel_rail_dy_m": dy_hist} if histories else None
    return SimpleNamespace(max_qp=qp, wheel_of_max=wheel, time_of_max_s=0.5, histories=hist)


@pytest.mark.parametrize(
    ("qp", "wheel", "dy", "mode"),
    [
        (QP_LIFTED, "car2/ws2/L", 0.0, "wheel_lift"),
        (0.9, "car2/ws2/L", 0.0125, "flange_climb"),  # left wheel flanges at +Δy
        (0.9, "car2/ws2/R", -0.0125, "flange_climb"),
        (0.9, "car2/ws2/R", 0.0125, "lateral_force"),  # the other wheel's flange is in contact
        (0.3, "car2/ws2/L", 0.004, "lateral_force"),
    ],
)
def test_mode_of_max(qp, wheel, dy, mode):
    out = mode_of_max(_result(qp, wheel, dy), GAP)
    assert out["mode_of_max"] == mode and mode in MAX_MODES
    assert out["wheel_rail_dy_at_max_m"] == pytest.approx(dy)


def test_without_histories_only_a_lift_is_known():
    assert (
        mode_of_max(_result(0.9, "car2/ws2/L", 0.02, histories=False), GAP)["mode_of_max"] is None
    )
    lifted = mode_of_max(_result(QP_LIFTED, "car2/ws2/L", 0.0, histories=False), GAP)
    assert lifted["mode_of_max"] == "wheel_lift"
