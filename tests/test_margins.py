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
        x = ph._step(x, ph.phase.h, ph.z[k], U[k], np.zeros((4, U.shape[2])))
    a = _np(ph._fcl(x, ph.z[j][0], U[j][0], np.zeros(U.shape[2]))).ravel()[n:]
    m_mu, _, fn, _ = margin_gradients(np.array(_force_jacobians(plant, stance)(x, a)[0]).ravel(), FRICTION)
    return np.array([m_mu, fn])


@pytest.mark.parametrize("stance", ["R", "L"])
def test_margin_sensitivities_match_central_differences(planar_plant, study, stance, rng):
    xi = study.layout.xi0 + 0.05 * rng.normal(size=study.layout.xi0.size)
    ph, n = planar_plant.phases[stance], planar_plant.model.n
    grf = _force_jacobians(planar_plant, stance)
    x0 = ph.phase.nodes[:, 0]
    steps = dict((k, (Phi, J)) for k, Phi, J, _ in ph.transitions(xi, 1))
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


def test_margin_output_rows_match_the_nonlinear_stride(planar_plant, study, rng):
    """The rows of the "contact_margins" H2 output against central differences of the
    nonlinear stride: section state → impact → left stance to node j (first rows), and on
    through the left stance, the L→R impact and the right stance to node j (last rows); read
    at the node's phase θ, as the rows are (first order in the offset along the section)."""
    from bipedctl.poincare.margins import margin_output

    xi, n, every = study.layout.xi0, planar_plant.model.n, 8
    C = margin_output(planar_plant, xi, FRICTION, every)
    nodes = {s: list(range(0, planar_plant.phases[s].phase.steps, every)) for s in ("L", "R")}
    assert C.shape == (2 * (len(nodes["L"]) + len(nodes["R"])), 2 * n)

    def relative(x, stance, j):
        if stance == "L":
            start = planar_plant.impact("R", x)[0]
        else:
            xl, _ = planar_plant.phases["L"].flow(planar_plant.impact("R", x)[0], xi)
            start = planar_plant.impact("L", xl)[0]
        return _at_phase(planar_plant, stance, xi, start, j)

    U = planar_plant.chart
    for stance, offset in (("L", 0), ("R", 2 * len(nodes["L"]))):
        i = int(rng.integers(1, len(nodes[stance]) - 1))
        j = nodes[stance][i]
        dx = U @ rng.normal(size=U.shape[1])
        eps = 1e-6
        m0 = relative(planar_plant.x_star, stance, j)
        fd = (relative(planar_plant.x_star + eps * dx, stance, j)
              - relative(planar_plant.x_star - eps * dx, stance, j)) / (2 * eps) / m0
        np.testing.assert_allclose(C[offset + 2 * i: offset + 2 * i + 2] @ dx, fd, rtol=1e-2,
                                   atol=1e-6 * np.abs(fd).max())


def _at_phase(plant, stance, xi, start, j):
    """(friction margin, normal force) where the nonlinear steps from ``start`` cross node j's
    phase θ_j (linear interpolation between the steps around it, exact to first order)."""
    ph, n = plant.phases[stance], plant.model.n
    c = np.asarray(ph.phase.law.c, dtype=float)
    th_j = c @ ph.phase.nodes[:n, j]
    U = ph.feedback(xi)
    xs, x = [np.array(start, dtype=float)], np.array(start, dtype=float)
    for k in range(j + 2):
        x = ph._step(x, ph.phase.h, ph.z[k], U[k], np.zeros((4, U.shape[2])))
        xs.append(x)
    th = np.array([c @ v[:n] for v in xs])
    k = int(np.clip(np.searchsorted(th, th_j) - 1, 0, len(xs) - 2))
    a = (th_j - th[k]) / (th[k + 1] - th[k])
    vals = []
    for kk in (k, k + 1):  # the margins on the steps' own law at node kk
        acc = _np(ph._fcl(xs[kk], ph.z[kk][0], U[kk][0], np.zeros(U.shape[2]))).ravel()[n:]
        m_mu, _, fn, _ = margin_gradients(np.array(_force_jacobians(plant, stance)(xs[kk], acc)[0]).ravel(), FRICTION)
        vals.append(np.array([m_mu, fn]))
    return (1 - a) * vals[0] + a * vals[1]


# -- the disturbance the walk tolerates (first order) ------------------------------------------


def _worst_row(plant, xi, tol, every=2):
    from bipedctl.poincare.margins import _stride_rows

    return next((c, D) for stance, name, t, c, D in _stride_rows(plant, xi, FRICTION, every)
                if (stance, name, t) == (tol.stance, tol.margin, tol.time))


@pytest.fixture(scope="module", params=["velocities", "impact_states", "ground_height"])
def channel_plant(request, planar_plant, study, orbit):
    """The planar plant with each kind of d[k] (the same A: only B and the direct rows differ)."""
    from bipedctl.poincare import PoincarePlant

    if request.param == "velocities":
        return planar_plant
    return PoincarePlant(study.model, orbit, study.layout, disturbances=request.param)


