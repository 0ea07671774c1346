"""Theorems 2 and 3 as a diagnostic: the Jury-array function F, its gradients, and the
contracted Hessians of vec A(ξ), vec B(ξ), on matrix families with known answers."""

import numpy as np
import pytest

from bipedctl.bmi import ExpStepSolver
from bipedctl.bmi.certify import (
    certify_exp,
    characteristic_polynomial,
    contracted_hessians,
    h2_function,
    jury_function,
)
from bipedctl.bmi.plants import MatrixPlant


def _random_matrix(rng, n, rho):
    A = rng.normal(size=(n, n))
    return A * rho / np.max(np.abs(np.linalg.eigvals(A)))


def _fd(f, a, eps=1e-6):
    return np.column_stack([(f(a + eps * e) - f(a - eps * e)) / (2 * eps) for e in np.eye(len(a))])


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 17])
def test_jury_function_is_negative_exactly_when_stable(n, rng):
    for rho in (0.3, 0.9, 0.99, 1.01, 1.2, 3.0):
        for gamma in (1.0, 0.8):
            A = _random_matrix(rng, n, rho * gamma)
            F, _ = jury_function(A, gamma)
            assert len(F) == n + 1
            assert bool(np.all(F < 0)) == (rho < 1), (n, rho, gamma, F)


def test_characteristic_polynomial_and_jury_gradients(rng):
    A = _random_matrix(rng, 5, 0.9)
    c, dc = characteristic_polynomial(A)
    np.testing.assert_allclose(c[::-1], np.poly(A), atol=1e-12)
    np.testing.assert_allclose(dc, _fd(lambda a: characteristic_polynomial(a.reshape(5, 5))[0], A.ravel()),
                               atol=1e-7)
    for gamma in (1.0, 0.95):
        _, dF = jury_function(A, gamma)
        fd = _fd(lambda a, g=gamma: jury_function(a.reshape(5, 5), g)[0], A.ravel())
        np.testing.assert_allclose(dF, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_h2_function_value_and_gradients(rng):
    n = 4
    A, B, C = _random_matrix(rng, n, 0.8), rng.normal(size=(n, 2)), rng.normal(size=(3, n))
    from scipy.linalg import solve_discrete_lyapunov

    Wc = solve_discrete_lyapunov(A, B @ B.T)
    Ft, dA, dB = h2_function(A, B, C, 0.5)
    assert Ft == pytest.approx(np.trace(C @ Wc @ C.T) - 0.5, rel=1e-10)
    np.testing.assert_allclose(dA.ravel(), _fd(lambda a: np.array([h2_function(a.reshape(n, n), B, C, 0.5)[0]]),
                                               A.ravel())[0], rtol=1e-5)
    np.testing.assert_allclose(dB.ravel(), _fd(lambda b: np.array([h2_function(A, b.reshape(n, 2), C, 0.5)[0]]),
                                               B.ravel())[0], rtol=1e-5)


def test_contracted_hessians_of_a_quadratic_family(rng):
    """A(ξ) = A0 + Σ ξ_k A_k + Σ ξ_k² Q_k: ∂²a_β/∂ξ_k∂ξ_l = 2 δ_kl Q_k[β]."""
    plant = MatrixPlant.random(4, 6, rho=1.3, quadratic=0.05, seed=3)
    nu = rng.normal(size=(3, 4, 4))
    xi = 0.3 * rng.normal(size=6)
    H = contracted_hessians(plant, xi, nu)
    expected = np.array([np.diag(2 * np.einsum("ab,kab->k", v, plant.qA)) for v in nu])
    np.testing.assert_allclose(H, expected, atol=1e-7 * np.abs(expected).max())


def test_theorem2_holds_for_an_affine_family_and_its_conclusion_is_observed():
    """Affine A(ξ): every Hessian vanishes, so (42) holds; the first-order model is exact, so
    the next iterate reaches ρ ≤ γ* as the theorem concludes."""
    plant = MatrixPlant.random(6, 10, rho=1.2, seed=1)
    xi = np.zeros(10)
    lin = plant(xi)
    step = ExpStepSolver(lin.n, lin.p, w=1.0).solve(lin)
    cert = certify_exp(plant, xi, step.dxi, step.mu)
    assert cert.holds and max(cert.max_eigenvalues) <= cert.tolerance
    trial = xi + step.dxi
    assert np.max(np.abs(np.linalg.eigvals(plant(trial).A))) <= cert.gamma * (1 + 1e-6)


def test_theorem2_fails_for_scalar_curvature():
    """n = 1: F = (a/γ − 1, −(1 + a/γ)), so (42) asks a''(ξ) ≤ 0 and a''(ξ) ≥ 0 at once:
    it holds only for affine a(ξ)."""
    for q, holds in ((0.0, True), (0.2, False), (-0.2, False)):
        plant = MatrixPlant(np.array([[1.5]]), np.array([[[0.8]]]), np.ones((1, 1)), np.zeros((1, 1, 1)),
                            np.ones((1, 1)), np.arange(1), qA=np.array([[[q]]]))
        lin = plant(np.zeros(1))
        step = ExpStepSolver(1, 1, w=1.0).solve(lin)
        assert certify_exp(plant, np.zeros(1), step.dxi, step.mu).holds is holds


def test_design_cli_certify_reports_each_iterate(cache, tmp_path):
    import json

    from test_pipeline_planar import STUDY
    from typer.testing import CliRunner

    from bipedctl.cli.main import app

    out = tmp_path / "exp"
    res = CliRunner().invoke(app, ["design", "exp", str(STUDY), "--out", str(out), "--max-iter", "1",
                                   "--certify"])
    # one iteration does not stabilize the planar study (ρ 15.7 → 5.8): "not converged", exit 1
    assert res.exit_code == 1, res.output
    assert "Theorem 2" in res.output
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "not_converged" and (out / "controller.yaml").is_file()
    cert = rep["iterations"][0]["certificate"]
    assert cert["theorem"] == "2" and len(cert["max_eigenvalues"]) == 10  # n + 1, n = 2·5 − 1
    assert isinstance(cert["holds"], bool) and 0 < cert["gamma"] < 1
