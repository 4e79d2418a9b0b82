"""The geometry table (integrator.geometry_table, issue 24): every run of a prepared case passes
the same wheelset positions over the same irregularity sample, so the first run keeps the
positions, shape functions and irregularities and later runs read them. The table is a cache:
a run gives the same bits with it, without it, and after a run that filled only part of it (in
one process: one machine, one build, docs/results-format.md, "Reproducibility")."""

from __future__ import annotations

import numpy as np
import pytest

from railquake_cli.bench import standard_case
from railquake_cli.model import integrator


def _no_table(case):
    n_ws = case.params.train.cars * case._ws_x.size
    case._geo = integrator.geometry_table(0, n_ws, 1, 0)  # zero rows: computed every step
    return case


def _same(a, b) -> None:
    np.testing.assert_array_equal(a.track_sums, b.track_sums)
    np.testing.assert_array_equal(a.bridge_state_end, b.bridge_state_end)
    assert (a.max_qp, a.steps, a.iterations, a.max_unloading, a.max_wheelset_lateral_N) == (
        b.max_qp,
        b.steps,
        b.iterations,
        b.max_unloading,
        b.max_wheelset_lateral_N,
    )
    assert a.exceedance == b.exceedance
    if a.histories is not None:
        for key, x in a.histories.items():
            np.testing.assert_array_equal(x, b.histories[key], err_msg=key)


@pytest.fixture(scope="module")
def cases():
    return standard_case("numba", cars=2, window_duration_s=0.6), _no_table(
        standard_case("numba", cars=2, window_duration_s=0.6)
    )


def test_the_table_fills_at_the_first_run_and_changes_no_bit(cases):
    table, plain = cases
    # a run stopped early (2 g) fills part of the table; the next ones read that part and fill
    # the rest; the bisection's order of amplitudes
    for pga in (2.0, 0.0, 1.0, 0.5, 0.25, 0.375):
        _same(table.run(pga), plain.run(pga))
    assert table._geo[2][0] == table.n_steps + 1  # filled to the end
    assert plain._geo[0].shape[0] == 0
    _same(table.run(0.3, stop_on_exceed=False, histories=True), plain.run(0.3, False, True))


def test_the_table_stores_what_the_kernel_computes(cases):
    table, _ = cases
    span, f, fill = table._geo
    b = table.bridge
    nsin = max(b.n_lat_local, b.n_vert, b.n_tors)
    n_ws_car = table._ws_x.size
    for s1 in (0, 17, fill[0] - 1):
        x = (
            table._car_x0[:, None] + table._ws_x[None, :]
        ).ravel() + table.speed_mps * table.dt_s * s1
        s = np.clip(np.floor_divide(x, b.span_m).astype(int), 0, b.n_spans - 1)
        np.testing.assert_array_equal(span[s1], s)
        xi = x / b.span_m - s
        np.testing.assert_allclose(f[s1, :, 0], xi, rtol=0, atol=1e-12)
        for n in range(nsin):
            np.testing.assert_allclose(f[s1, :, 1 + n], np.sin((n + 1) * np.pi * xi), atol=1e-12)
    assert span.shape == (table.n_steps + 1, table.params.train.cars * n_ws_car)


def test_a_table_above_the_cap_keeps_its_first_steps_only():
    per_row = 32 * 8 * (1 + 1 + 4 + 4)
    span, f, fill = integrator.geometry_table(10**6, 32, 4, max_bytes=1000 * per_row + 5)
    assert span.shape == (1000, 32) and f.shape == (1000, 32, 9) and fill[0] == 0
    span, f, fill = integrator.geometry_table(1000, 32, 4)
    assert span.shape == (1001, 32) and f.shape == (1001, 32, 9)


def test_a_partial_table_changes_no_bit():
    """A run longer than the cap: the table's steps are read, the later ones computed."""
    part = standard_case("numba", cars=2, window_duration_s=0.6)
    plain = _no_table(standard_case("numba", cars=2, window_duration_s=0.6))
    n_ws = part.params.train.cars * part._ws_x.size
    b = part.bridge
    nsin = max(b.n_lat_local, b.n_vert, b.n_tors)
    rows = part.n_steps // 3
    part._geo = integrator.geometry_table(
        part.n_steps, n_ws, nsin, max_bytes=rows * n_ws * 8 * (2 + nsin + 4)
    )
    assert part._geo[0].shape[0] == rows
    for pga in (2.0, 0.5, 0.25):
        _same(part.run(pga), plain.run(pga))
    assert part._geo[2][0] == rows  # filled as far as it goes
    _same(part.run(0.3, stop_on_exceed=False, histories=True), plain.run(0.3, False, True))
