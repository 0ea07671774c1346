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


def test_default_gains_follow_the_robot_and_human_gains_on_a_small_robot_exit_2(tmp_path, cache, orbit):
    """A controller without kp/kd gets the human 200 / 30 in the robot's m g L and √(L/g); the
    human gains written out on a 1/4-size robot are refused before any design (exit 2)."""
    import dataclasses

    from test_scale import S, _scaled_files
    from typer.testing import CliRunner

    from bipedctl.cli.main import app
    from bipedctl.cli.study import Study
    from bipedctl.gait import orbit_key

    _scaled_files(tmp_path, "biped2d", "biped2d-0.6", "biped2d")
    n, time = orbit.nodes.shape[0] // 2, S**0.5  # the planar orbit in the small robot's units
    nodes = orbit.nodes.copy()
    nodes[n:] /= time
    key = orbit_key(tmp_path / "robot.yaml", tmp_path / "gait.yaml")
    dataclasses.replace(orbit, nodes=nodes, T=orbit.T * time, alpha=orbit.alpha * S**4,
                        hashes={"key": key}).save(tmp_path / "orbit.npz")
    study = yaml.safe_load((tmp_path / "study.yaml").read_text()) | {"orbit": "orbit.npz"}
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(study))
    ctrl = yaml.safe_load((tmp_path / "controller.yaml").read_text())
    del ctrl["kp"], ctrl["kd"]
    (tmp_path / "controller.yaml").write_text(yaml.safe_dump(ctrl))
    lay = Study.open(tmp_path / "study.yaml").layout
    assert lay.spec.kp == pytest.approx(200 * S**4) and lay.spec.kd == pytest.approx(30 * S**4.5)
    (tmp_path / "controller.yaml").write_text(yaml.safe_dump(ctrl | {"kp": 150.0, "kd": 20.0}))
    res = CliRunner().invoke(app, ["analyze", str(tmp_path / "study.yaml"), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "lower the gains" in res.output and "Traceback" not in res.output, res.output
    assert not (tmp_path / "o").exists()


def test_stage_data_is_cached_beside_the_orbit(study, orbit, cache, rng):
    """A second plant of the same (robot, orbit, law) reads the stage data from the cache:
    the same Jacobians bit for bit; another robot spec is another key."""
    import time

    from bipedctl.poincare import PoincarePlant
    from bipedctl.poincare.stride import _stage_key

    xi = study.layout.xi0 + 0.1 * rng.normal(size=study.layout.xi0.shape)
    first = PoincarePlant(study.model, orbit, study.layout)  # built, or cached by the session's plant
    t0 = time.perf_counter()
    second = PoincarePlant(study.model, orbit, study.layout)
    assert time.perf_counter() - t0 < 1.0
    for a, b in zip(first.full_jacobians(xi), second.full_jacobians(xi), strict=True):
        assert np.array_equal(a, b)
    ph = orbit.phase("R")
    heavier = study.model.spec.model_copy(update={"gravity": 9.80})
    assert _stage_key(study.model, ph, "output") != _stage_key(type(study.model)(heavier), ph, "output")
    assert _stage_key(study.model, ph, "output") != _stage_key(study.model, ph, "state")
