"""Physics of the symbolic model: inertia, energy, ground force, impacts, and an
independent cross-check of M_e, C_e q̇_e + G_e against Pinocchio."""

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from bipedctl.model.robot import STANCES, lagrangian_inverse_dynamics

AXES = {"x": 0, "y": 1, "z": 2}


def random_state(model, rng, scale=0.5):
    return rng.uniform(-scale, scale, model.n), rng.uniform(-1.0, 1.0, model.n)


def pinocchio_model(spec):
    """The same tree built joint by joint in Pinocchio (massless intermediate bodies)."""
    pm = pin.Model()
    zero = pin.Inertia.Zero()
    chain = [("P", np.eye(3)[AXES[a]]) for a in spec.base.translation]
    chain += [("R", np.array(r.axis)) for r in spec.base.rotation]
    frame_of = {}

    def add_chain(parent, placement, chain, link):
        for i, (kind, axis) in enumerate(chain):
            jm = pin.JointModelPrismaticUnaligned(axis) if kind == "P" else pin.JointModelRevoluteUnaligned(axis)
            parent = pm.addJoint(parent, jm, placement if i == 0 else pin.SE3.Identity(), f"{link}_{i}")
            last = i == len(chain) - 1
            inertia = pin.Inertia(link.mass, np.array(link.com), np.array(link.inertia)) if last else zero
            pm.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        return parent

    for lk in spec.ordered_links():
        if lk.parent is None:
            frame_of[lk.name] = add_chain(0, pin.SE3.Identity(), chain, lk)
        else:
            placement = pin.SE3(np.eye(3), np.array(lk.origin))
            frame_of[lk.name] = add_chain(frame_of[lk.parent], placement,
                                          [("R", np.array(j.axis)) for j in lk.joints], lk)
    pm.gravity = pin.Motion(np.array([0, 0, -spec.gravity]), np.zeros(3))
    return pm


def test_extended_dynamics_match_pinocchio(model, rng):
    pm = pinocchio_model(model.spec)
    data = pm.createData()
    assert pm.nq == model.n_ext
    for _ in range(5):
        qe, qde = rng.uniform(-1, 1, model.n_ext), rng.uniform(-2, 2, model.n_ext)
        M_pin = pin.crba(pm, data, qe)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        M = np.array(model.floating.mass_matrix(qe))
        np.testing.assert_allclose(M, M_pin, atol=1e-10, rtol=1e-10)
        h_pin = pin.rnea(pm, data, qe, qde, np.zeros(model.n_ext))
        np.testing.assert_allclose(np.array(model.floating.bias(qe, qde)).ravel(), h_pin,
                                   atol=1e-9, rtol=1e-10)
        pin.centerOfMass(pm, data, qe)
        np.testing.assert_allclose(np.array(model.floating.com(qe)).ravel(), data.com[0], atol=1e-12)


@pytest.mark.parametrize("stance", STANCES)
def test_virtual_work_dynamics_equal_lagrangian(model, rng, stance):
    """The virtual-work ID equals d/dt ∂T/∂q̇ − ∂T/∂q + ∂V/∂q of the model's own energies."""
    import casadi as cs

    n = model.n
    q, qd, qdd = cs.SX.sym("q", n), cs.SX.sym("qd", n), cs.SX.sym("qdd", n)
    T, V = model.pinned(stance).energy(q, qd)
    lagrange = cs.Function("lagrange", [q, qd, qdd], [lagrangian_inverse_dynamics(T, V, q, qd, qdd)])
    for _ in range(5):
        args = rng.uniform(-1, 1, n), rng.uniform(-2, 2, n), rng.normal(size=n)
        expected = np.array(lagrange(*args)).ravel()
        got = np.array(model.pinned(stance).inverse_dynamics(*args)).ravel()
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_total_mass_and_layout(model3d):
    assert model3d.n == 9 and model3d.n_ext == 12 and len(model3d.actuators) == 6
    assert abs(model3d.total_mass - 75.0) < 1e-9


@pytest.mark.parametrize("stance", STANCES)
def test_mass_matrix_spd_and_consistent(model, rng, stance):
    for _ in range(10):
        q, qd = random_state(model, rng)
        M = np.array(model.pinned(stance).mass_matrix(q))
        np.testing.assert_allclose(M, M.T, atol=1e-12)
        assert np.linalg.eigvalsh(M)[0] > 0
        # pinned M is the extended one seen through the constraint Jacobian J_s
        qe, _ = model.pinned(stance).base(q, qd)
        Js = np.column_stack([np.array(model.pinned(stance).base(q, e)[1]).ravel()
                              for e in np.eye(model.n)])
        Me = np.array(model.floating.mass_matrix(qe))
        np.testing.assert_allclose(M, Js.T @ Me @ Js, atol=1e-10)


