"""Both controller families on the planar orbit: exact sensitivities, decentralization by
construction (symbolically), the centralized baseline, and the layout's validation."""

import casadi as cs
import numpy as np
import pytest

from bipedctl.config.controller import ControllerSpec
from bipedctl.config.errors import ConfigError
from bipedctl.config.loader import config_path
from bipedctl.control.layout import ControllerLayout, load_controller
from bipedctl.poincare import PoincarePlant
from bipedctl.sim.rigid import RigidSimulator


@pytest.fixture(scope="module")
def sf_layout(study):
    return ControllerLayout.build(study.model, load_controller(config_path("controllers",
                                                                           "biped2d-state-feedback")))


@pytest.fixture(scope="module")
def sf_plant(study, orbit, sf_layout):
    return PoincarePlant(study.model, orbit, sf_layout)


def test_state_feedback_layout(sf_layout):
    # human: K1 2×6; prosthesis: K1 2×4, K2 2×4 → 28 entries per phase
    assert len(sf_layout.xi0) == 56 and len(sf_layout.free) == 56
    assert "R.prosthesis.K2[1,3]" in sf_layout.names
    Kq, Kv = sf_layout.gains(sf_layout.xi0, "R")
    m = sf_layout.model
    for j, a in enumerate(m.actuators):
        assert Kq[j, m.coordinates.index(a)] == 150.0 and Kv[j, m.coordinates.index(a)] == 20.0
    assert np.count_nonzero(Kq) == np.count_nonzero(Kv) == len(m.actuators)


def test_state_feedback_orbit_invariant_and_jacobians_exact(sf_plant, orbit, study, check_jacobians):
    rng = np.random.default_rng(11)
    lay = sf_plant.layout
    xi = lay.xi0 + 5.0 * rng.normal(size=lay.xi0.shape)
    assert np.abs(sf_plant.stride(orbit.x_star, xi) - orbit.x_star).max() < 1e-7
    check_jacobians(sf_plant, orbit, xi, rng, params=5)


def test_state_feedback_linearization_matches_the_simulator(sf_plant, orbit, study):
    """The nonlinear θ-based law (16) of the simulator has the production map's eigenvalues."""
    lay = sf_plant.layout
    sim = RigidSimulator(study.model, orbit, lay, lay.xi0, rtol=1e-11)
    xs, eps = orbit.x_star, 1e-5
    U = sf_plant.chart

    def ret(x):
        return sim.run(x, steps=2).samples[-1]

    cols = [(ret(xs + eps * u) - ret(xs - eps * u)) / (2 * eps) for u in U.T]
    A_sim = U.T @ np.column_stack(cols)
    lam_sim = np.sort(np.abs(np.linalg.eigvals(A_sim)))[::-1]
    lam_map = np.sort(np.abs(np.linalg.eigvals(sf_plant(lay.xi0).A)))[::-1]
    np.testing.assert_allclose(lam_sim[:3], lam_map[:3], rtol=1e-4, atol=1e-4 * lam_map[0])


@pytest.mark.parametrize("controller", ["biped2d", "biped2d-state-feedback"])
def test_law_is_decentralized_symbolically(study, orbit, controller):
    """∂u_i/∂(q_j, q̇_j, ψ_k, ψ̇_k) ≡ 0 structurally for every coordinate j outside x_i and every
    global variable k outside ψ_i; θ and θ̇ are shared (the law's only global coupling)."""
    lay = ControllerLayout.build(study.model, load_controller(config_path("controllers", controller)))
    m = study.model
    xi = lay.xi0 + np.random.default_rng(4).normal(size=lay.xi0.shape)
    sim = RigidSimulator(m, orbit, lay, xi)
    for s, law in sim.laws.items():
        f = law.signals
        for loc in lay.subsystems:
            rows = [m.actuators.index(a) for a in loc.actuators]
            own_q = set(m.index(loc.coordinates))
            own_g = {m.global_variable_names.index(g) for g in loc.global_variables}
            for inp, own in (("q", own_q), ("v", own_q), ("psi", own_g), ("psi_dot", own_g)):
                sp = f.sparsity_jac(inp, "u")
                dense = np.array(cs.DM(sp, 1)).reshape(sp.shape)[rows]
                used = set(np.flatnonzero(dense.any(axis=0)))
                assert used <= own, (s, loc.name, inp, sorted(used - own))
            # and the law does act on the subsystem's own actuated joints
            sp = np.array(cs.DM(f.sparsity_jac("q", "u"), 1))[rows]
            assert sp.any()


def test_centralized_controller_reproduces_the_decentralized_law(study, orbit):
    """One controller subsystem holding every coordinate, actuator and global variable, with
    its blocks set to the decentralized ones (zeros elsewhere), gives the same A and ∂A/∂ξ."""
    m, lay = study.model, study.layout
    rng = np.random.default_rng(5)
    xi = lay.xi0 + 0.3 * rng.normal(size=lay.xi0.shape)
    coords = [c for s in lay.subsystems for c in s.coordinates]
    acts = [a for s in lay.subsystems for a in s.actuators]
    gvs = [g for s in lay.subsystems for g in s.global_variables]
    phases = {}
    for ph in ("R", "L"):
        Kq, _ = lay.gains(xi, ph)
        H = Kq[np.ix_([m.actuators.index(a) for a in acts],
                      m.index(coords))] / lay.spec.kp
        H_hat = Kq[np.ix_([m.actuators.index(a) for a in acts],
                          [m.n + m.global_variable_names.index(g) for g in gvs])] / lay.spec.kp
        phases[ph] = {"H": H.tolist(), "H_hat": H_hat.tolist()}
    spec = ControllerSpec(kp=lay.spec.kp, kd=lay.spec.kd, subsystems={"all": {
        "coordinates": coords, "actuators": acts, "global_variables": gvs, "phases": phases}})
    central = ControllerLayout.build(m, spec)
    A_dec = PoincarePlant(m, orbit, lay).full_jacobians(xi)[0]
    A_cen = PoincarePlant(m, orbit, central).full_jacobians(central.xi0)[0]
    np.testing.assert_allclose(A_cen, A_dec, rtol=1e-9, atol=1e-9 * np.abs(A_dec).max())


@pytest.mark.parametrize("subsystems, key", [
    ({"human": {"free": ["K1"]}, "prosthesis": {}}, "subsystems.human.free[0]"),
    ({"human": {"phases": {"R": {"K2": [[0.0]]}}}, "prosthesis": {}}, "subsystems.human.phases.R.K2"),
    ({"prosthesis": {}}, "subsystems"),  # the human's actuators would have no controller
    ({"human": {}, "prosthesis": {"coordinates": ["right_knee", "left_knee"]}}, "coordinates[0]"),
    ({"ghost": {}}, "subsystems.ghost"),
    ({"human": {}, "prosthesis": {"global_variables": ["nose_pitch"]}}, "global_variables[0]"),
])
def test_layout_rejects_inconsistent_controllers(study, subsystems, key):
    with pytest.raises(ConfigError) as err:
        ControllerLayout.build(study.model, ControllerSpec(subsystems=subsystems), "c.yaml")
    assert key in str(err.value)
