"""The default 3D study in reduced form: the shipped orbit, invariance, exact sensitivities
against finite differences on random entries, and the whole exp design through the CLI
followed by short rigid and compliant walks."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from bipedctl.cli.main import app
from bipedctl.cli.study import Study
from bipedctl.config.loader import config_path
from bipedctl.poincare import PoincarePlant

runner = CliRunner()
STUDY = config_path("studies", "biped3d-exp")


@pytest.fixture(scope="module")
def setup():
    st = Study.open(STUDY)
    orbit = st.orbit()  # the shipped orbit: its hashes match the robot and gait files
    return st, orbit, PoincarePlant(st.model, orbit, st.layout)


def test_shipped_orbit_is_a_symmetric_gait(setup):
    st, orbit, _ = setup
    m = orbit.metrics
    assert m["speed"] == pytest.approx(0.6, rel=1e-5) and m["cmt"] <= 0.07
    assert m["constraint_violation"] < 1e-7
    assert np.all(np.diff(orbit.phase("R").theta()) > 0) and np.all(np.diff(orbit.phase("L").theta()) > 0)
    # the left step is the mirror image: the L phase starts where Δ_RL sends x*
    n = st.model.n
    qd_plus = np.array(st.model.pinned("R").impact(orbit.x_star[:n], orbit.x_star[n:])[0]).ravel()
    np.testing.assert_allclose(np.concatenate([orbit.x_star[:n], qd_plus]), orbit.phase("L").nodes[:, 0],
                               atol=1e-9)


def test_layout_is_the_papers(setup):
    st, _, plant = setup
    assert len(st.layout.xi0) == 78 and len(plant.free) == 78
    assert "R.prosthesis.H_hat[2,3]" in st.layout.names


def test_invariance_and_sensitivities(setup):
    st, orbit, plant = setup
    rng = np.random.default_rng(7)
    xi = st.layout.xi0 + 0.02 * rng.normal(size=78)
    assert np.abs(plant.stride(orbit.x_star, xi) - orbit.x_star).max() < 1e-7
    lin = plant(xi)
    assert lin.A.shape == (17, 17) and lin.B.shape == (17, 9) and lin.C.shape == (3, 17)
    _, _, dDP, dB = plant.full_jacobians(xi)
    for k in rng.choice(78, 3, replace=False):
        e = np.zeros(78)
        e[plant.free[k]] = 1e-5
        Dp, Bp, _, _ = plant.full_jacobians(xi + e)
        Dm, Bm, _, _ = plant.full_jacobians(xi - e)
        assert np.abs((Dp - Dm) / 2e-5 - dDP[k]).max() < 1e-5 * np.abs(dDP[k]).max()


def test_3d_design_walks_on_rigid_and_compliant_ground(tmp_path):
    """The whole default exp design through the CLI (about 25 s), then its controller walks
    off the orbit: 20 rigid steps under 1e-4 impact disturbances and 10 compliant steps.
    (Not 1e-3: the design path depends on the machine's rounding, and the default design
    found on one 2-core machine, ρ 0.612, falls at 1e-3 after 3 steps where the shipped
    ρ 0.668 one walks; see the robustness matrix, issue 13.)"""
    out = tmp_path / "exp3d"
    res = runner.invoke(app, ["design", "exp", "--out", str(out)])
    assert res.exit_code == 0, res.output
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "converged" and rep["final"]["spectral_radius"] < 0.7
    ctrl = str(out / "controller.yaml")
    for model, extra in (("rigid", ["--perturb", "0.002", "--disturbance", "0.0001", "--steps", "20"]),
                         ("compliant", ["--perturb", "0", "--steps", "10"])):
        sim = tmp_path / model
        res = runner.invoke(app, ["simulate", "--controller", ctrl, "--model", model, *extra, "--out", str(sim)])
        assert res.exit_code == 0, res.output
        summary = json.loads((sim / "summary.json").read_text())["controller"]
        assert not summary["fell"] and summary["steps_completed"] == int(extra[-1])


def test_heading_free_controller_is_designed_on_the_quotient(setup):
    """A controller that reads neither the torso yaw nor an absolute yaw: rotating the state
    about the vertical commutes with the stride map (DP e = e, exactly, for any ξ), and the
    plant's chart drops that direction. The paper's layout reads the yaw: full chart."""
    st, orbit, plant = setup
    assert plant.heading is None and plant(st.layout.xi0).A.shape == (17, 17)
    free = Study.open(config_path("studies", "biped3d-heading-free"))
    quotient = PoincarePlant(free.model, orbit, free.layout)
    k = free.model.heading_coordinate()
    assert quotient.heading == k == st.model.coordinates.index("torso_yaw")
    rng = np.random.default_rng(3)
    xi = free.layout.xi0 + 0.05 * rng.normal(size=len(free.layout.xi0))
    DP, _, dDP, _ = quotient.full_jacobians(xi)
    e = np.eye(2 * st.model.n)[k]
    assert np.abs(DP @ e - e).max() < 1e-9 and np.abs(dDP @ e).max() < 1e-9
    lin = quotient(xi)
    assert lin.A.shape == (16, 16)
    # the quotient keeps every eigenvalue of the full map but the heading's 1
    full = np.sort(np.abs(np.linalg.eigvals(quotient.chart.T @ DP @ quotient.chart)))
    with_heading = np.sort(np.abs(np.linalg.eigvals(DP[np.ix_(*(2 * [np.r_[:2 * st.model.n]]))])))
    assert np.isclose(with_heading, 1.0, atol=1e-8).any()
    np.testing.assert_allclose(np.sort(np.abs(np.linalg.eigvals(lin.A))), full, rtol=1e-8, atol=1e-10)
    # the nonlinear map: the rotated fixed point is a fixed point
    np.testing.assert_allclose(quotient.stride(orbit.x_star + 0.1 * e, xi), orbit.x_star + 0.1 * e, atol=1e-7)


def test_h2_step_on_the_3d_plant_solves_with_an_exact_bound(setup):
    """The first H2 step of the shipped 3D H2 design (from the shipped exp design, ρ 0.649):
    its Gramian is numerically singular (A has three zero singular values), which left every
    step at Ipopt's cap with ε ≈ 0. With the regularized equality form it solves to Ipopt's
    tolerance, µ is the Lyapunov H2² of the step's model, and the step is the reduced step's
    optimum to 1e-3 (2.5919 against 2.5916; ε ≈ 0 ended at 4.39 after 3000 iterations)."""
    from scipy.linalg import solve_discrete_lyapunov

    from bipedctl.bmi import H2StepSolver, h2_norm
    from bipedctl.bmi.iterate import _scaled
    from bipedctl.bmi.nonsmooth import ReducedH2Step

    start = Path(__file__).resolve().parents[1] / "results" / "biped3d-exp" / "controller.yaml"
    if not start.is_file():
        pytest.skip("the shipped exp design is not in this checkout")
    _, orbit, _ = setup
    st = Study.open(STUDY, start)
    plant = PoincarePlant(st.model, orbit, st.layout)  # its balanced chart fixed at the start, as in `design h2`
    lin = _scaled(plant(st.layout.xi0), st.layout.parameter_scale[plant.free])
    assert np.linalg.svd(lin.A, compute_uv=False)[-3:].max() < 1e-12 * np.linalg.norm(lin.A, 2)
    step = H2StepSolver(lin.n, lin.p, lin.B.shape[1], lin.C.shape[0], w=0.1).solve(lin)
    assert step.solver_success and step.rho_hat < 1, step.solver_status
    A, B = lin.A_hat(step.dxi), lin.B_hat(step.dxi)
    assert step.mu == pytest.approx(h2_norm(A, B, lin.C) ** 2, rel=1e-9)
    np.testing.assert_allclose(step.W, solve_discrete_lyapunov(A, B @ B.T), rtol=1e-9, atol=1e-9)
    # the exact reduced step: no barrier on the cap (with it the optimum moves by 5e-5, to
    # 2.59171, inside the stability margin; here the cap of 1 is far from binding)
    best = ReducedH2Step(w=0.1, barrier=0.0).solve(lin)
    assert best.objective <= step.objective <= best.objective * (1 + 1e-3)
    assert step.objective < 0.5 * 0.1 * h2_norm(lin.A, lin.B, lin.C) ** 2