@pytest.mark.parametrize("stance", STANCES)
def test_pinned_foot_stays_at_origin(model, rng, stance):
    q, qd = random_state(model, rng)
    p_r, p_l, v_r, v_l = (np.array(a).ravel() for a in model.pinned(stance).feet(q, qd))
    p, v = (p_r, v_r) if stance == "R" else (p_l, v_l)
    rows = [AXES[a] for a in model.spec.base.translation]
    np.testing.assert_allclose(p[rows], 0, atol=1e-14)
    np.testing.assert_allclose(v, 0, atol=1e-12)


@pytest.mark.parametrize("stance", STANCES)
def test_energy_conserved_unactuated(model, stance):
    """Unactuated pinned model over one second: relative energy drift < 1e-8."""
    n = model.n
    fd = model.pinned(stance).forward_dynamics
    u0 = np.zeros(len(model.actuators))

    def rhs(_t, x):
        return np.concatenate([x[n:], np.array(fd(x[:n], x[n:], u0)).ravel()])

    rng = np.random.default_rng(1)
    x0 = np.concatenate([rng.uniform(-0.2, 0.2, n), rng.uniform(-0.5, 0.5, n)])

    def energy(x):
        T, V = model.pinned(stance).energy(x[:n], x[n:])
        return float(T) + float(V)

    sol = solve_ivp(rhs, (0, 1.0), x0, method="DOP853", rtol=1e-13, atol=1e-13)
    assert sol.success
    E = np.array([energy(x) for x in sol.y.T])
    scale = abs(E[0]) + float(model.pinned(stance).energy(x0[:n], x0[n:])[0])
    assert np.max(np.abs(E - E[0])) / scale < 1e-8
    assert np.ptp(sol.y[0]) > 1e-3  # it actually moved


@pytest.mark.parametrize("stance", STANCES)
def test_ground_force_balances_inverse_dynamics(model, rng, stance):
    """F = m (a_com + g) equals the translational rows of the extended equations."""
    q, qd = random_state(model, rng)
    qdd = rng.normal(size=model.n)
    F = np.array(model.pinned(stance).grf(q, qd, qdd)).ravel()
    qe, qde = (np.array(a).ravel() for a in model.pinned(stance).base(q, qd))
    eps = 1e-6  # q̈_e by differentiating q̇_e(q, q̇) along (q̇, q̈)
    qde_p = np.array(model.pinned(stance).base(q + eps * qd, qd + eps * qdd)[1]).ravel()
    qde_m = np.array(model.pinned(stance).base(q - eps * qd, qd - eps * qdd)[1]).ravel()
    qdde = (qde_p - qde_m) / (2 * eps)
    lhs = np.array(model.floating.mass_matrix(qe)) @ qdde + np.array(model.floating.bias(qe, qde)).ravel()
    rows = [AXES[a] for a in model.spec.base.translation]
    np.testing.assert_allclose(F[rows], lhs[: model.n_translation], rtol=1e-6, atol=1e-5)


@pytest.mark.parametrize("stance", STANCES)
def test_impact_map_properties(model, rng, stance):
    new = "L" if stance == "R" else "R"
    q, qd = random_state(model, rng)
    qd_plus, impulse, _ = (np.array(a).ravel() for a in model.pinned(stance).impact(q, qd))
    # the impulse balance of the floating base, every row: M_e (q̇_e⁺ − q̇_e⁻) = J_newᵀ Λ, with
    # q̇_e⁺ the floating velocity that keeps the new stance foot at rest
    qe, qde_minus = (np.array(a).ravel() for a in model.pinned(stance).base(q, qd))
    _, qde_plus = (np.array(a).ravel() for a in model.pinned(new).base(q, qd_plus))
    J_new = np.array(model.floating.foot_jacobian(qe, new))
    rows = [AXES[a] for a in model.spec.base.translation]
    balance = np.array(model.floating.mass_matrix(qe)) @ (qde_plus - qde_minus) - J_new[rows].T @ impulse[rows]
    np.testing.assert_allclose(balance, 0, atol=1e-9)
    np.testing.assert_allclose(J_new @ qde_plus, 0, atol=1e-10)  # the new foot at rest
    # linear momentum jump equals the impulse on the new stance foot
    m = model.total_mass
    _, v_minus = model.pinned(stance).com(q, qd)
    _, v_plus = model.pinned(new).com(q, qd_plus)
    rows = [AXES[a] for a in model.spec.base.translation]
    jump = m * (np.array(v_plus) - np.array(v_minus)).ravel()
    np.testing.assert_allclose(jump[rows], impulse[rows], atol=1e-9)
    # the joint velocities change but the configuration does not: energy is lost
    T_minus = float(model.pinned(stance).energy(q, qd)[0])
    T_plus = float(model.pinned(new).energy(q, qd_plus)[0])
    assert T_plus <= T_minus + 1e-9