def test_disturbance_tolerance_is_the_stationary_spread_of_the_worst_margin(channel_plant, planar_design, rng):
    """σ* = 1 / std(δm/m) per unit σ: against the sample spread of the linear stride recursion
    s⁺ = A s + B d, δm/m = c (U D s) + D d, over white d (D d uses the stride's own d, which
    the state it starts from has not seen yet), for every kind of d[k]."""
    from bipedctl.poincare.margins import disturbance_tolerance

    planar_plant = channel_plant
    xi = planar_design(0.4, 15).xi
    tol = disturbance_tolerance(planar_plant, xi, FRICTION)
    assert tol is not None and tol.sigma > 0 and tol.disturbances == planar_plant.disturbances
    lin = planar_plant(xi)
    U, d, _ = planar_plant.balanced_chart()
    c, D = _worst_row(planar_plant, xi, tol)
    assert D.size == lin.B.shape[1]
    c_s = c @ (U * d[None, :])
    s, used = np.zeros(lin.A.shape[0]), []
    for k in range(40_000):
        dk = rng.normal(size=lin.B.shape[1])
        if k >= 200:
            used.append(c_s @ s + D @ dk)
        s = lin.A @ s + lin.B @ dk
    assert np.std(used) == pytest.approx(1 / tol.sigma, rel=0.03)
    assert tol.direct == pytest.approx(np.linalg.norm(D), rel=1e-12)


def test_direct_rows_compose_with_the_impact_into_the_state_rows(channel_plant, planar_design):
    """Both impacts' states: d_L enters where Δ_RL(x) does, so a row's d_L part times the
    impact's Jacobian is its row in x, and a left-stance row has no d_R part. Touchdown
    heights: δ_start moves x along the touchdown shift, so its column is the x row times it;
    the left stance does not see δ_mid (its end only)."""
    from bipedctl.poincare.margins import _stride_rows

    plant, xi = channel_plant, planar_design(0.4, 15).xi
    nx = 2 * plant.model.n
    _, J_RL = plant.impact("R", plant.x_star)
    rows = list(_stride_rows(plant, xi, FRICTION, 8))
    for stance, _, _, c, D in rows:
        if plant.disturbances == "impact_states":
            np.testing.assert_allclose(D[:nx] @ J_RL, c, rtol=1e-9, atol=1e-9 * np.abs(c).max())
            if stance == "L":
                assert not np.any(D[nx:])
        elif plant.disturbances == "ground_height":
            np.testing.assert_allclose(D[0], c @ plant.phases["R"].touchdown_shift, rtol=1e-9,
                                       atol=1e-9 * np.abs(c).max())
            if stance == "L":
                assert D[1] == 0
        else:
            assert stance == "R" or not np.any(D)
    assert any(np.any(D) for stance, *_, D in rows if stance == "R")


def test_the_direct_part_matches_the_nonlinear_step(planar_plant, planar_design, rng):
    """The right stance's direct row D (δm/m per post-impact velocity error, at a node's
    phase) against central differences of the nonlinear production steps from the orbit's
    right-stance start with d added to its velocities."""
    from bipedctl.poincare.margins import _stride_rows

    xi, every = planar_design(0.4, 15).xi, 8
    rows = [(t, name, D) for stance, name, t, _, D in _stride_rows(planar_plant, xi, FRICTION, every)
            if stance == "R"]
    h = planar_plant.phases["R"].phase.h
    start = planar_plant.phases["R"].phase.nodes[:, 0]
    i = int(rng.integers(1, len(rows) // 2 - 1))
    j = int(round(rows[2 * i][0] / h))
    dv = rng.normal(size=len(planar_plant.channels))
    eps = 1e-6

    def at(sign):
        x = start.copy()
        x[planar_plant.channels] += sign * eps * dv
        return _at_phase(planar_plant, "R", xi, x, j)

    m0 = at(0.0)
    fd = (at(1.0) - at(-1.0)) / (2 * eps) / m0
    got = np.array([rows[2 * i][2] @ dv, rows[2 * i + 1][2] @ dv])
    np.testing.assert_allclose(got, fd, rtol=1e-2, atol=1e-6 * np.abs(fd).max())


def test_no_tolerance_without_a_stationary_walk(planar_plant, study):
    """At ξ⁰ (ρ > 1) there is no stationary covariance, so no figure."""
    from bipedctl.bmi import spectral_radius
    from bipedctl.poincare.margins import disturbance_tolerance

    assert spectral_radius(planar_plant(study.layout.xi0).A) > 1
    assert disturbance_tolerance(planar_plant, study.layout.xi0, FRICTION) is None


@pytest.mark.parametrize("stance", ["R", "L"])
def test_start_phase_sensitivity_matches_central_differences(planar_plant, study, stance, rng):
    """∂F_n/∂θ at the phase's start against central differences of the production law's force
    along δq = c δθ/‖c‖², at a random ξ; the figures it is made of agree with each other."""
    from bipedctl.poincare.margins import start_phase_sensitivity

    xi = study.layout.xi0 + 0.05 * rng.normal(size=study.layout.xi0.size)
    (row,) = [r for r in start_phase_sensitivity(planar_plant, xi) if r.stance == stance]
    ph, n = planar_plant.phases[stance], planar_plant.model.n
    c = np.asarray(ph.phase.law.c, dtype=float)
    x0 = ph.phase.nodes[:, 0]
    d = np.concatenate([c / (c @ c), np.zeros(n)])
    eps = 1e-6
    fd = (_stepped_margins(planar_plant, stance, xi, x0 + eps * d, 0)[1]
          - _stepped_margins(planar_plant, stance, xi, x0 - eps * d, 0)[1]) / (2 * eps)
    np.testing.assert_allclose(row.phase_gradient, fd, rtol=1e-6)
    np.testing.assert_allclose(row.normal_force, _stepped_margins(planar_plant, stance, xi, x0, 0)[1], rtol=1e-12)
    np.testing.assert_allclose(row.phase_gradient, row.position_gradient * row.phase_alignment / np.linalg.norm(c),
                               rtol=1e-12)
    assert row.unloading_phase_error == pytest.approx(row.normal_force / abs(row.phase_gradient))
