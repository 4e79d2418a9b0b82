"""The damper element (model/damper.py) against closed forms: a Maxwell element under harmonic
stroke stores and dissipates what K'(ω), C'(ω) say at three frequencies around its corner; the
blow-off's second slope; the trapezoidal step's second order; the law's refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from railquake_cli.errors import ParameterError
from railquake_cli.model.damper import (
    DamperLaw,
    MaxwellDamper,
    maxwell_equivalent,
    maxwell_force_history,
    maxwell_force_step,
)

# the CRH380A yaw damper's first stage (JBG_SDITT Par_Vehicle_CRH380A_v6.m, as docs cite it)
K_S = 8.82e6  # N/m
C1, V_BREAK, C2 = 2.4525e6, 0.004, 49.95e3


def _steady_fit(damper, omega, amplitude=1e-3, cycles=30, per_cycle=4000):
    """(K', C') fitted by least squares, F ≈ K'·x + C'·ẋ, over the last 5 of ``cycles`` cycles
    of x = X sin ωt, and the energy dissipated in one of them."""
    dt = 2 * math.pi / omega / per_cycle
    t = np.arange(cycles * per_cycle + 1) * dt
    x = amplitude * np.sin(omega * t)
    v = amplitude * omega * np.cos(omega * t)
    f = maxwell_force_history(damper, v, dt)
    last = slice(-5 * per_cycle - 1, None)
    a = np.column_stack([x[last], v[last]])
    (kp, cp), *_ = np.linalg.lstsq(a, f[last], rcond=None)
    one = slice(-per_cycle - 1, None)
    fv = f[one] * v[one]
    energy = float(np.sum(0.5 * (fv[1:] + fv[:-1])) * dt)  # ∮ F dx
    return kp, cp, energy


@pytest.mark.parametrize("factor", [1 / 3, 1.0, 3.0])
def test_a_linear_maxwell_element_stores_and_dissipates_the_closed_form(factor):
    c = 1.2e5
    damper = MaxwellDamper(DamperLaw.linear(c), K_S)
    omega = factor * K_S / c  # around the corner ω_c = k/c
    kp, cp, energy = _steady_fit(damper, omega)
    k_ref, c_ref = maxwell_equivalent(K_S, c, omega)
    assert kp == pytest.approx(k_ref, rel=1e-5)
    assert cp == pytest.approx(c_ref, rel=1e-5)
    assert energy == pytest.approx(math.pi * c_ref * omega * 1e-6, rel=1e-5)  # π C' ω X²
    # the limits: far below the corner a dashpot c, far above it a spring k
    assert maxwell_equivalent(K_S, c, 1e-3 * K_S / c)[1] == pytest.approx(c, rel=1e-5)
    assert maxwell_equivalent(K_S, c, 1e3 * K_S / c)[0] == pytest.approx(K_S, rel=1e-5)


def test_the_corner_frequency_of_the_published_dampers():
    """docs: 0.57 Hz for the CRH380A yaw damper's first stage, 5.3 Hz for MPE 2019's."""
    assert MaxwellDamper(DamperLaw.blow_off(C1, V_BREAK, C2), K_S).corner_hz == pytest.approx(
        0.572, abs=5e-3
    )
    mpe = MaxwellDamper(DamperLaw.linear(3.0e5), 1.0e7)
    assert mpe.corner_hz == pytest.approx(5.3, abs=0.05)
    assert MaxwellDamper(DamperLaw.linear(3.0e5)).corner_hz == math.inf


def test_the_blow_off_follows_its_second_slope_above_the_breakpoint():
    law = DamperLaw.blow_off(C1, V_BREAK, C2)
    f_break = C1 * V_BREAK
    assert law.force(V_BREAK) == pytest.approx(9810.0)
    for v in (0.005, 0.02, 0.1, 0.5):
        assert law.force(v) == pytest.approx(f_break + C2 * (v - V_BREAK), rel=1e-12)
        assert law.force(-v) == -law.force(v)
        assert law.rate(law.force(v)) == pytest.approx(v, rel=1e-12)
    assert law.force(0.002) == pytest.approx(C1 * 0.002, rel=1e-12)
    # with its series stiffness, a steady stroke rate v gives the law's force at v
    damper = MaxwellDamper(law, K_S)
    for v in (0.001, 0.05):
        f = maxwell_force_history(damper, np.full(10001, v), 1e-3)  # 10 s, 36 time constants
        assert f[-1] == pytest.approx(law.force(v), rel=1e-9)


def test_without_series_stiffness_the_element_is_the_law():
    law = DamperLaw.linear(1.2e5)
    damper = MaxwellDamper(law)
    assert maxwell_force_step(damper, 123.0, 0.01, 0.02, 1e-3) == pytest.approx(2400.0)
    # a very stiff series spring tends to the dashpot (first order in c·ω/k)
    stiff = MaxwellDamper(law, 1e12)
    t = np.arange(20001) * 1e-5
    v = 0.01 * np.cos(2 * math.pi * 2.0 * t)
    f = maxwell_force_history(stiff, v, 1e-5, force0_N=law.force(v[0]))
    np.testing.assert_allclose(f, 1.2e5 * v, rtol=0, atol=1e-4 * 1.2e5 * 0.01)


def test_the_step_is_second_order_in_time_and_converges_through_the_blow_off():
    """The force after 0.5 s of a growing sine stroke against a 1e-6 s reference: with a linear
    law the error falls by ~4 per halving of the step (second order); through the blow-off's kink
    the order drops (the trapezoidal rule straddles the kink) but the error still falls, and stays
    below 1e-5 of the force at the model's step (1e-4 s)."""

    def end_force(damper, dt):
        t = np.arange(int(round(0.5 / dt)) + 1) * dt
        v = 0.02 * np.sin(2 * math.pi * 3.0 * t) * (1 + t)
        return maxwell_force_history(damper, v, dt)[-1]

    for damper, lo in (
        (MaxwellDamper(DamperLaw.linear(C1 / 20), K_S), 1.9),
        (MaxwellDamper(DamperLaw.blow_off(C1, V_BREAK, C2), K_S), 1.0),
    ):
        ref = end_force(damper, 1e-6)
        errs = [abs(end_force(damper, dt) - ref) for dt in (4e-4, 2e-4, 1e-4)]
        orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
        assert all(lo < p < 2.2 for p in orders), (errs, orders)
        assert errs[-1] < 1e-5 * abs(ref)


