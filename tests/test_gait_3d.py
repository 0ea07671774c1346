"""The 3D gait designed from a cold start inside the test suite, at reduced resolution
(16 shooting intervals, expanded NLP; about 1.5 min on 2 cores; 12 intervals fail in
restoration)."""

import numpy as np
import pytest
import yaml

from bipedctl.config.loader import config_path
from bipedctl.gait.service import design_orbit, gait_is_valid
from bipedctl.model import build_model, load_robot


@pytest.fixture(scope="module")
def reduced_orbit(tmp_path_factory):
    spec = yaml.safe_load(config_path("gaits", "biped3d-0.6-fast").read_text())
    spec |= {"robot": str(config_path("robots", "biped3d")), "intervals": 16, "substeps": 4}
    path = tmp_path_factory.mktemp("gait") / "gait.yaml"
    path.write_text(yaml.safe_dump(spec))
    robot = config_path("robots", "biped3d")
    model = build_model(load_robot(robot))
    return model, design_orbit(model, robot, path)


def test_reduced_3d_gait_from_cold_start(reduced_orbit):
    model, orbit = reduced_orbit
    m = orbit.metrics
    assert m["solver_status"] == "Solve_Succeeded" and m["constraint_violation"] < 1e-7
    assert m["cmt"] <= 0.07
    assert m["speed"] == pytest.approx(0.6, rel=2e-2) and m["step_length"] == pytest.approx(0.4, rel=2e-2)
    assert gait_is_valid(orbit, 1e-7) is None
    assert m["min_normal_force"] >= 0.2 * model.total_mass * model.spec.gravity * 0.999
    # symmetric: the impact maps the end of the left step onto the start of the right one
    n, xL = model.n, orbit.phase("L").nodes[:, -1]
    qd = np.array(model["impact_LR"](xL[:n], xL[n:])[0]).ravel()
    np.testing.assert_allclose(np.concatenate([xL[:n], qd]), orbit.phase("R").nodes[:, 0], atol=1e-8)
