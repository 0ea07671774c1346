"""Within-step contact margins: their first-order sensitivity to post-impact velocity errors
against central differences of the production map's own RK4 steps."""

import numpy as np
import pytest

from bipedctl.poincare.margins import _force_jacobians, margin_gradients, within_step_margins
from bipedctl.poincare.stride import _np

FRICTION = 0.6


def _stepped_margins(plant, stance, xi, x0, j):
    """(friction margin, normal force) at node j of the nonlinear production steps from x0."""
    ph, n = plant.phases[stance], plant.model.n
    U = ph.feedback(xi)
    x = np.array(x0, dtype=float)
    for k in range(j):
        x = ph._step(x, ph.phase.h, ph.z[k], U[k])
    a = _np(ph._fcl(x, ph.z[j][0], U[j][0])).ravel()[n:]
    m_mu, _, fn, _ = margin_gradients(np.array(_force_jacobians(plant, stance)(x, a)[0]).ravel(), FRICTION)
    return np.array([m_mu, fn])


@pytest.mark.parametrize("stance", ["R", "L"])
def test_margin_sensitivities_match_central_differences(planar_plant, study, stance, rng):
    xi = study.layout.xi0 + 0.05 * rng.normal(size=study.layout.xi0.size)
    ph, n = planar_plant.phases[stance], planar_plant.model.n
    grf = _force_jacobians(planar_plant, stance)
    x0 = ph.phase.nodes[:, 0]
    steps = dict((k, (Phi, J)) for k, Phi, J in ph.transitions(xi, 1))
    for j in rng.choice(ph.phase.steps, size=3, replace=False):
        d = np.zeros(2 * n)
        d[n:] = rng.normal(size=n)
        Phi, J = steps[int(j)]
        x = ph.phase.nodes[:, j]
        F, Fx, Fa = (np.array(v) for v in grf(x, ph.ff(x)[n:]))
        _, g_mu, _, g_n = margin_gradients(F.ravel(), FRICTION)
        dF = (Fx + Fa @ J[n:]) @ Phi @ d
        eps = 1e-5
        fd = (_stepped_margins(planar_plant, stance, xi, x0 + eps * d, int(j))
              - _stepped_margins(planar_plant, stance, xi, x0 - eps * d, int(j))) / (2 * eps)
        np.testing.assert_allclose([g_mu @ dF, g_n @ dF], fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_same_phase_reading_ignores_a_shift_along_the_orbit(rng):
    """P = I − f cᵀ/(c·f) removes an offset along the flow (a pure time shift) and leaves
    offsets at constant θ alone."""
    from bipedctl.poincare.margins import same_phase

    f, c = rng.normal(size=6), rng.normal(size=6)
    P = same_phase(f, c)
    np.testing.assert_allclose(P @ f, 0, atol=1e-12)
    v = rng.normal(size=6)
    w = v - f * (c @ v) / (c @ f)  # c·w = 0: an offset at the orbit's θ
    np.testing.assert_allclose(P @ w, w, atol=1e-12)


def test_the_closing_errors_are_the_margins_over_their_sensitivities(planar_plant, study):
    """On the planar design the figures are positive and finite, and a post-impact state error
    (positions too) closes the cone sooner than a velocity error alone."""
    (r, left) = within_step_margins(planar_plant, study.layout.xi0, FRICTION)
    for m in (r, left):
        assert 0 < m.friction_closing_state < m.friction_closing < np.inf
        assert 0 < m.normal_closing_state < m.normal_closing < np.inf
        assert m.friction_margin > 0 and m.normal_force > 0