@pytest.mark.parametrize(
    ("rates", "forces", "what"),
    [
        ((0.0,), (0.0,), "two or more points"),
        ((0.0, 0.1), (1.0, 2.0), "first point"),
        ((0.0, 0.1, 0.1), (0.0, 1.0, 2.0), "increase strictly"),
        ((0.0, 0.1, 0.2), (0.0, 2.0, 1.0), "forces must increase"),
        ((0.0, math.inf), (0.0, 1.0), "finite"),
    ],
)
def test_a_bad_law_is_refused(rates, forces, what):
    with pytest.raises(ParameterError, match=what):
        DamperLaw(rates, forces)


def test_a_bad_series_stiffness_is_refused():
    with pytest.raises(ParameterError, match="series_stiffness_Npm"):
        MaxwellDamper(DamperLaw.linear(1e5), 0.0)


def test_train_show_lists_each_damper_with_its_series_stiffness_and_law():
    """CLI.md's shape: every preset's yaw, secondary lateral and primary vertical damper with
    ``series_stiffness_Npm`` (null: none) and its law. A preset's damper element is listed as
    given (its points, its series stiffness, the dashpot in parallel); without one, the linear
    dashpot of the preset's coefficient: two points whose slope is that coefficient."""
    import json

    from click.testing import CliRunner

    from railquake_cli.cli.main import cli
    from railquake_cli.model.presets import load_preset, preset_names

    fields = {
        "yaw": ("yaw_damper", "c_yaw_Nspm"),
        "secondary_lateral": ("secondary_lateral_damper", "csy_Nspm"),
        "primary_vertical": ("primary_vertical_damper", "cpz_Nspm"),
    }
    elements = 0
    for name in preset_names():
        r = CliRunner().invoke(cli, ["train", "show", name, "--json"])
        assert r.exit_code == 0, r.output
        dampers = json.loads(r.output)["dampers"]
        assert set(dampers) == set(fields)
        train = load_preset(name).train()
        for key, (element, coefficient) in fields.items():
            d = dampers[key]
            damper = getattr(train, element)
            if damper is None:
                assert d["series_stiffness_Npm"] is None
                (v0, f0), (v1, f1) = d["law"]
                assert (v0, f0) == (0.0, 0.0)
                assert f1 / v1 == pytest.approx(getattr(train, coefficient), rel=1e-12), name
            else:
                elements += 1
                assert d["series_stiffness_Npm"] == damper.series_stiffness_Npm
                assert [tuple(p) for p in d["law"]] == list(
                    zip(damper.law.rates_mps, damper.law.forces_N, strict=True)
                )
                assert d["parallel_dashpot_Nspm"] == getattr(train, coefficient)
    # crh380a-sditt's three, the yaw dampers of crh2-liu2021-sourced and crh2-liu2021-sditt-yaw
    assert elements == 5
