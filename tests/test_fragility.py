"""Fragility of a design (bmi/fragility.py): eigenvalue-modulus gradients against central
differences, and the worst-direction evaluation against its first-order bound."""

import numpy as np
import pytest

from bipedctl.bmi.direct import modulus_gradients
from bipedctl.bmi.fragility import fragility
from bipedctl.bmi.plants import MatrixPlant


@pytest.mark.parametrize("seed", [0, 1])
def test_modulus_gradients_match_central_differences(seed):
    p = MatrixPlant.random(6, 7, rho=1.1, seed=seed, quadratic=0.05)
    xi = 0.1 * np.random.default_rng(seed).normal(size=7)
    mod, grad = modulus_gradients(p(xi).A, p(xi).dA)
    order = np.argsort(-mod)
    h = 1e-6
    fd = np.array([(np.sort(np.abs(np.linalg.eigvals(p(xi + h * e).A)))[::-1]
                    - np.sort(np.abs(np.linalg.eigvals(p(xi - h * e).A)))[::-1]) / (2 * h) for e in np.eye(7)]).T
    # compare mode by mode, sorted by modulus (a complex pair shares one modulus and one gradient)
    np.testing.assert_allclose(grad[order], fd, rtol=1e-4, atol=1e-7)


def test_worst_direction_moves_rho_as_the_first_order_bound_says():
    """On an affine family (A linear in ξ) a small step along ∇|λ_top| raises ρ by ε‖∇ρ‖ up to
    O(ε²), and the reported worst case is at least ρ."""
    p = MatrixPlant.random(5, 6, rho=0.8, seed=4)
    xi = np.zeros(6)
    xi[0] = 0.3  # ‖ξ‖ > 0, so the relative step has a size
    f = fragility(p, xi, relative_step=1e-4, modes=2)
    assert f.step == pytest.approx(1e-4 * 0.3)
    rise = f.step * f.radius_gradient_norm
    assert max(f.measured) - f.spectral_radius == pytest.approx(rise, rel=1e-2)
    assert f.worst >= f.spectral_radius and f.predicted_worst >= f.spectral_radius
    big = fragility(p, xi, relative_step=0.5, modes=5)
    assert len(big.measured) == 5 and big.worst == max(big.measured + [big.spectral_radius])
