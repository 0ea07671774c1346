"""The RK4 production grid against the gains (issue: any size of robot): the stability check,
rejection of a ξ the grid cannot follow, typed divergence, and refinement of the orbit."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from bipedctl.config.loader import config_path
from bipedctl.poincare.stride import FlowDiverged, rk4_amplification


def test_rk4_amplification_is_the_stability_function():
    assert rk4_amplification(np.array([-2.785]))[0] == pytest.approx(1.0, abs=1e-3)  # the real-axis limit
    assert rk4_amplification(np.array([-1.0]))[0] < 1 < rk4_amplification(np.array([-3.0]))[0]
    z = -0.3 + 0.2j  # R(z) is the Taylor polynomial of e^z to fourth order
    assert rk4_amplification(np.array([z]))[0] == pytest.approx(abs(np.exp(z)), abs=2e-4)


def test_gains_beyond_the_grid_are_rejected_not_crashed(planar_plant, study):
    xi = study.layout.xi0
    ok = planar_plant.grid_check(xi)
    assert ok["ok"] and ok["fastest"] < 2.785
    hot = xi * 12  # every gain ×12: the fastest mode leaves RK4's region on this grid
    bad = planar_plant.grid_check(hot)
    assert not bad["ok"] and bad["amplification"] > 1 and bad["fastest"] > ok["fastest"] * 5
    lin = planar_plant(hot)
    assert np.isnan(lin.A).all() and "RK4 grid" in planar_plant.rejected
    with pytest.raises(FlowDiverged):  # the nonlinear map diverges, with a typed error
        planar_plant.stride(planar_plant.x_star, xi * 60)


def test_the_orbit_is_refined_for_high_gains(tmp_path, cache):
    """A controller at 6× the planar gains: the study's orbit comes back 2× finer (or more),
    still a fixed point of the map, with the grid check passing; the exp design then runs."""
    from bipedctl.cli.study import Study

    ctrl = yaml.safe_load(config_path("controllers", "biped2d").read_text())
    ctrl["kp"], ctrl["kd"] = 6 * ctrl["kp"], 6 * ctrl["kd"]
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(ctrl))
    st = Study.open(config_path("studies", "biped2d-exp"), tmp_path / "c.yaml")
    coarse_steps = 240
    orbit = st.orbit()
    factor = orbit.metrics.get("refined", 1)
    assert factor >= 2 and orbit.phase("R").steps == factor * coarse_steps
    plant = st.plant(orbit)
    assert plant.grid_check(st.layout.xi0)["ok"]
    x = orbit.x_star
    assert np.abs(plant.stride(x, st.layout.xi0) - x).max() < 1e-8
    assert np.isfinite(plant(st.layout.xi0).A).all()
