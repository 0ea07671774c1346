"""The default 3D gait designed from a cold start inside the test suite (20 expanded
shooting intervals refined to the 240-step production grid; about 50 s on 2 cores), and
checked against the shipped orbit it must reproduce."""

import numpy as np
import pytest

from bipedctl.config.loader import config_path
from bipedctl.gait import Orbit
from bipedctl.gait.service import design_orbit, gait_is_valid
from bipedctl.model import build_model, load_robot


@pytest.fixture(scope="module")
def default_orbit():
    robot = config_path("robots", "biped3d")
    model = build_model(load_robot(robot))
    return model, design_orbit(model, robot, config_path("gaits", "biped3d-0.6"))


def test_default_3d_gait_from_cold_start(default_orbit):
    model, orbit = default_orbit
    m = orbit.metrics
    assert m["solver_status"] == "Solve_Succeeded" and m["constraint_violation"] < 1e-7
    assert m["cmt"] <= 0.07
    # exact targets on the refined production grid, not only on the NLP's coarse one
    assert m["speed"] == pytest.approx(0.6, rel=1e-4) and m["step_length"] == pytest.approx(0.4, rel=1e-4)
    assert gait_is_valid(orbit, 1e-7) is None
    assert m["min_normal_force"] >= 0.2 * model.total_mass * model.spec.gravity * 0.999
    # symmetric: the impact maps the end of the left step onto the start of the right one
    n, xL = model.n, orbit.phase("L").nodes[:, -1]
    qd = np.array(model.pinned("L").impact(xL[:n], xL[n:])[0]).ravel()
    np.testing.assert_allclose(np.concatenate([xL[:n], qd]), orbit.phase("R").nodes[:, 0], atol=1e-8)


def test_cold_start_reproduces_the_shipped_orbit(default_orbit):
    _, orbit = default_orbit
    shipped = Orbit.load(config_path("orbits", "biped3d-0.6").with_suffix(".npz"))
    assert shipped.hashes["key"] == orbit.hashes["key"]
    assert orbit.metrics["cmt"] == pytest.approx(shipped.metrics["cmt"], rel=1e-4)
    np.testing.assert_allclose(orbit.x_star, shipped.x_star, atol=1e-4)
