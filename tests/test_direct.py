"""The direct BFGS design (bmi/direct.py): exact gradients of ρ and of the H2 norm against
central differences, a known nonsmooth minimum of ρ, certificates, and the CLI path."""

import json

import numpy as np
import pytest
from specs import study_spec

from bipedctl.bmi import h2_norm, spectral_radius
from bipedctl.bmi.direct import (
    design_direct,
    exp_certificate,
    gradient_jacobian,
    h2_squared_gradient,
    newton_polish,
    radius_gradient,
    resolvent_gradient,
)
from bipedctl.bmi.linear import Linearization, stability_radius
from bipedctl.bmi.plants import MatrixPlant


def _central(f, x, h=1e-6):
    return np.array([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(len(x))])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_radius_gradient_matches_central_differences(seed):
    p = MatrixPlant.random(7, 9, rho=1.2, seed=seed, quadratic=0.05)
    xi = 0.2 * np.random.default_rng(seed).normal(size=9)
    lin = p(xi)
    r, g = radius_gradient(lin.A, lin.dA)
    assert r == pytest.approx(spectral_radius(lin.A))
    fd = _central(lambda z: spectral_radius(p(z).A), xi)
    np.testing.assert_allclose(g, fd, rtol=1e-4, atol=1e-7)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_h2_gradient_matches_central_differences(seed):
    """Both terms (through A and through B) matter: a missing one or a sign fails."""
    p = MatrixPlant.random(6, 8, rho=0.8, seed=seed, quadratic=0.05)
    xi = 0.1 * np.random.default_rng(seed).normal(size=8)
    j, g = h2_squared_gradient(p(xi))
    assert j == pytest.approx(h2_norm(p(xi).A, p(xi).B, p(xi).C) ** 2, rel=1e-10)
    fd = _central(lambda z: h2_norm(p(z).A, p(z).B, p(z).C) ** 2, xi)
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-8 * abs(j))
    frozen_b = Linearization(p(xi).A, p(xi).B, p(xi).C, p(xi).dA, 0 * p(xi).dB)
    assert np.abs(h2_squared_gradient(frozen_b)[1] - fd).max() > 1e-3 * np.abs(fd).max()


