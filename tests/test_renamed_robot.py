"""No joint names in the pipeline: the shipped robots with every coordinate, actuator, link
and global variable renamed at random give the same phasing, mirror, initial guess and
heading closure, and the planar one the same orbit and exp design (issue 14, item 2)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from bipedctl.config.loader import config_path
from bipedctl.config.robot import RobotSpec
from bipedctl.gait.refine import heading_closure
from bipedctl.gait.transcription import _initial_guess, default_phasing
from bipedctl.model import build_model, load_robot
from bipedctl.model.legs import leg, leg_angle_gradient
from bipedctl.model.mirror import mirror_matrix


def _renamed(spec: RobotSpec, rng: np.random.Generator) -> tuple[RobotSpec, dict[str, str]]:
    """The spec with every name but the feet's sides and the subsystems' labels replaced by a
    random token (no 'right', 'left', 'hip' or 'knee' left to find)."""
    old = spec.coordinates + [lk.name for lk in spec.links] + [g.name for g in spec.global_variables]
    tokens = rng.permutation(len(old))
    new = {name: f"n{int(t):03d}q" for name, t in zip(old, tokens, strict=True)}
    data = spec.model_dump(mode="json")
    for r in data["base"]["rotation"]:
        r["name"] = new[r["name"]]
    for lk in data["links"]:
        lk["name"], lk["parent"] = new[lk["name"]], new.get(lk["parent"]) if lk["parent"] else None
        for j in lk["joints"]:
            j["name"] = new[j["name"]]
    for foot in data["feet"].values():
        foot["link"] = new[foot["link"]]
    for g in data["global_variables"]:
        g["name"], g["link"] = new[g["name"]], new[g["link"]]
    for sub in data["subsystems"].values():
        for key in ("coordinates", "actuators", "global_variables"):
            sub[key] = [new[c] for c in sub[key]]
    return RobotSpec.model_validate(data), new


@pytest.mark.parametrize("robot", ["biped2d", "biped3d"])
def test_structure_does_not_depend_on_names(robot, rng):
    from bipedctl.config.gait import GaitSpec

    spec = load_robot(config_path("robots", robot))
    twin, new = _renamed(spec, rng)
    assert twin.coordinates == [new[c] for c in spec.coordinates]
    a, b = build_model(spec), build_model(twin)
    np.testing.assert_array_equal(default_phasing(a), default_phasing(b))
    np.testing.assert_array_equal(mirror_matrix(spec), mirror_matrix(twin))
    gait = GaitSpec(robot="unused", step_length=0.4, step_width=0.16 if a.n_translation == 3 else None)
    np.testing.assert_array_equal(_initial_guess(a, gait, 20, 0.6), _initial_guess(b, gait, 20, 0.6))
    assert heading_closure(a) == heading_closure(b)


def test_the_phasing_is_the_leg_angle(model):
    """Against the hand formula θ = −(torso pitch + hip pitch) + knee · l_s/(l_t + l_s) and
    against central differences of the foot-to-hip angle on the robot's own kinematics."""
    spec = model.spec
    right = leg(spec, "right")
    l_thigh = float(np.linalg.norm(right.knee.position - right.hip))
    l_shank = float(np.linalg.norm(right.foot - right.knee.position))
    grad = leg_angle_gradient(spec, "right")
    pitch = spec.base.rotation[model.base_rotation_about("x")].name
    expected = {pitch: -1.0, right.hip_pitch.name: -1.0, right.knee.name: l_shank / (l_thigh + l_shank)}
    for name in spec.coordinates:
        assert grad.get(name, 0.0) == pytest.approx(expected.get(name, 0.0), abs=1e-12)
    c = default_phasing(model)
    axes = {"x": 0, "y": 1, "z": 2}

    def leg_angle(q: np.ndarray) -> float:
        """atan2(Δy, Δz) of hip − right foot with the right foot pinned at the origin: the
        pelvis from the model's base_R, the hip offset turned by the base rotations."""
        qe = np.array(model.pinned("R").base(q, np.zeros(model.n))[0]).ravel()
        pelvis = np.zeros(3)
        pelvis[[axes[a] for a in spec.base.translation]] = qe[:model.n_translation]
        turn = Rotation.identity()
        for k, r in enumerate(spec.base.rotation):
            turn = turn * Rotation.from_rotvec(np.asarray(r.axis) * q[k])
        d = pelvis + turn.apply(right.hip)
        return float(np.arctan2(d[1], d[2]))

    h = 1e-6
    fd = np.array([(leg_angle(h * e) - leg_angle(-h * e)) / (2 * h) for e in np.eye(model.n)])
    np.testing.assert_allclose(fd, c, atol=1e-7)
    assert np.abs(c).max() == pytest.approx(1.0)


