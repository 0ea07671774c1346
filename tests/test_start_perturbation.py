"""The start error in Problem 2's H2 norm (StudySpec.start_perturbation, PoincarePlant.
start_weight): its columns are section-state velocity offsets, so A times them is one stride
of the nonlinear return map; its H2 part is the initial-condition response Σ_k ‖C A^k E‖²;
and its config errors."""

from dataclasses import replace

import numpy as np
import pytest
from specs import assert_bad_study

from bipedctl.bmi.direct import h2_squared_gradient


def _pair(study, orbit, disturbances: str = "velocities"):
    from bipedctl.poincare import PoincarePlant

    plain = PoincarePlant(study.model, orbit, study.layout, output="state", disturbances=disturbances)
    started = replace(plain, start_weight=2.0)
    started.__post_init__()
    return plain, started


@pytest.fixture(scope="module")
def plants(study, orbit):
    return _pair(study, orbit)


@pytest.mark.parametrize("disturbances", ["velocities", "impact_states", "ground_height"])
def test_start_columns_are_one_stride_of_the_nonlinear_map(study, orbit, rng, disturbances):
    plain, started = _pair(study, orbit, disturbances)
    xi = study.layout.xi0
    lin0, lin = plain(xi), started(xi)
    n = study.model.n
    assert lin.B.shape[1] == lin0.B.shape[1] + n == started.disturbance_count
    assert started.disturbance_inputs == plain.disturbance_inputs == lin0.B.shape[1]
    np.testing.assert_array_equal(lin.B[:, :-n], lin0.B)
    np.testing.assert_array_equal(lin.dB[:, :, -n:], 0.0)  # the start does not move with ξ
    dv = rng.normal(size=n)
    s0 = lin.B[:, -n:] @ dv / 2.0  # the chart coordinates of x* + (0, dv)
    orbit_start = plain.x_star.copy()
    h = 1e-6
    stride = [plain.chart_coordinates(plain.stride(orbit_start + sgn * h * np.r_[np.zeros(n), dv], xi) - orbit_start)
              for sgn in (1, -1)]
    fd = (stride[0] - stride[1]) / (2 * h)
    np.testing.assert_allclose(lin.A @ s0, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    # a sign or a chart error in the columns shows here
    assert np.abs(lin.A @ (-s0) - fd).max() > 0.5 * np.abs(fd).max()


def test_start_part_of_h2_is_the_initial_condition_response(plants, planar_design):
    plain, started = plants
    xi = planar_design(0.4, 15).xi  # Schur stable: the sums converge
    lin0, lin = plain(xi), started(xi)
    n = started.model.n
    E = lin.B[:, -n:]
    response, Ak = 0.0, np.eye(lin.n)
    for _ in range(400):  # Σ_{k≥0} ‖C A^k E‖² from k = 0 (the stride after x₀); ρ ≤ 0.4
        response += np.sum((lin.C @ Ak @ E) ** 2)
        Ak = lin.A @ Ak
    assert lin.h2_norm() ** 2 == pytest.approx(lin0.h2_norm() ** 2 + response, rel=1e-8)
    # its gradient is the white model's with the extra columns: against central differences
    j, g = h2_squared_gradient(lin)
    free = started.free[:3]
    h = 1e-6
    for k, idx in enumerate(free):
        e = np.zeros_like(xi)
        e[idx] = h
        fd = (started(xi + e).h2_norm() ** 2 - started(xi - e).h2_norm() ** 2) / (2 * h)
        assert g[k] == pytest.approx(fd, rel=1e-4, abs=1e-8 * j)


@pytest.mark.parametrize("bad,where", [
    ({"start_perturbation": -1.0}, "start_perturbation"),
    ({"start_perturbation": "big"}, "start_perturbation"),
    ({"start_perturbation": 1.0, "persistent_disturbance": {"weight": 1.0},
      "h2": {"method": "bfgs"}}, "persistent_disturbance"),
])
def test_bad_start_perturbation_is_a_config_error(tmp_path, bad, where):
    assert_bad_study(tmp_path, bad, where)


def test_disturbance_tolerance_reads_d_alone(plants, planar_design, study):
    """analyze's first-order tolerance is of d[k]: the start columns stay out of its Σ."""
    from bipedctl.gait import load_gait
    from bipedctl.poincare.margins import disturbance_tolerance

    plain, started = plants
    xi = planar_design(0.4, 15).xi
    friction = load_gait(study.paths["gait"]).friction
    a, b = (disturbance_tolerance(p, xi, friction, every=8) for p in (plain, started))
    assert b.sigma == pytest.approx(a.sigma, rel=1e-9)