@pytest.mark.parametrize("stance", STANCES)
def test_impact_then_holding_the_trailing_foot_is_the_touchdown_of_both_feet(model, rng, stance):
    """The impact ending ``stance``, then the impulse that stops the trailing foot with the new
    one pinned, equals the simultaneous inelastic impact of both feet (solved here from the
    floating base's KKT system): both feet at rest, the impulse balance with both impulses,
    and more energy lost than by the single impact."""
    new = "L" if stance == "R" else "R"
    q, qd = random_state(model, rng)
    single = np.array(model.pinned(stance).impact(q, qd)[0]).ravel()
    qd_plus, imp_old = (np.array(a).ravel() for a in model.pinned(new).hold_other(q, single))
    qe, qde_minus = (np.array(a).ravel() for a in model.pinned(stance).base(q, qd))
    _, qde_plus = (np.array(a).ravel() for a in model.pinned(new).base(q, qd_plus))
    rows = [AXES[a] for a in model.spec.base.translation]
    J = np.vstack([np.array(model.floating.foot_jacobian(qe, s))[rows] for s in (new, stance)])
    Me, ne, nc = np.array(model.floating.mass_matrix(qe)), len(qe), J.shape[0]
    kkt = np.block([[Me, -J.T], [J, np.zeros((nc, nc))]])
    both = np.linalg.solve(kkt, np.concatenate([Me @ qde_minus, np.zeros(nc)]))
    np.testing.assert_allclose(qde_plus, both[:ne], atol=1e-9)
    np.testing.assert_allclose(J @ qde_plus, 0, atol=1e-10)  # both feet at rest
    np.testing.assert_allclose(imp_old[rows], both[ne + nc // 2:], atol=1e-8)  # the trailing foot's impulse
    T_minus, T_single, T_both = (float(model.pinned(s).energy(q, v)[0])
                                 for s, v in ((stance, qd), (new, single), (new, qd_plus)))
    assert T_both <= T_single + 1e-9 <= T_minus + 2e-9


@pytest.mark.parametrize("stance", STANCES)
def test_double_support_holds_the_other_foot(model, rng, stance):
    """Double support: the other foot's acceleration is zero, and the floating base's
    equations of motion hold with the stance foot's reaction grf − F and the other's F."""
    other = "L" if stance == "R" else "R"
    q, qd = random_state(model, rng)
    qd = np.array(model.pinned(stance).hold_other(q, qd)[0]).ravel()  # the other foot at rest
    u = 20 * rng.normal(size=len(model.actuators))
    P = model.pinned(stance)
    qdd, F_other = (np.array(a).ravel() for a in P.double_support(q, qd, u))
    eps = 1e-6
    rows = [AXES[a] for a in model.spec.base.translation]
    v_p, v_m = (np.array(P.swing_foot(q + s * eps * qd, qd + s * eps * qdd)[1]).ravel() for s in (1, -1))
    np.testing.assert_allclose(((v_p - v_m) / (2 * eps))[rows], 0, atol=1e-6)
    qe, qde = (np.array(a).ravel() for a in P.base(q, qd))
    qde_p, qde_m = (np.array(P.base(q + s * eps * qd, qd + s * eps * qdd)[1]).ravel() for s in (1, -1))
    qdde = (qde_p - qde_m) / (2 * eps)
    F_stance = np.array(P.grf(q, qd, qdd)).ravel() - F_other
    J_s, J_o = (np.array(model.floating.foot_jacobian(qe, s))[rows] for s in (stance, other))
    nt = model.n_translation
    S = np.vstack([np.zeros((nt, len(u))), model.input_matrix])
    residual = (np.array(model.floating.mass_matrix(qe)) @ qdde + np.array(model.floating.bias(qe, qde)).ravel()
                - S @ u - J_s.T @ F_stance[rows] - J_o.T @ F_other[rows])
    np.testing.assert_allclose(residual, 0, atol=1e-4 * max(1.0, np.abs(S @ u).max()))
