"""Secondary lateral bump stops (issue 10, DESIGN §2.1): parameters and their validation; the
kernel part is not built yet (strict xfail below, docs/model-vehicle.md)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from railquake_cli.errors import ParameterError
from railquake_cli.model.params import CriterionParams, ModelParams, TrackParams, TrainParams
from railquake_cli.model.run import prepare_case

BUMPSTOP_CLEARANCE_M = 0.04  # a clearance of a few centimetres (DESIGN §2.1; unsourced)


def test_default_is_no_bump_stop():
    t = TrainParams()
    assert t.lateral_bumpstop_clearance_m is None
    assert t.lateral_bumpstop_stiffness_Npm > 0


@pytest.mark.parametrize(
    "values",
    [
        {"lateral_bumpstop_clearance_m": -0.01},
        {"lateral_bumpstop_clearance_m": 0.0},
        {"lateral_bumpstop_clearance_m": float("nan")},
        {"lateral_bumpstop_stiffness_Npm": 0.0},
        {"lateral_bumpstop_stiffness_Npm": -1.0e6},
        {"gravity_stiffness": "yes"},
    ],
)
def test_impossible_values_are_refused(values):
    name = next(iter(values))
    with pytest.raises(ParameterError, match=name):
        TrainParams().with_overrides(values)


def test_a_clearance_is_refused_until_the_kernel_has_the_stop():
    with pytest.raises(ParameterError, match="not yet evaluated"):
        TrainParams().with_overrides({"lateral_bumpstop_clearance_m": BUMPSTOP_CLEARANCE_M})


@pytest.mark.xfail(
    strict=True,
    raises=ParameterError,
    reason="next session: the bump stop as a piecewise-linear spring in run_kernel_numba and "
    "run_kernel_numpy (issue 10, docs/model-vehicle.md 'Secondary lateral bump stops')",
)
def test_bump_stop_limits_the_secondary_lateral_deflection():
    # the quasi-static ramp case of tests/test_lateral_gravity.py at 0.30 g: without a stop the
    # secondary shears by mc·a/(4·ksy) = 0.128 m; with a 40 mm stop of 1e6 N/m per bogie the
    # shear is 0.04 + (mc·a/2 − 2·ksy·0.04)/(1e6 + 2·ksy) ≈ 0.087 m, and the car unloads less
    train = TrainParams(cars=1).with_overrides(
        {"lateral_bumpstop_clearance_m": BUMPSTOP_CLEARANCE_M}
    )
    dt = 0.01
    t = np.arange(0.0, 37.0, dt)
    s = np.clip((t - 2.0) / 30.0, 0.0, 1.0)
    acc = s - np.sin(2 * np.pi * s) / (2 * np.pi)
    p = ModelParams(
        train=train,
        track=TrackParams(spectrum="none"),
        criterion=CriterionParams(derailment_coefficient=None, unloading_rate=0.999),
    )
    res = prepare_case(p, acc, dt, 100.0, 0.1, (1.5, 36.9)).run(0.3, histories=True)
    free = prepare_case(
        dataclasses.replace(p, train=TrainParams(cars=1)), acc, dt, 100.0, 0.1, (1.5, 20.0)
    ).run(0.3, histories=True)
    assert res.max_unloading < free.max_unloading