def _ill_conditioned_quartic(seed: int):
    """f = ½ xᵀHx + ¼ Σ x⁴ with curvatures 1 … 1e8 in a random basis (as the 3D exp step's
    1 … 4.5e8), its exact gradient and Hessian."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    H = Q @ np.diag(np.logspace(0, 8, 6)) @ Q.T

    def f(x):
        return 0.5 * x @ H @ x + 0.25 * np.sum(x**4), H @ x + x**3

    return f, lambda x: H + np.diag(3 * x**2)


@pytest.mark.parametrize("seed", range(3))
def test_gradient_jacobian_is_the_hessian(seed):
    f, hessian = _ill_conditioned_quartic(seed)
    x = np.random.default_rng(seed + 10).normal(size=6)
    np.testing.assert_allclose(gradient_jacobian(f, x), hessian(x), rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("seed", range(3))
def test_newton_polish_reaches_the_minimum_where_the_gradient_test_cannot_tell(seed):
    """From a point 1e-7 off the minimum along the stiffest direction ‖∇f‖ is ~10 (a gradient
    test says "not solved") while f is within 1e-6 of its minimum; Newton's decrement tells
    the two apart, and the polish lands on x = 0 with λ² at rounding level."""
    f, hessian = _ill_conditioned_quartic(seed)
    w, V = np.linalg.eigh(hessian(np.zeros(6)))
    x0 = 1e-7 * V[:, -1] + 1e-3 * V[:, 0]
    assert np.linalg.norm(f(x0)[1]) > 1.0
    x, fx, decrement = newton_polish(f, x0)
    assert np.abs(x).max() < 1e-8 and fx < 1e-12  # f at its minimum 0 to the tolerance
    assert decrement / 2 <= 1e-12
    assert f(x)[0] <= f(x0)[0]


def test_newton_polish_refuses_a_saddle():
    """No minimum where the Hessian is indefinite: the decrement is inf (not solved)."""
    def f(x):
        return x[0] ** 2 - x[1] ** 2, np.array([2 * x[0], -2 * x[1]])

    assert newton_polish(f, np.array([1e-3, 1e-3]))[2] == np.inf


class _TwoByTwo:
    """A(ξ) = [[a, 1], [ξ, b]]: real eigenvalues (a+b)/2 ± √(((a−b)/2)² + ξ) for ξ above
    −((a−b)/2)², a complex pair of modulus √(ab − ξ) below; min ρ = |a+b|/2, at the kink
    ξ = −((a−b)/2)² where the eigenvalues coalesce."""

    free = np.array([0])

    def __init__(self, a: float, b: float) -> None:
        self.a, self.b = a, b

    def __call__(self, xi):
        A = np.array([[self.a, 1.0], [xi[0], self.b]])
        dA = np.array([[[0.0, 0.0], [1.0, 0.0]]])
        return Linearization(A, np.eye(2), np.eye(2), dA, np.zeros((1, 2, 2)))


def test_bfgs_finds_the_known_nonsmooth_minimum_of_rho():
    plant = _TwoByTwo(0.9, 0.1)
    res, cert = design_direct(plant, np.array([0.3]), "exp")
    assert res.final.spectral_radius == pytest.approx(0.5, abs=2e-3)
    assert res.xi[0] == pytest.approx(-0.16, abs=5e-3)
    assert cert["plant_evaluations"] > 0


def test_exp_design_reaches_the_target_with_a_certificate():
    p = MatrixPlant.random(8, 20, rho=1.7, seed=4, quadratic=0.02)
    res, cert = design_direct(p, np.zeros(20), "exp", target_rho=0.65)
    assert res.status == "converged" and res.final.spectral_radius < 0.65
    A = p(res.xi).A
    mu, W = exp_certificate(A)
    lhs = (1 - mu) * W - A @ W @ A.T
    assert np.linalg.eigvalsh(lhs).min() > 0  # (1 − µ)W − AWAᵀ ≻ 0 at the design
    assert np.sqrt(1 - mu) == pytest.approx(spectral_radius(A), rel=2e-3)  # Lemma 1's µ, up to the slack
    assert np.sqrt(1 - mu) > spectral_radius(A)  # and never below ρ: no µ certifies more


def test_h2_design_keeps_the_stability_cap_and_reaches_a_stationary_point():
    p = MatrixPlant.random(6, 10, rho=0.7, seed=2)
    xi0 = np.zeros(10)
    res, cert = design_direct(p, xi0, "h2", max_rho=0.95, max_iter=500)
    lin = p(res.xi)
    assert res.final.h2_norm < 0.8 * res.initial.h2_norm
    assert spectral_radius(lin.A) < 0.95
    assert cert["h2_bound_mu"] == pytest.approx(h2_norm(lin.A, lin.B, lin.C) ** 2, rel=1e-9)
    j, g = h2_squared_gradient(lin)
    if spectral_radius(lin.A) < 0.94:  # interior minimum: the gradient vanishes there
        assert np.linalg.norm(g) < 1e-4 * j


@pytest.mark.parametrize("seed", [0, 1])
def test_h2_barrier_keeps_the_minimum_inside_the_cap_with_fewer_evaluations(seed):
    """Where the cap binds, BFGS on the hard cap stops on it after a few iterations (each
    line search bisecting against the wall); with the log barrier it ends strictly inside,
    at a lower H2, in fewer plant evaluations."""
    p = MatrixPlant.random(6, 10, rho=0.7, seed=seed)
    hard, c_hard = design_direct(p, np.zeros(10), "h2", max_rho=0.72, max_iter=200)
    soft, c_soft = design_direct(p, np.zeros(10), "h2", max_rho=0.72, max_iter=200, barrier=1e-3)
    assert hard.final.spectral_radius == pytest.approx(0.72, abs=1e-6)  # on the wall
    assert soft.final.spectral_radius < 0.71 and soft.final.h2_norm < hard.final.h2_norm
    assert c_soft["plant_evaluations"] < c_hard["plant_evaluations"]
    lin = p(soft.xi)  # the report's µ is the true H2², not the barrier objective
    assert soft.iterations[-1].mu == pytest.approx(h2_norm(lin.A, lin.B, lin.C) ** 2, rel=1e-9)
    assert c_soft["h2_squared"] == pytest.approx(soft.final.h2_norm**2, rel=1e-9)


def test_h2_target_stops_bfgs_once_it_is_met():
    """With target_h2 BFGS stops at the first iterate whose H2 norm is at most the target:
    fewer iterations than the free run, which goes lower, and the iterate before it was above."""
    p = MatrixPlant.random(6, 10, rho=0.7, seed=0)
    free, _ = design_direct(p, np.zeros(10), "h2", max_rho=0.9, max_iter=200, barrier=1e-3)
    target = 0.5 * (free.initial.h2_norm + free.final.h2_norm)
    res, cert = design_direct(p, np.zeros(10), "h2", max_rho=0.9, max_iter=200, barrier=1e-3, target_h2=target)
    assert cert["bfgs_status"] == "target met" and res.status == "converged"
    assert res.final.h2_norm <= target < res.iterations[-2].h2_norm
    assert len(res.iterations) < len(free.iterations) and free.final.h2_norm < res.final.h2_norm


def test_h2_target_reduction_through_the_cli(tmp_path, orbit):
    """h2.target_reduction r stops the planar BFGS-H2 at H2 ≤ (1 − r)·H2(ξ⁰); r outside (0, 1)
    is a config error (exit 2, nothing written)."""
    import yaml
    from typer.testing import CliRunner

    from bipedctl.cli.main import app
    from bipedctl.config.loader import config_path

    src = config_path("studies", "biped2d-exp")
    study = study_spec("biped2d-exp")
    exp = tmp_path / "exp"
    assert CliRunner().invoke(app, ["design", "exp", str(src), "--out", str(exp)]).exit_code == 0
    for r, code in ((0.3, 0), (1.0, 2)):
        path = tmp_path / f"s{r}.yaml"
        path.write_text(yaml.safe_dump(study | {"h2": {"method": "bfgs", "barrier": 1e-3, "target_reduction": r}}))
        out = tmp_path / f"h2-{r}"
        res = CliRunner().invoke(app, ["design", "h2", str(path), "--from", str(exp), "--out", str(out)])
        assert res.exit_code == code, res.output
        if code:
            assert "target_reduction" in res.output and "Traceback" not in res.output and not out.exists()
            continue
        rep = json.loads((out / "report.json").read_text())
        assert rep["direct"]["bfgs_status"] == "target met"
        assert rep["final"]["h2_norm"] <= 0.7 * rep["initial"]["h2_norm"] * (1 + 1e-12)


def test_h2_design_refuses_an_unstable_start():
    p = MatrixPlant.random(5, 6, rho=1.3, seed=0)
    res, _ = design_direct(p, np.zeros(6), "h2")
    assert res.status == "not_converged" and "not exponentially stable" in res.reason


def test_design_with_bfgs_through_the_cli(tmp_path, orbit):
    """The planar study, ``design exp --method bfgs`` then ``design h2 --method bfgs``."""
    from typer.testing import CliRunner

    from bipedctl.cli.main import app
    from bipedctl.config.loader import config_path

    study = str(config_path("studies", "biped2d-exp"))
    out = tmp_path / "exp"
    res = CliRunner().invoke(app, ["design", "exp", study, "--method", "bfgs", "--out", str(out)])
    assert res.exit_code == 0, res.output
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "converged" and rep["final"]["spectral_radius"] < rep["settings"]["target_rho"]
    assert rep["step_mode"] == "bfgs" and rep["direct"]["plant_evaluations"] >= len(rep["iterations"])
    h2 = tmp_path / "h2"
    res = CliRunner().invoke(app, ["design", "h2", study, "--from", str(out), "--method", "bfgs", "--out", str(h2)])
    assert res.exit_code == 0, res.output
    rep2 = json.loads((h2 / "report.json").read_text())
    assert rep2["final"]["h2_norm"] < rep2["initial"]["h2_norm"]
    assert rep2["final"]["spectral_radius"] < rep2["direct"]["rho_cap"]


def test_bad_method_is_a_config_error(tmp_path):
    from typer.testing import CliRunner

    from bipedctl.cli.main import app

    out = tmp_path / "x"
    res = CliRunner().invoke(app, ["design", "exp", "--method", "newton", "--out", str(out)])
    assert res.exit_code == 2 and "--method" in res.output and "Traceback" not in res.output
    assert not out.exists()


# -- the H2 step on its reduced form (bmi/nonsmooth.py ReducedH2Step) --

@pytest.mark.parametrize("seed", range(4))
def test_reduced_h2_step_is_the_cholesky_step_with_an_exact_bound(seed):
    """At the paper's w = 0.1, where the Cholesky NLP solves, both reach the same step
    objective w µ + ‖Δξ‖²; the reduced step's µ is the Lyapunov H2² of (Â, B̂, C) itself, and
    its gradient vanishes at the step."""
    from bipedctl.bmi.nonsmooth import ReducedH2Step
    from bipedctl.bmi.steps import H2StepSolver

    n, p = (8, 20) if seed % 2 else (17, 78)
    lin = MatrixPlant.random(n, p, rho=0.8, seed=seed)(np.zeros(p))
    chol = H2StepSolver(n, p, lin.B.shape[1], lin.C.shape[0], w=0.1).solve(lin)
    solver = ReducedH2Step(w=0.1)
    red = solver.solve(lin)
    assert chol.solver_success and red.solver_success, (chol.solver_status, red.solver_status)
    assert red.objective <= chol.objective * (1 + 1e-6)
    assert red.objective == pytest.approx(chol.objective, rel=1e-4)
    true = h2_norm(lin.A_hat(red.dxi), lin.B_hat(red.dxi), lin.C) ** 2
    assert red.mu == pytest.approx(true, rel=1e-9)
    # the returned P is the Gramian: P − ÂPÂᵀ − B̂B̂ᵀ = 0
    A, B = lin.A_hat(red.dxi), lin.B_hat(red.dxi)
    assert np.abs(red.W - A @ red.W @ A.T - B @ B.T).max() < 1e-9 * np.abs(red.W).max()
    assert solver.last_decrement / 2 <= 1e-10 * max(1.0, red.objective)


def test_reduced_h2_step_stops_short_of_the_stability_boundary():
    """At w = 1 on n = 17 the unconstrained step runs to ρ(Â) → 1 with µ finite (the marginal
    mode leaves C's view); the reduced step stops halfway from ρ(A) to 1 (or at max_rho)."""
    from bipedctl.bmi.nonsmooth import ReducedH2Step

    lin = MatrixPlant.random(17, 78, rho=0.8, seed=0)(np.zeros(78))
    rho0 = spectral_radius(lin.A)
    step = ReducedH2Step(w=1.0, max_rho=0.9).solve(lin)
    assert step.rho_hat < max(0.9, 0.5 * (1 + rho0))
    assert step.mu < h2_norm(lin.A, lin.B, lin.C) ** 2


@pytest.mark.parametrize("seed", range(4))
def test_reduced_h2_step_with_the_barrier_is_solved_inside_the_cap(seed):
    """Where H2 keeps falling up to the cap (w = 1, n = 17), the walled step stops on it with
    a nonzero gradient (the line search bisecting against the wall); with the barrier on
    ρ(Â) < cap the step ends inside it at a zero gradient and a lower true objective
    w µ + ‖Δξ‖² (µ the Lyapunov H2² of the step, not the barrier's objective)."""
    from bipedctl.bmi.nonsmooth import ReducedH2Step

    lin = MatrixPlant.random(17, 78, rho=0.8, seed=seed)(np.zeros(78))
    walled = ReducedH2Step(w=1.0, max_rho=0.9, barrier=0.0)
    wall = walled.solve(lin)
    solver = ReducedH2Step(w=1.0, max_rho=0.9)
    step = solver.solve(lin)
    assert not wall.solver_success and wall.rho_hat == pytest.approx(0.9, abs=1e-6)
    assert step.solver_success, step.solver_status
    assert solver.last_decrement / 2 <= 1e-10 * max(1.0, step.objective)
    assert step.rho_hat < 0.9 - 1e-3
    assert step.objective < wall.objective
    A, B = lin.A_hat(step.dxi), lin.B_hat(step.dxi)
    mu = h2_norm(A, B, lin.C) ** 2
    assert step.mu == pytest.approx(mu, rel=1e-9)
    assert step.objective == pytest.approx(mu + step.dxi @ step.dxi, rel=1e-12)


def test_planar_h2_design_with_the_reduced_step(planar_plant, planar_design):
    from bipedctl.bmi import design_h2
    from bipedctl.bmi.nonsmooth import ReducedH2Step

    start = planar_design(1.0, 10)
    res = design_h2(planar_plant, start.xi, w=0.1, max_iter=3, max_rho=0.9, solver=ReducedH2Step(w=0.1, max_rho=0.9))
    assert res.ok and res.final.h2_norm < 0.6 * res.initial.h2_norm
    assert res.final.spectral_radius < max(0.9, res.initial.spectral_radius)
    for rec in res.iterations:  # µ of each step is the linearized model's H2², not a loose bound
        assert np.isfinite(rec.mu) and rec.mu > 0


def test_a_start_whose_model_is_not_finite_ends_cleanly():
    """A measured model that fell at the start (NaN A) gives a 'not converged' result with
    an infinite ρ, not an exception."""
    p = MatrixPlant.random(5, 6, rho=1.2, seed=3)

    def fell(xi):
        lin = p(xi)
        return Linearization(np.full_like(lin.A, np.nan), lin.B, lin.C, lin.dA, lin.dB)
    fell.free = p.free
    res, cert = design_direct(fell, np.zeros(6), "exp", target_rho=0.9, max_iter=5)
    assert res.status == "not_converged" and res.initial.spectral_radius == np.inf
    assert "outside the objective's domain" in res.reason


def test_stability_radius_of_a_normal_matrix_is_its_distance_to_the_circle():
    Q, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(5, 5)))
    A = Q @ np.diag([0.7, -0.5, 0.2, 0.1, -0.05]) @ Q.T
    assert stability_radius(A).value == pytest.approx(0.3, rel=1e-8)