def test_mirror_override_and_unequal_legs():
    data = load_robot(config_path("robots", "biped2d")).model_dump(mode="json")
    shank = next(lk for lk in data["links"] if lk["name"] == "left_shank")
    shank["joints"].append({"name": "left_ankle", "axis": [1, 0, 0]})
    data["subsystems"]["prosthesis"]["coordinates"].append("left_ankle")
    data["subsystems"]["prosthesis"]["actuators"].append("left_ankle")
    spec = RobotSpec.model_validate(data)
    with pytest.raises(ValueError, match="mirror"):
        mirror_matrix(spec)
    bad = RobotSpec.model_validate(data | {"mirror": {"left_ankle": "nope"}})
    assert any("nope" in msg for _, msg in bad.semantic_errors())


def _renamed_study(tmp_path, robot: str, rng: np.random.Generator, extra: dict | None = None):
    """A study in ``tmp_path`` of the shipped ``robot`` renamed at random, with its shipped
    0.6 m/s gait and controller (the controller addresses subsystems, not joints)."""
    twin, _ = _renamed(load_robot(config_path("robots", robot)), rng)
    (tmp_path / "robot.yaml").write_text(yaml.safe_dump(twin.model_dump(mode="json"), sort_keys=False))
    gait = yaml.safe_load(config_path("gaits", f"{robot}-0.6").read_text()) | {"robot": "robot.yaml"}
    (tmp_path / "gait.yaml").write_text(yaml.safe_dump(gait))
    (tmp_path / "controller.yaml").write_text(config_path("controllers", robot).read_text())
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(
        {"name": "renamed", "robot": "robot.yaml", "gait": "gait.yaml", "controller": "controller.yaml"}
        | (extra or {})))
    return tmp_path / "study.yaml"


def test_renamed_planar_robot_walks_the_same_orbit_and_design(tmp_path, orbit, planar_design, rng):
    from bipedctl.bmi import design_exp
    from bipedctl.cli.study import Study

    st = Study.open(_renamed_study(tmp_path, "biped2d", rng, {"exp": {"w": 0.1, "max_iter": 10}}))
    twin_orbit = st.orbit()
    for s in ("R", "L"):
        np.testing.assert_allclose(twin_orbit.phase(s).nodes, orbit.phase(s).nodes, atol=1e-8)
    res = design_exp(st.plant(twin_orbit), st.layout.xi0, w=0.1, max_iter=10, target_rho=0.97)
    ref = planar_design(0.97, 10)
    assert res.status == ref.status == "converged"
    np.testing.assert_allclose(res.xi, ref.xi, atol=1e-6)
    assert res.iterations[-1].spectral_radius == pytest.approx(ref.iterations[-1].spectral_radius, rel=1e-6)


@pytest.mark.slow
def test_renamed_3d_robot_walks_the_same_orbit_and_design(tmp_path, rng):
    """The 3D biped renamed at random: its gait (solved afresh, as the original's) and its exp
    design are the original's (about 3 min: two 3D gait solves and two designs)."""
    from bipedctl.bmi import design_exp
    from bipedctl.cli.study import Study
    from bipedctl.gait import load_gait
    from bipedctl.gait.optimize import solve_gait, to_orbit

    original = Study.open(config_path("studies", "biped3d-exp"))
    renamed = Study.open(_renamed_study(tmp_path, "biped3d", rng))
    spec_gait = load_gait(config_path("gaits", "biped3d-0.6"))
    orbits = [to_orbit(st.model, solve_gait(st.model, spec_gait)) for st in (original, renamed)]
    for s in ("R", "L"):
        np.testing.assert_allclose(orbits[1].phase(s).nodes, orbits[0].phase(s).nodes, atol=1e-8)
    runs = [design_exp(st.plant(o), st.layout.xi0, w=5.0, max_iter=20, target_rho=0.7)
            for st, o in zip((original, renamed), orbits, strict=True)]
    assert runs[0].status == runs[1].status == "converged"
    np.testing.assert_allclose(runs[1].xi, runs[0].xi, atol=1e-6)
