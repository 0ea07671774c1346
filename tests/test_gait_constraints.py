"""The gait's constraints between the optimizer's nodes: integrate the closed loop (the
continuous, event-detecting simulator, on the orbit) and check every integrator step."""

import numpy as np
import pytest

from bipedctl.cli.study import Study
from bipedctl.config.loader import config_path
from bipedctl.gait import load_gait
from bipedctl.sim import RigidSimulator


def _check_constraints(study, orbit):
    model, gait = study.model, load_gait(study.paths["gait"])
    sim = RigidSimulator(model, orbit, study.layout, study.layout.xi0, rtol=1e-10)
    r = sim.run(steps=2, keep_trajectories=True)
    assert not r.fell, r.reason
    n, weight = model.n, model.total_mass * model.spec.gravity
    for s, t, y in zip(r.stances, r.times, r.states, strict=True):
        assert y.shape[1] > 40  # many points between the NLP's nodes
        F = np.array([sim.ground_force(s, y[:, k], y[:, 0]) for k in range(y.shape[1])])
        assert F[:, 2].min() >= gait.min_normal_force * weight * (1 - 1e-3)
        assert (np.hypot(F[:, 0], F[:, 1]) / F[:, 2]).max() <= gait.friction * (1 + 1e-3)
        c = orbit.phase(s).law.c
        assert np.all(np.diff(c @ y[:n]) > 0)  # θ strictly monotonic
        h = np.array([float(np.array(model.pinned(s).swing_foot(y[:n, k], y[n:, k])[0])[2, 0])
                      for k in range(y.shape[1])])
        assert h[1:-1].min() > -1e-6  # the swing foot stays above the ground ...
        height_at_mid = np.interp(0.5 * (t[0] + t[-1]), t, h)
        assert height_at_mid >= gait.clearance * (1 - 1e-2)  # ... with the clearance at mid-step


def test_planar_gait_constraints_between_nodes(study, orbit):
    _check_constraints(study, orbit)


def test_3d_gait_constraints_between_nodes():
    st = Study.open(config_path("studies", "biped3d-exp"))
    _check_constraints(st, st.orbit())


@pytest.mark.parametrize("name", ["biped3d-exp"])
def test_3d_gait_is_symmetric(name):
    """Left step = mirrored right step: the mirrored right-stance nodes are the left phase,
    and the impact maps the end of each phase onto the start of the other."""
    st = Study.open(config_path("studies", name))
    orbit, m = st.orbit(), st.model
    n = m.n
    L = orbit.phase("L")
    xL = L.nodes[:, -1]
    qd = np.array(m.pinned("L").impact(xL[:n], xL[n:])[0]).ravel()
    np.testing.assert_allclose(np.concatenate([xL[:n], qd]), orbit.phase("R").nodes[:, 0], atol=1e-8)


@pytest.fixture(scope="module")
def free_planar_gait(model2d):
    """The planar optimum at 30 intervals, no landing or start options."""
    import bipedctl.gait.optimize as opt

    base = load_gait(config_path("gaits", "biped2d-0.6")).model_copy(update={"intervals": 30})
    return base, opt.to_orbit(model2d, opt.solve_gait(model2d, base))


def _acceleration(model, orbit, node: int) -> np.ndarray:
    """q̈ of the orbit's right stance at one of its nodes, under the orbit's own torques."""
    ph, n = orbit.phase("R"), model.n
    x = ph.nodes[:, node]
    return np.array(model.pinned("R").forward_dynamics(x[:n], x[n:], ph.law(x[:n]))).ravel()