@pytest.mark.parametrize("seed", [0, 1])
def test_stability_radius_is_the_size_of_the_smallest_destabilizing_error(seed):
    """A + r u vᴴ has the eigenvalue e^{iω} (‖r u vᴴ‖ = r), and no frequency on a fine grid
    has a smaller σ_min(zI − A): r is the distance to instability, not an estimate of it."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(6, 6)) + 4 * np.triu(rng.normal(size=(6, 6)), 1)  # strongly non-normal
    A *= 0.8 / spectral_radius(A)
    sr = stability_radius(A)
    assert 0 < sr.value < 1 - spectral_radius(A)  # non-normality: below the normal-matrix figure
    worst = A + sr.value * np.outer(sr.u, sr.v.conj())
    z = np.exp(1j * sr.omega)
    assert np.min(np.abs(np.linalg.eigvals(worst) - z)) < 1e-6
    grid = np.linspace(0, 2 * np.pi, 20001)
    brute = min(np.linalg.svd(np.exp(1j * w) * np.eye(6) - A, compute_uv=False)[-1] for w in grid)
    assert sr.value <= brute + 1e-12 and sr.value == pytest.approx(brute, rel=1e-4)
    assert stability_radius(A / 0.8 * 1.05).value == 0.0  # not Schur stable: no margin


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_resolvent_gradient_matches_central_differences(seed):
    p = MatrixPlant.random(6, 8, rho=0.8, seed=seed, quadratic=0.05)
    xi = 0.1 * np.random.default_rng(seed).normal(size=8)
    j, g = resolvent_gradient(p(xi).A, p(xi).dA)
    assert j == pytest.approx(1 / stability_radius(p(xi).A).value)
    fd = _central(lambda z: 1 / stability_radius(p(z).A).value, xi)
    np.testing.assert_allclose(g, fd, rtol=1e-4, atol=1e-8 * abs(j))


def test_robust_design_widens_the_stability_radius_in_the_given_chart():
    p = MatrixPlant.random(6, 12, rho=0.8, seed=5, quadratic=0.02)
    T = np.diag([1.0, 1.0, 1.0, 0.3, 0.3, 0.3])
    xi0 = np.zeros(12)
    start = stability_radius(T @ p(xi0).A @ np.linalg.inv(T)).value
    res, cert = design_direct(p, xi0, "robust", chart=T, max_iter=200)
    end = stability_radius(T @ p(res.xi).A @ np.linalg.inv(T)).value
    assert res.kind == "exp" and res.status == "converged"
    assert end > 1.5 * start and cert["stability_radius"] == pytest.approx(end, rel=1e-6)


def test_robust_objective_through_the_cli_and_its_config_error(tmp_path, orbit):
    """The planar study with exp.objective: stability_radius, after BFGS on ρ and after the
    BMI steps: the stable design, then BFGS on 1/r; an unknown
    objective is refused (exit 2, nothing written)."""
    import yaml
    from typer.testing import CliRunner

    from bipedctl.cli.main import app

    spec = study_spec("biped2d-exp")
    study = tmp_path / "robust.yaml"
    for method in ("bfgs", "bmi"):
        spec["exp"] = {"method": method, "objective": "stability_radius", "bfgs_iterations": 40,
                       "target_rho": 0.9, "w": 5.0, "max_iter": 10}
        study.write_text(yaml.safe_dump(spec))
        out = tmp_path / f"robust-{method}"
        res = CliRunner().invoke(app, ["design", "exp", str(study), "--out", str(out)])
        assert res.exit_code == 0, res.output
        rep = json.loads((out / "report.json").read_text())
        assert ("stable_stage" in rep["direct"]) == (method == "bfgs")
        assert rep["direct"]["stability_radius"] > 0 and rep["final"]["spectral_radius"] < 1
        stable = [r for r in rep["iterations"] if r["spectral_radius"] < 0.9]
        assert stable, "the exp stage reached the target first"
    spec["exp"] = {"objective": "distance_to_instability"}
    study.write_text(yaml.safe_dump(spec))
    bad = tmp_path / "bad"
    res = CliRunner().invoke(app, ["design", "exp", str(study), "--out", str(bad)])
    assert res.exit_code == 2 and "exp.objective" in res.output and "Traceback" not in res.output
    assert not bad.exists()


def test_eigenvalue_picture_of_a_model_that_is_not_finite(tmp_path):
    """A stacked design whose measured model fell has a NaN A: its spectrum is empty and the
    picture says so instead of raising (it did, after the design itself had ended cleanly)."""
    from bipedctl.bmi.linear import eigenvalues
    from bipedctl.report.plots import eigenvalue_plot

    nan = np.full((3, 3), np.nan)
    assert eigenvalues(nan).size == 0
    np.testing.assert_allclose(np.sort(eigenvalues(np.diag([0.5, -0.2, 0.1])).real), [-0.2, 0.1, 0.5])
    fig = eigenvalue_plot(tmp_path / "eig.png", {"initial": eigenvalues(nan), "designed": eigenvalues(np.eye(2) * 0.5)},
                          target=0.7)
    assert (tmp_path / "eig.png").stat().st_size > 1000
    labels = [t.get_text() for t in fig.legends[0].get_texts()] if fig.legends else \
        [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    assert any("no finite model" in t for t in labels), labels


# -- the exp step on its smooth reduced form (bmi/nonsmooth.py ReducedExpStep) --

@pytest.mark.parametrize("seed", range(3))
def test_reduced_exp_objective_gradient_matches_central_differences(seed):
    """Both parts of ∂ tr W_r (through Â and through r) and the step terms: a sign or a
    missing term fails."""
    from bipedctl.bmi.nonsmooth import ReducedExpStep

    lin = MatrixPlant.random(7, 9, rho=1.2, seed=seed)(np.zeros(9))
    rng = np.random.default_rng(seed)
    dxi = 0.05 * rng.normal(size=9)
    z = np.append(dxi, 1.3 * spectral_radius(lin.A_hat(dxi)))
    f = lambda v: ReducedExpStep.objective(lin, 2.0, 1e-3, v)  # noqa: E731
    np.testing.assert_allclose(f(z)[1], _central(lambda v: f(v)[0], z), rtol=1e-5, atol=1e-8)
    below = z.copy()
    below[-1] = 0.99 * spectral_radius(lin.A_hat(dxi))  # outside the domain r > ρ(Â)
    assert f(below)[0] == np.inf


@pytest.mark.parametrize("a, da, w", [(1.7, 0.8, 0.1), (1.2, -2.0, 5.0), (0.9, 0.3, 1.0)])
def test_reduced_exp_step_tends_to_theorem_1(a, da, w):
    """n = 1: as δ → 0 the step tends to the closed form (41), with an error of order √δ
    (the bias DESIGN.md §3 measured for the Cholesky NLP's δ·trace W)."""
    from bipedctl.bmi import theorem1_step
    from bipedctl.bmi.nonsmooth import ReducedExpStep

    lin = Linearization(np.array([[a]]), np.ones((1, 1)), np.ones((1, 1)), np.array([[[da]]]), np.zeros((1, 1, 1)))
    exact = theorem1_step(a, da, w)
    errors = [abs(ReducedExpStep(w=w, regularization=d).solve(lin).dxi[0] - exact) for d in (1e-6, 1e-10)]
    assert errors[1] < 1e-5 * max(1.0, abs(exact)) and errors[1] < 0.05 * errors[0]


@pytest.mark.parametrize("seed", range(3))
def test_reduced_exp_step_is_solved_and_carries_its_certificate(seed):
    """On n = 17, p = 78 families the step ends where the gradient vanishes; (1 − µ)W − ÂWÂᵀ
    = r²I with r = √(1 − µ) > ρ(Â) (the certificate of Lemma 1, exact) and W ⪰ I; at w = 5
    its true step objective is within 10% of the Cholesky NLP's or lower."""
    from bipedctl.bmi.nonsmooth import ReducedExpStep
    from bipedctl.bmi.steps import ExpStepSolver

    lin = MatrixPlant.random(17, 78, rho=1.15, seed=seed)(np.zeros(78))
    solver = ReducedExpStep(w=5.0)
    step = solver.solve(lin)
    assert step.solver_success, step.solver_status
    assert solver.last_decrement / 2 <= 1e-10 * max(1.0, abs(step.objective))
    r = np.sqrt(1 - step.mu)
    A = lin.A_hat(step.dxi)
    assert r > step.rho_hat == pytest.approx(spectral_radius(A))
    residual = (1 - step.mu) * step.W - A @ step.W @ A.T - r**2 * np.eye(17)
    assert np.abs(residual).max() < 1e-9 * np.abs(step.W).max()
    assert np.linalg.eigvalsh(step.W - np.eye(17)).min() > -1e-9
    chol = ExpStepSolver(17, 78, w=5.0).solve(lin)
    assert chol.solver_success
    assert step.objective <= chol.objective + 0.1 * abs(chol.objective)


def test_design_with_reduced_exp_steps_reaches_the_target():
    from bipedctl.bmi import design_exp
    from bipedctl.bmi.nonsmooth import ReducedExpStep

    for seed in range(3):
        p = MatrixPlant.random(17, 78, rho=1.7, seed=seed)
        res = design_exp(p, np.zeros(78), w=5.0, max_iter=30, target_rho=0.65, solver=ReducedExpStep(w=5.0))
        assert res.ok and res.final.spectral_radius < 0.65, (seed, res.reason)
        assert all(r.solver_status.startswith("BFGS") for r in res.iterations)


def test_bfgs_update_is_the_product_form_and_meets_the_secant_equation():
    """The rank-two expansion equals (I − ρsyᵀ) H (I − ρysᵀ) + ρssᵀ to rounding, stays
    symmetric, and maps y to s (H⁺y = s)."""
    from bipedctl.bmi.direct import bfgs_update

    rng = np.random.default_rng(3)
    R = rng.normal(size=(30, 30))
    H = R @ R.T + np.eye(30)
    s, y = rng.normal(size=30), rng.normal(size=30)
    y += 2 * s  # sᵀy > 0, as the line search guarantees
    rho = 1 / (s @ y)
    V = np.eye(30) - rho * np.outer(s, y)
    product = V @ H @ V.T + rho * np.outer(s, s)
    new = bfgs_update(H, s, y)
    assert np.abs(new - product).max() < 1e-12 * np.abs(product).max()
    assert np.abs(new - new.T).max() < 1e-12 * np.abs(new).max()
    assert np.allclose(new @ y, s, rtol=1e-12, atol=1e-12)
