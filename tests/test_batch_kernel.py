"""The batched kernel (model/batch_kernel.py, issue 24) against the single-run kernel and its
numpy twin, and its independence of the batch: a run gives the same bits alone, beside other
runs, in any lane, and in a lane freed by a run that stopped early."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from railquake_cli.bench import standard_case
from railquake_cli.errors import RunFailure
from railquake_cli.model.batch import BatchRunner, batch_key, run_batch

TWIN_RTOL = 1e-9  # as tests/test_kernel_twin_cars.py: the three kernels agree to rounding


@pytest.fixture(scope="module")
def case():
    return standard_case("numba", cars=3, window_duration_s=0.6)


def _same_bits(a, b) -> bool:
    return (
        np.array_equal(a.track_sums, b.track_sums)
        and np.array_equal(a.bridge_state_end, b.bridge_state_end)
        and a.max_qp == b.max_qp
        and a.steps == b.steps
        and a.iterations == b.iterations
        and a.criterion_exceeded == b.criterion_exceeded
        and a.exceedance == b.exceedance
    )


def _agree(single, batched, rtol: float = TWIN_RTOL, state: bool = True) -> None:
    """``state``: compare the bridge's final modal state too (the single-run kernel only: the
    twin integrates every mode every step, the kernels only those the train or the observation
    point can see, so the modes behind the train differ)."""
    assert batched.steps == single.steps > 0
    assert batched.criterion_exceeded == single.criterion_exceeded
    assert batched.stopped_early == single.stopped_early
    assert batched.completed == single.completed
    assert abs(batched.max_qp - single.max_qp) <= rtol * abs(single.max_qp)
    assert abs(batched.max_unloading - single.max_unloading) <= rtol * max(
        abs(single.max_unloading), 1e-3
    )
    scale = np.max(np.abs(single.track_sums[:3]), axis=1, keepdims=True)
    assert np.all(np.abs(batched.track_sums[:3] - single.track_sums[:3]) <= rtol * scale)
    np.testing.assert_array_equal(batched.track_sums[3], single.track_sums[3])  # the weights
    if state:
        scale_q = np.max(np.abs(single.bridge_state_end), axis=1, keepdims=True)
        assert np.all(np.abs(batched.bridge_state_end - single.bridge_state_end) <= rtol * scale_q)
    assert batched.track_accel_mps2.shape == single.track_accel_mps2.shape
    if single.exceedance is not None:
        assert batched.exceedance["mode"] == single.exceedance["mode"]
        assert batched.exceedance["wheel"] == single.exceedance["wheel"]
        assert batched.exceedance["time_s"] == single.exceedance["time_s"]


@pytest.mark.parametrize("stop_on_exceed", [False, True])
def test_every_lane_agrees_with_the_single_run_kernel_and_the_twin(case, stop_on_exceed):
    twin = standard_case("numpy", cars=3, window_duration_s=0.6)
    pgas = [0.0, 0.1, 0.3, 0.6]
    batched = run_batch([(case, p) for p in pgas], stop_on_exceed=stop_on_exceed, lanes=4)
    for p, b in zip(pgas, batched, strict=True):
        _agree(case.run(p, stop_on_exceed=stop_on_exceed), b)
        _agree(twin.run(p, stop_on_exceed=stop_on_exceed), b, state=False)


def test_a_run_stopped_by_an_exceedance_agrees_and_frees_its_lane(case):
    # 2 g exceeds the criterion within the window: the lane stops early and takes the next run
    single = case.run(2.0)
    assert single.criterion_exceeded and single.stopped_early
    runs = [(case, 2.0), (case, 0.1), (case, 0.2)]
    out = run_batch(runs, stop_on_exceed=True, lanes=1)  # 4 lanes, 3 runs: no refill needed
    _agree(single, out[0])
    refill = run_batch(runs + [(case, 0.15)] * 3, stop_on_exceed=True, lanes=4)
    assert _same_bits(refill[0], out[0]) and _same_bits(refill[1], out[1])


def test_a_runs_bits_do_not_depend_on_the_batch(case):
    pgas = [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 2.0, 0.25]
    alone = [run_batch([(case, p)], lanes=1)[0] for p in pgas]
    together = run_batch([(case, p) for p in pgas], lanes=8)  # the ninth waits for a lane
    reversed_ = run_batch([(case, p) for p in reversed(pgas)], lanes=4)[::-1]
    for a, b, c in zip(alone, together, reversed_, strict=True):
        assert _same_bits(a, b) and _same_bits(a, c)


def test_cases_that_share_the_train_and_bridge_share_a_batch(case):
    # another window of the same record: its own ground motion, run length and track offset,
    # the same vehicle and bridge objects (the caches), so one batch runs both
    other = standard_case("numba", cars=3, window_duration_s=0.5)
    assert batch_key(other) == batch_key(case) and other.n_steps != case.n_steps
    out = run_batch([(case, 0.3), (other, 0.3), (case, 0.2)], lanes=4)
    _agree(case.run(0.3), out[0])
    _agree(other.run(0.3), out[1])
    _agree(case.run(0.2), out[2])


def test_a_case_of_another_train_is_refused(case):
    runner = BatchRunner(case, lanes=4)
    other = standard_case("numba", cars=2, window_duration_s=0.6)
    with pytest.raises(ValueError, match="does not share"):
        runner.submit(other, 0.1, True, None)


def test_a_diverged_lane_is_a_run_failure_like_the_single_runs(case):
    sol = dataclasses.replace(case.params.solver, divergence_m=0.01)
    tight = standard_case("numba", cars=3, window_duration_s=0.6)
    tight.params = dataclasses.replace(tight.params, solver=sol)
    with pytest.raises(RunFailure):
        tight.run(0.6)
    out = run_batch([(tight, 0.6), (tight, 0.0)], lanes=4)
    assert isinstance(out[0], RunFailure)
    assert str(out[0]) == str(_failure(tight, 0.6))
    _agree(tight.run(0.0), out[1])


def _failure(case, pga):
    try:
        case.run(pga)
    except RunFailure as exc:
        return exc
    raise AssertionError("the run did not diverge")


def test_the_batch_benchmark_reports_the_contracts_shape():
    from railquake_cli.bench import bench_batch

    out = bench_batch(lanes=(4,), window_duration_s=0.3)
    assert out["runs"] == 4
    for key in ("runs_per_core_s", "single_runs_per_core_s", "speedup"):
        assert out[key] > 0, key
    assert out["speedup"] == pytest.approx(out["runs_per_core_s"] / out["single_runs_per_core_s"])
    assert set(out["by_lanes"]) == {"4"}