def test_landing_options_hold_on_the_solved_planar_gait(model2d, free_planar_gait):
    """clearance_profile "parabola" bounds the swing foot from below at every node, and
    landing_acceleration bounds every |q̈| at touchdown; both bind on the planar optimum
    (the unconstrained one skims lower and lands with larger accelerations)."""
    import bipedctl.gait.optimize as opt

    base, free = free_planar_gait
    n = model2d.n
    spec = base.model_copy(update={"clearance_profile": "parabola", "landing_acceleration": 8.0})
    orbit = opt.to_orbit(model2d, opt.solve_gait(model2d, spec))

    def heights_and_end_acceleration(orb):
        ph = orb.phase("R")
        X = ph.nodes
        swing = model2d.pinned("R").swing_foot
        z = np.array([float(np.array(swing(X[:n, k], X[n:, k])[0])[2, 0]) for k in range(X.shape[1])])
        return z, _acceleration(model2d, orb, -1)

    z_free, a_free = heights_and_end_acceleration(free)
    z, acc = heights_and_end_acceleration(orbit)
    s = np.linspace(0, 1, len(z))
    assert np.all(z[1:-1] >= 4 * spec.clearance * s[1:-1] * (1 - s[1:-1]) - 2e-3)  # the refined grid, between nodes
    assert np.abs(acc).max() <= spec.landing_acceleration * 1.05
    assert np.abs(a_free).max() > spec.landing_acceleration or np.any(z_free < 4 * spec.clearance * s * (1 - s) - 2e-3)


def test_start_acceleration_bounds_the_post_impact_transient(model2d, free_planar_gait):
    """start_acceleration bounds every |q̈| at the start of the step (just after the impact)
    and binds at half the free optimum's largest (69 rad/s² at the stance knee): the
    transient that, through the law's velocity reference, sets ∂F_n/∂θ there."""
    import bipedctl.gait.optimize as opt

    base, free = free_planar_gait
    a_free = _acceleration(model2d, free, 0)
    bound = 0.5 * np.abs(a_free).max()
    orbit = opt.to_orbit(model2d, opt.solve_gait(model2d, base.model_copy(update={"start_acceleration": bound})))
    a = _acceleration(model2d, orbit, 0)
    assert np.abs(a).max() <= bound * (1 + 1e-3)
    assert np.abs(a).max() >= bound * (1 - 1e-2)  # active: the optimum wants more


def test_time_limit_stops_the_gait_optimizer(model2d):
    """time_limit reaches Ipopt as its wall-clock limit: a 0.05 s budget stops the solve."""
    import bipedctl.gait.optimize as opt

    spec = load_gait(config_path("gaits", "biped2d-0.6")).model_copy(
        update={"intervals": 10, "expand": False, "time_limit": 0.05})
    sol = opt.solve_gait(model2d, spec)
    assert sol.solver_status == "Maximum_WallTime_Exceeded"


def test_yaw_amplitude_bounds_the_heading_at_every_node():
    """`yaw_amplitude` bounds the heading coordinate (found from the spec) at every node of
    the NLP and leaves the other coordinates free."""
    from bipedctl.gait.scales import GaitScale
    from bipedctl.gait.transcription import GaitNLP
    from bipedctl.model import build_model, load_robot

    model = build_model(load_robot(config_path("robots", "biped3d")))
    spec = load_gait(config_path("gaits", "biped3d-0.6")).model_copy(
        update={"intervals": 4, "expand": False, "yaw_amplitude": 0.2})
    nlp = GaitNLP.build(model, GaitScale.of(model).resolved(spec))
    lbw, ubw, _, _ = nlp.bounds
    X = nlp.steps[0].X
    off = nlp.tr.offset(X)
    lo, hi = (b[off: off + X.numel()].reshape(X.shape, order="F") for b in (lbw, ubw))
    k = model.heading_coordinate()
    assert k is not None
    np.testing.assert_array_equal(lo[k], -0.2)
    np.testing.assert_array_equal(hi[k], 0.2)
    others = [i for i in range(model.n) if i != k and model.coordinates[i] not in
              {j.name for j in model.spec.joints if j.limits}]
    assert np.all(np.isinf(lo[others])) and np.all(np.isinf(hi[others]))
