"""A free (non-mirrored) two-step gait through the whole pipeline, on the planar robot:
both steps meet their targets on the production grid, the orbit is a true fixed point of
the two-phase map for any controller that vanishes on it, the exact Jacobians match finite
differences, and the BMI design and the simulator run on it unchanged."""

import numpy as np
import pytest

from bipedctl.bmi import design_exp
from bipedctl.cli.study import Study
from bipedctl.config.loader import config_path
from bipedctl.gait import Orbit
from bipedctl.poincare import PoincarePlant
from bipedctl.sim import RigidSimulator


@pytest.fixture(scope="module")
def free(cache):
    st = Study.open(config_path("studies", "biped2d-free"))
    orbit = st.orbit()
    return st, orbit, PoincarePlant(st.model, orbit, st.layout)


def test_both_steps_meet_the_spec(free, tmp_path):
    st, orbit, _ = free
    m = orbit.metrics
    assert not orbit.symmetric and m["symmetric"] is False
    assert m["solver_status"] == "Solve_Succeeded" and m["constraint_violation"] < 1e-7
    for s in ("R", "L"):
        assert m["steps"][s]["step_length"] == pytest.approx(0.4, rel=1e-4)
        assert m["steps"][s]["step_duration"] == pytest.approx(0.4 / 0.6, rel=1e-4)
        assert np.all(np.diff(orbit.phase(s).theta()) > 0)
    assert m["speed"] == pytest.approx(0.6, rel=1e-4)
    orbit.save(tmp_path / "o.npz")  # the left step survives a round trip
    back = Orbit.load(tmp_path / "o.npz")
    np.testing.assert_array_equal(back.phase("L").nodes, orbit.phase("L").nodes)
    assert back.phase("L").law.theta_range == orbit.phase("L").law.theta_range


def test_impacts_close_the_two_step_cycle(free):
    st, orbit, _ = free
    model, n = st.model, st.model.n
    for s, new in (("R", "L"), ("L", "R")):
        x = orbit.phase(s).nodes[:, -1]
        qd = np.array(model.pinned(s).impact(x[:n], x[n:])[0]).ravel()
        np.testing.assert_allclose(np.concatenate([x[:n], qd]), orbit.phase(new).nodes[:, 0], atol=1e-9)


def test_fixed_point_under_random_controllers(free):
    st, orbit, plant = free
    rng = np.random.default_rng(5)
    for _ in range(3):
        xi = st.layout.xi0 + 0.1 * rng.normal(size=st.layout.xi0.shape)
        assert np.abs(plant.stride(orbit.x_star, xi) - orbit.x_star).max() < 1e-7


def test_jacobian_against_finite_differences(free):
    st, orbit, plant = free
    xi = st.layout.xi0 + 0.1 * np.random.default_rng(6).normal(size=st.layout.xi0.shape)
    DP = plant.full_jacobians(xi)[0]
    xs, eps = orbit.x_star, 1e-6
    A_fd = np.column_stack([(plant.stride(xs + eps * e, xi) - plant.stride(xs - eps * e, xi)) / (2 * eps)
                            for e in np.eye(len(xs))])
    U = plant.chart
    assert np.abs(U.T @ (A_fd - DP) @ U).max() < 1e-5 * np.abs(U.T @ DP @ U).max()


def test_design_and_simulation_on_the_free_gait(free):
    st, orbit, plant = free
    res = design_exp(plant, st.layout.xi0, w=0.1, max_iter=10)
    assert res.status == "converged" and res.final.spectral_radius < 1
    sim = RigidSimulator(st.model, orbit, st.layout, res.xi)
    r = sim.run(steps=10)
    assert not r.fell and r.distances.max() < 1e-4


@pytest.mark.slow
def test_3d_free_gait_is_a_fixed_point_for_any_controller():
    """The 3D free gait (≈ 3.5 min): both steps on target, a true fixed point of the
    two-step map (the heading closed by the refinement's torque offset), and invariant
    under random decentralized controllers to 1e-7 through the unstable stride."""
    from bipedctl.gait.service import design_orbit, gait_is_valid

    st = Study.open(config_path("studies", "biped3d-exp"))
    orbit = design_orbit(st.model, st.paths["robot"], config_path("gaits", "biped3d-0.6-free"))
    m = orbit.metrics
    assert gait_is_valid(orbit, 1e-7) is None and not orbit.symmetric
    assert m["speed"] == pytest.approx(0.6, rel=1e-4) and m["cmt"] <= 0.07
    assert abs(m["heading_torque"]) < 1e-2
    plant = PoincarePlant(st.model, orbit, st.layout)
    rng = np.random.default_rng(0)
    for _ in range(3):
        xi = st.layout.xi0 + 0.05 * rng.normal(size=st.layout.xi0.shape)
        assert np.abs(plant.stride(orbit.x_star, xi) - orbit.x_star).max() < 1e-7


def test_a_robot_that_is_not_mirror_symmetric_gets_a_free_gait(tmp_path, monkeypatch):
    """1% more mass in one thigh: the dynamics are no longer mirror images (found from the
    model, not the names), so a symmetric gait spec is designed as a free gait, with a message."""
    import yaml

    import bipedctl.gait.service as service
    from bipedctl.model import build_model, load_robot
    from bipedctl.model.mirror import mirror_asymmetry

    robot = yaml.safe_load(config_path("robots", "biped2d").read_text())
    robot["links"][3]["mass"] *= 1.01  # one leg's thigh
    (tmp_path / "robot.yaml").write_text(yaml.safe_dump(robot))
    gait = yaml.safe_load(config_path("gaits", "biped2d-0.6").read_text()) | {"robot": "robot.yaml"}
    (tmp_path / "gait.yaml").write_text(yaml.safe_dump(gait))
    model = build_model(load_robot(tmp_path / "robot.yaml"))
    assert mirror_asymmetry(build_model(load_robot(config_path("robots", "biped2d")))) < 1e-12
    assert mirror_asymmetry(model) > 1e-4

    class Solved(Exception):
        pass

    def solve(model, spec, **_):
        raise Solved(spec)

    monkeypatch.setattr(service, "solve_gait", solve)
    said = []
    with pytest.raises(Solved) as got:
        service.design_orbit(model, tmp_path / "robot.yaml", tmp_path / "gait.yaml", log=said.append)
    assert got.value.args[0].symmetric is False
    assert any("not mirror symmetric" in s and "free gait" in s for s in said)
