"""The persistent part of d[k] (Linearization.h2_system, StudySpec.persistent_disturbance):
its H2 norm against the frequency-domain integral of the shaped spectrum, its gradient
against central differences, its limits, and its config errors."""

from dataclasses import replace

import numpy as np
import pytest
from specs import assert_bad_study

from bipedctl.bmi.direct import h2_squared_gradient
from bipedctl.bmi.linear import h2_norm
from bipedctl.bmi.plants import MatrixPlant


def _model(seed: int, beta: float, a: float, n: int = 6, p: int = 5, nd: int = 3):
    plant = MatrixPlant.random(n, p, rho=0.8, seed=seed, nd=nd, quadratic=0.05)
    return plant, lambda xi: replace(plant(xi), persistent_weight=beta, persistent_correlation=a)


def _spectral_h2_squared(lin, beta: float, a: float, grid: int = 20000) -> float:
    """(1/2π)∫ tr(T S Tᴴ) dω, T(z) = C(zI − A)⁻¹B and the disturbance spectrum S(ω) = I +
    β²(1 − a²)/|1 − a e^{−iω}|² vvᵀ: independent of the state augmentation."""
    n, m = lin.B.shape
    v = np.full(m, 1 / np.sqrt(m))
    omegas = (np.arange(grid) + 0.5) * 2 * np.pi / grid
    total = 0.0
    for w in omegas:
        z = np.exp(1j * w)
        T = lin.C @ np.linalg.solve(z * np.eye(n) - lin.A, lin.B)
        slow = beta**2 * (1 - a**2) / abs(1 - a / z) ** 2
        total += np.sum(np.abs(T) ** 2) + slow * np.linalg.norm(T @ v) ** 2
    return total / grid


@pytest.mark.parametrize("seed,beta,a", [(0, 1.0, 0.9), (1, 3.0, 0.5), (2, 0.5, 0.0)])
def test_h2_of_the_shaped_model_is_the_spectral_integral(seed, beta, a):
    _, shaped = _model(seed, beta, a)
    lin = shaped(np.zeros(5))
    assert lin.h2_norm() ** 2 == pytest.approx(_spectral_h2_squared(lin, beta, a), rel=1e-6)
    # the white part alone is the plain H2 norm; the shaped one adds to it
    assert h2_norm(lin.A, lin.B, lin.C) < lin.h2_norm()


def test_without_weight_the_model_is_white():
    plant, shaped = _model(3, 0.0, 0.9)
    lin = shaped(np.zeros(5))
    assert lin.h2_system() is lin
    assert lin.h2_norm() == h2_norm(lin.A, lin.B, lin.C)


@pytest.mark.parametrize("seed", range(3))
def test_shaped_h2_gradient_matches_central_differences(seed):
    """Both the white and the persistent terms carry ∂B/∂ξ: dropping either one fails."""
    _, shaped = _model(seed, 2.0, 0.95)
    xi = 0.1 * np.random.default_rng(seed).normal(size=5)
    j, g = h2_squared_gradient(shaped(xi))
    assert j == pytest.approx(shaped(xi).h2_norm() ** 2, rel=1e-10)
    h = 1e-6
    fd = np.array([(shaped(xi + h * e).h2_norm() ** 2 - shaped(xi - h * e).h2_norm() ** 2) / (2 * h)
                   for e in np.eye(5)])
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-8 * j)
    no_dB = replace(shaped(xi), dB=0 * shaped(xi).dB)
    assert np.abs(h2_squared_gradient(no_dB)[1] - fd).max() > 1e-3 * np.abs(fd).max()


def test_the_persistent_part_weighs_the_dc_gain():
    """As a → 1 the persistent part's H2² tends to β² ‖C(I − A)⁻¹Bv‖² (a constant d = β v)."""
    _, shaped = _model(4, 1.0, 0.9999)
    lin = shaped(np.zeros(5))
    v = np.full(3, 1 / np.sqrt(3))
    dc = np.linalg.norm(lin.C @ np.linalg.solve(np.eye(6) - lin.A, lin.B @ v)) ** 2
    slow = lin.h2_norm() ** 2 - h2_norm(lin.A, lin.B, lin.C) ** 2
    assert slow == pytest.approx(dc, rel=2e-3)


@pytest.mark.parametrize("bad,where", [
    ({"persistent_disturbance": {"weight": -1.0}}, "weight"),
    ({"persistent_disturbance": {"weight": 1.0, "correlation": 1.0}}, "correlation"),
    ({"persistent_disturbance": {"weight": 1.0, "slope": 2}}, "slope"),
    ({"persistent_disturbance": {"weight": 1.0}, "h2": {"method": "bmi", "step": "cholesky"}}, "Cholesky"),
])
def test_bad_persistent_disturbance_is_a_config_error(tmp_path, bad, where):
    assert_bad_study(tmp_path, bad, where)


def test_reduced_h2_step_on_the_shaped_model():
    """The reduced H2 step minimizes the shaped H2² (its µ is the shaped model's Lyapunov
    H2², its P the shaped system's Gramian) and ends at its minimum."""
    from bipedctl.bmi.nonsmooth import ReducedH2Step

    _, shaped = _model(5, 2.0, 0.95, n=8, p=12)
    lin = shaped(np.zeros(12))
    step = ReducedH2Step(w=0.1).solve(lin)
    after = replace(lin, A=lin.A_hat(step.dxi), B=lin.B_hat(step.dxi))
    assert step.solver_success, step.solver_status
    assert step.mu == pytest.approx(after.h2_norm() ** 2, rel=1e-9)
    assert step.W.shape == (9, 9) and step.mu < lin.h2_norm() ** 2
