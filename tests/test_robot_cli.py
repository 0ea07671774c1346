"""CLI of the robot stage and bad robot specs: one clear message, exit 2, nothing written."""

import numpy as np
import pinocchio as pin
import pytest
import yaml
from typer.testing import CliRunner

from bipedctl.cli.main import app
from bipedctl.config.loader import config_path

runner = CliRunner()
BASE = yaml.safe_load(config_path("robots", "biped3d").read_text())


def run(*args):
    return runner.invoke(app, list(args))


def test_show_and_check_default():
    assert run("robot", "show").exit_code == 0
    res = run("robot", "check", "--samples", "3")
    assert res.exit_code == 0, res.output
    assert "FAIL" not in res.output


def test_export_urdf_loads_in_pinocchio(tmp_path, model3d):
    out = tmp_path / "b.urdf"
    assert run("robot", "export-urdf", "-o", str(out)).exit_code == 0
    pm = pin.buildModelFromUrdf(str(out), pin.JointModelFreeFlyer())
    assert abs(sum(i.mass for i in pm.inertias) - 75.0) < 1e-9
    assert pm.nv == 6 + 6
    data = pm.createData()
    q = pin.neutral(pm)
    pin.centerOfMass(pm, data, q)
    qe = np.zeros(model3d.n_ext)
    np.testing.assert_allclose(data.com[0], np.array(model3d.floating.com(qe)).ravel(), atol=1e-9)


def mutate(fn):
    spec = yaml.safe_load(yaml.safe_dump(BASE))
    fn(spec)
    return spec


def _set(path, value):
    def f(spec):
        cur = spec
        for k in path[:-1]:
            cur = cur[k]
        cur[path[-1]] = value
    return f


BAD = {
    "unknown key": (_set(["links", 0, "colour"], "red"), "links[0].colour"),
    "negative mass": (_set(["links", 1, "mass"], -7.5), "links[1].mass"),
    "wrong shape com": (_set(["links", 1, "com"], [0, 0]), "links[1].com"),
    "inertia not SPD": (_set(["links", 1, "inertia"], [[1, 0, 0], [0, -1, 0], [0, 0, 1]]), "links[1].inertia"),
    "inertia asymmetric": (_set(["links", 1, "inertia"], [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "links[1].inertia"),
    "triangle inequality": (_set(["links", 1, "inertia"], [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 1.0]]), "links[1].inertia"),
    "unknown parent": (_set(["links", 2, "parent"], "pelvis"), "links[2].parent"),
    "cycle": (lambda s: (s["links"][1].update(parent="right_shank")), "links[1].parent"),
    "unknown joint in subsystem": (_set(["subsystems", "human", "coordinates", 0], "neck"),
                                   "subsystems.human.coordinates[0]"),
    "coordinate claimed twice": (lambda s: s["subsystems"]["prosthesis"]["coordinates"].append("right_knee"),
                                 "subsystems.prosthesis.coordinates[3]"),
    "unactuated actuator": (lambda s: s["links"][2]["joints"][0].update(actuated=False),
                            "subsystems.human.actuators[2]"),
    "zero axis": (_set(["links", 2, "joints", 0, "axis"], [0, 0, 0]), "links[2].joints[0].axis"),
    "millimetres": (_set(["links", 2, "origin"], [0, 0, -428.75]), "links[2].origin"),
    "a 1 g thigh": (_set(["links", 1, "mass"], 0.001), "links[1].mass"),
    "inertia in g cm²": (_set(["links", 0, "inertia"], [[3178e4, 0, 0], [0, 3178e4, 0], [0, 0, 466e4]]),
                         "links[0].inertia"),
}


def test_every_problem_is_listed(tmp_path):
    """A typo hides no other problem: every validation error of the file is printed."""
    def typos(spec):
        spec["links"][1]["mas"] = spec["links"][1].pop("mass")
        spec["links"][2]["mass"] = -1.0
        spec["links"][3]["colour"] = "red"
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(mutate(typos)))
    res = run("robot", "show", str(path))
    assert res.exit_code == 2 and "Traceback" not in res.output
    for key in ("links[1].mas", "links[1].mass", "links[2].mass", "links[3].colour"):
        assert key in res.output


@pytest.mark.parametrize("case", sorted(BAD))
@pytest.mark.parametrize("command", ["show", "check", "export-urdf"])
def test_bad_robot_specs(tmp_path, case, command):
    fn, key = BAD[case]
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(mutate(fn)))
    out = tmp_path / "out.urdf"
    args = ["robot", command, str(path)] + (["-o", str(out)] if command == "export-urdf" else [])
    res = run(*args)
    assert res.exit_code == 2, res.output
    assert str(path) in res.output and key in res.output
    assert "Traceback" not in res.output
    assert not out.exists()


@pytest.mark.parametrize("text", ["links: [", "- just\n- a list\n", "name: x\n\tbad: tab\n"])
def test_malformed_yaml(tmp_path, text):
    path = tmp_path / "robot.yaml"
    path.write_text(text)
    res = run("robot", "show", str(path))
    assert res.exit_code == 2 and "Traceback" not in res.output and str(path) in res.output


def test_missing_file(tmp_path):
    res = run("robot", "show", str(tmp_path / "nope.yaml"))
    assert res.exit_code == 2 and "file not found" in res.output


@pytest.mark.parametrize("kind, key", [("robot", "links"), ("gait", "landing_acceleration"),
                                       ("controller", "subsystems"), ("study", "controller"),
                                       ("contact", "stiffness"), ("mujoco-contact", "time_constant"),
                                       ("robustness", "cells")])
def test_schema_prints_every_key(kind, key):
    import json

    res = run("schema", kind)
    assert res.exit_code == 0, res.output
    assert key in json.loads(res.output)["properties"]


def test_schema_of_an_unknown_kind_exits_2():
    res = run("schema", "robots")
    assert res.exit_code == 2 and "unknown spec kind" in res.output
