"""Scale invariance (issue: any size of robot): the planar biped scaled geometrically to 1/4
(lengths × 1/4, masses × 1/64, inertias × 1/1024; gains as torque per radian, m g L, and its
time √(L/g)) walks the same dimensionless gait and gets the same ρ(ξ⁰) and exp design."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from bipedctl.config.loader import config_path

S = 0.25  # length scale; time scales by √S, velocity by √S, torque by S⁴ (m g L)


def _scaled_files(tmp_path, robot: str, gait: str, controller: str) -> None:
    r = yaml.safe_load(config_path("robots", robot).read_text())
    for lk in r["links"]:
        lk["origin"] = [S * v for v in lk.get("origin", [0, 0, 0])]
        lk["com"] = [S * v for v in lk["com"]]
        lk["mass"] *= S**3
        lk["inertia"] = [[S**5 * v for v in row] for row in lk["inertia"]]
    for foot in r["feet"].values():
        foot["point"] = [S * v for v in foot["point"]]
    g = yaml.safe_load(config_path("gaits", gait).read_text())
    g |= {"robot": "robot.yaml", "speed": g["speed"] * S**0.5, "step_length": g["step_length"] * S,
          "clearance": g["clearance"] * S}
    c = yaml.safe_load(config_path("controllers", controller).read_text())
    c["kp"], c["kd"] = c["kp"] * S**4, c["kd"] * S**4.5
    for name, data in (("robot", r), ("gait", g), ("controller", c)):
        (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump(data))
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(
        {"name": "small", "robot": "robot.yaml", "gait": "gait.yaml", "controller": "controller.yaml",
         "exp": {"w": 0.1, "max_iter": 10}}))


def test_quarter_size_planar_biped_is_the_same_dimensionless_robot(tmp_path, study, orbit, planar_plant,
                                                                   planar_design):
    """The planar orbit in the small robot's units (rates / √S, T × √S, torques × S⁴) is a
    fixed point of the small robot's map, with the same ρ(ξ⁰), and the exp design follows
    the same path."""
    import dataclasses

    from bipedctl.bmi import design_exp
    from bipedctl.bmi.linear import spectral_radius
    from bipedctl.cli.study import Study
    from bipedctl.poincare import PoincarePlant

    _scaled_files(tmp_path, "biped2d", "biped2d-0.6", "biped2d")
    small = Study.open(tmp_path / "study.yaml")
    n, time = study.model.n, S**0.5
    nodes = orbit.nodes.copy()
    nodes[n:] /= time
    o = dataclasses.replace(orbit, nodes=nodes, T=orbit.T * time, alpha=orbit.alpha * S**4)
    plant = PoincarePlant(small.model, o, small.layout)
    x = o.x_star
    assert np.abs(plant.stride(x, small.layout.xi0) - x).max() < 1e-9
    assert plant.grid_check(small.layout.xi0)["fastest"] == pytest.approx(
        planar_plant.grid_check(study.layout.xi0)["fastest"], rel=1e-9)
    rho_big = spectral_radius(planar_plant(study.layout.xi0).A)
    assert spectral_radius(plant(small.layout.xi0).A) == pytest.approx(rho_big, rel=1e-8)
    ref = planar_design(0.97, 10)
    res = design_exp(plant, small.layout.xi0, w=0.1, max_iter=10, target_rho=0.97)
    assert res.status == "converged" and len(res.iterations) == len(ref.iterations)
    assert res.final.spectral_radius == pytest.approx(ref.final.spectral_radius, rel=1e-6)
    np.testing.assert_allclose(res.xi, ref.xi, atol=1e-5)  # ξ is dimensionless (output_pd: H)


def test_default_contact_is_the_same_dimensionless_ground_for_a_quarter_size_biped(tmp_path, study, orbit):
    """With every contact field open, the small robot's ground is the human's in its own
    units (stiffness ∝ m g / L^e, damping and σ1 ∝ 1/√(gL), σ0 ∝ 1/L, periods ∝ √(L/g)), so
    its compliant walk is the full-size walk rescaled: the same angles, rates / √S, per stride."""
    import dataclasses

    from bipedctl.cli.study import Study
    from bipedctl.config.contact import ContactSpec, MujocoContactSpec
    from bipedctl.model.units import in_robot_units
    from bipedctl.sim import CompliantSimulator

    _scaled_files(tmp_path, "biped2d", "biped2d-0.6", "biped2d")
    small = Study.open(tmp_path / "study.yaml")
    big_c, small_c = (in_robot_units(ContactSpec(), s.model.spec) for s in (study, small))
    assert big_c == in_robot_units(ContactSpec(), study.model.spec) and big_c.stiffness == 1e7
    penetration = [(s.model.total_mass * s.model.spec.gravity / c.stiffness) ** (1 / c.exponent)
                   for s, c in ((study, big_c), (small, small_c))]
    assert penetration[1] == pytest.approx(S * penetration[0], rel=1e-9)
    assert small_c.control_period == pytest.approx(S**0.5 * big_c.control_period, rel=1e-9)
    assert in_robot_units(MujocoContactSpec(), small.model.spec).foot_radius == pytest.approx(S * 0.01)
    assert in_robot_units(ContactSpec(stiffness=3e5), small.model.spec).stiffness == 3e5  # given: kept

    n, time = study.model.n, S**0.5
    nodes = orbit.nodes.copy()
    nodes[n:] /= time
    o = dataclasses.replace(orbit, nodes=nodes, T=orbit.T * time, alpha=orbit.alpha * S**4)
    tight = {"rtol": 1e-9, "atol": 1e-11}
    walks = [CompliantSimulator(s.model, orb, s.layout, s.layout.xi0, ContactSpec(**tight)).run(steps=4)
             for s, orb in ((study, orbit), (small, o))]
    assert walks[0].steps == walks[1].steps == 4
    big, little = walks[0].samples, walks[1].samples.copy()
    little[:, n:] *= time  # the small robot's rates in the big one's units
    np.testing.assert_allclose(little, big, atol=1e-6)


def test_the_gait_optimizer_finds_the_same_dimensionless_gait_for_a_quarter_size_biped(tmp_path, study, orbit):
    """The gait NLP is posed in the robot's units (gait/transcription.py::_Units), so Ipopt
    sees the same numbers for a geometrically similar robot and lands on the same optimum:
    the same angles, rates / √S, duration × √S, torques × S⁴, CMT. (Unscaled, the small
    robot's NLP took 2003 iterations to another local optimum, CMT 0.0288 against 0.0327.)"""
    from bipedctl.cli.study import Study
    from bipedctl.gait import load_gait
    from bipedctl.gait.optimize import solve_gait, to_orbit

    _scaled_files(tmp_path, "biped2d", "biped2d-0.6", "biped2d")
    small = Study.open(tmp_path / "study.yaml")
    got = to_orbit(small.model, solve_gait(small.model, load_gait(tmp_path / "gait.yaml")))
    n, time = study.model.n, S**0.5
    nodes = got.nodes.copy()
    nodes[n:] *= time
    np.testing.assert_allclose(nodes, orbit.nodes, atol=1e-8)
    assert got.T == pytest.approx(orbit.T * time, rel=1e-8)
    np.testing.assert_allclose(got.alpha, orbit.alpha * S**4, rtol=1e-6, atol=1e-8 * S**4)
    assert got.metrics["cmt"] == pytest.approx(orbit.metrics["cmt"], rel=1e-8)


def test_quarter_size_3d_biped_is_the_same_dimensionless_robot(tmp_path):
    """The shipped 3D biped at 1/4 size, on the shipped orbit carried to its units: a fixed
    point of its map with the same ρ(ξ⁰); the exp design (ξ is dimensionless for output_pd)
    gives both sizes the same ρ, and the small robot walks 100 rigid steps with it."""
    import dataclasses

    from bipedctl.bmi import design_exp
    from bipedctl.bmi.linear import spectral_radius
    from bipedctl.cli.study import Study
    from bipedctl.poincare import PoincarePlant
    from bipedctl.sim import RigidSimulator

    _scaled_files(tmp_path, "biped3d", "biped3d-0.6", "biped3d")
    big, small = Study.open(config_path("studies", "biped3d-exp")), Study.open(tmp_path / "study.yaml")
    orbit = big.orbit()
    n, time = big.model.n, S**0.5
    nodes = orbit.nodes.copy()
    nodes[n:] /= time
    o = dataclasses.replace(orbit, nodes=nodes, T=orbit.T * time, alpha=orbit.alpha * S**4)
    plant_big, plant_small = PoincarePlant(big.model, orbit, big.layout), PoincarePlant(small.model, o, small.layout)
    assert np.abs(plant_small.stride(o.x_star, small.layout.xi0) - o.x_star).max() < 1e-9
    assert spectral_radius(plant_small(small.layout.xi0).A) == pytest.approx(
        spectral_radius(plant_big(big.layout.xi0).A), rel=1e-8)
    res = design_exp(plant_big, big.layout.xi0, w=5.0, max_iter=12, target_rho=0.7)
    assert res.status == "converged"
    assert spectral_radius(plant_small(res.xi).A) == pytest.approx(res.final.spectral_radius, rel=1e-6)
    x0 = o.x_star.copy()
    x0[n:] += 1e-4 / time * np.random.default_rng(0).normal(size=n)
    walk = RigidSimulator(small.model, o, small.layout, res.xi, compile=True).run(x0, steps=100)
    assert not walk.fell and walk.steps == 100, walk.reason
