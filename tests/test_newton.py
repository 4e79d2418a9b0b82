"""The modified-Newton wheel–rail force iteration (issue 12): its matrix against the contact
law's closed-form derivatives, and its converged runs against plain fixed-point iteration."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from railquake_cli.model import integrator
from railquake_cli.model.contact import CP_F22, CP_G, CP_P0


def _case(iteration: str, cars: int = 2, duration_s: float = 3.0):
    from railquake_cli.bench import STANDARD_RECORD
    from railquake_cli.model.params import ModelParams, SolverParams, TrainParams
    from railquake_cli.model.run import prepare_case
    from railquake_cli.records import load_record

    rec = load_record(STANDARD_RECORD)
    params = ModelParams(
        train=TrainParams(cars=cars), solver=SolverParams(iteration=iteration, kernel="numba")
    )
    return prepare_case(params, rec.accel_g, rec.meta.dt_s, 300.0, 0.7, (4.0, 4.0 + duration_s))


def test_newton_matrix_matches_the_closed_form_jacobian():
    """J = ∂f/∂u·∂u/∂F + ∂f/∂v·∂v/∂F with the Hertz and Kalker derivatives written out by hand
    (vertical: −2·1.5·√(δ/G)/G per wheelset; lateral creep: −2·f22/V per unit ẏ)."""
    case = _case("newton", cars=1)
    cp = case._cp
    theta = case.params.solver.theta
    wc = integrator.wilson_constants(case.dt_s, theta)
    a4, a7, a8 = wc[4], wc[7], wc[8]
    N = integrator.contact_newton_matrix(
        case._khat_inv, case._ws_dofs, cp, case.speed_mps, case.dt_s, theta
    )
    G = case._khat_inv[np.ix_(case._ws_dofs, case._ws_dofs)]
    J = np.eye(G.shape[0]) - np.linalg.inv(N)
    delta = cp[CP_G] * cp[CP_P0] ** (2.0 / 3.0)
    kz = 2.0 * 1.5 * math.sqrt(delta / cp[CP_G]) / cp[CP_G]  # both wheels' Hertz stiffness
    cy = 2.0 * cp[CP_F22] / case.speed_mps  # both wheels' lateral creep damping
    for w in range(G.shape[0] // 4):
        z = 4 * w + 1
        # row Fz: ∂Fz/∂z · ∂z/∂F (the φ and ψ terms vanish at the centred static state)
        expect_z = -kz * a8 * a4 * theta * G[z, :]
        assert np.allclose(J[z], expect_z, rtol=1e-5, atol=1e-9 * np.abs(expect_z).max())
        y = 4 * w
        # row Fy: gravity (conicity) stiffness and creep damping in ẏ, plus the φ̇ creep term
        # (r0 φ̇) and the ψ term (−f22·(−ψ)): compare the ẏ part through its own column sum
        expect_vy = -cy * a7 * a4 * theta * G[y, :]
        assert np.dot(J[y], G[y]) == pytest.approx(np.dot(expect_vy, G[y]), rel=0.05), (
            "the lateral creep damping should dominate Fy's dependence on its own force"
        )
    # the iteration matrix contracts: the fixed-point map's spectral radius is J's
    rho = max(abs(np.linalg.eigvals(J)))
    assert 0.0 < rho < 1.0


def test_newton_and_fixed_point_converge_to_the_same_run():
    a = _case("fixed_point").run(0.25, stop_on_exceed=False)
    b = _case("newton").run(0.25, stop_on_exceed=False)
    assert a.nonconverged_steps == 0 and b.nonconverged_steps == 0
    # both stop at |f(F) − F| < 1 N on forces of ~70 kN: the runs agree to that resolution
    assert b.max_qp == pytest.approx(a.max_qp, rel=1e-4)
    assert b.max_unloading == pytest.approx(a.max_unloading, abs=1e-4)
    scale = np.max(np.abs(a.track_accel_mps2))
    assert np.max(np.abs(a.track_accel_mps2 - b.track_accel_mps2)) < 1e-5 * scale
    # and Newton needs fewer iterations per step
    assert b.iterations / b.steps < a.iterations / a.steps - 0.5


def test_newton_twin_agrees_with_the_numba_kernel():
    num = _case("newton", cars=1, duration_s=1.0)
    twin = _case("newton", cars=1, duration_s=1.0)
    twin.params = dataclasses.replace(
        twin.params, solver=dataclasses.replace(twin.params.solver, kernel="numpy")
    )
    a = num.run(0.3, stop_on_exceed=False)
    b = twin.run(0.3, stop_on_exceed=False)
    assert a.iterations == b.iterations
    assert b.max_qp == pytest.approx(a.max_qp, rel=1e-9)
    assert np.allclose(a.track_accel_mps2, b.track_accel_mps2, rtol=1e-8, atol=1e-10)


def test_iteration_setting_is_validated():
    from railquake_cli.errors import ParameterError
    from railquake_cli.model.params import SolverParams

    with pytest.raises(ParameterError, match="solver.iteration"):
        SolverParams(iteration="broyden").validate()


def test_files_from_before_the_newton_iteration_can_be_resumed(tmp_path, runner):
    """A study that asks for solver.iteration: fixed_point hashes as results files written
    before the setting existed (their scheme); the default study is refused with a hint."""
    from studies import run_study_text, tiny_study

    from railquake_cli.cli.main import cli
    from railquake_cli.study.config import parse_study
    from railquake_cli.study.identity import config_diff

    text = tiny_study("resume-fp")
    fp = text + "solver:\n  iteration: fixed_point\n"
    a = parse_study(text, "a.yaml")
    b = parse_study(fp, "b.yaml")
    assert '"iteration"' in a.canonical and '"iteration"' not in b.canonical
    assert config_diff(b.canonical, a.canonical) == ["model.solver.iteration: (absent) -> newton"]
    # a file written with the old scheme's hash: resumable with fixed_point, refused otherwise
    out = run_study_text(tmp_path, fp, "old")
    (tmp_path / "new.yaml").write_text(text)
    r = runner.invoke(cli, ["run", str(tmp_path / "new.yaml"), "-o", str(out), "-q"])
    assert r.exit_code == 2
    assert "iteration: fixed_point" in r.output and "predates" in r.output
    r = runner.invoke(cli, ["run", str(tmp_path / "old.yaml"), "-o", str(out), "-q"])
    assert r.exit_code == 0, r.output
