"""`bipedctl robot import`: export then import is the same robot; a third-party URDF (ODRI
Bolt from example-robot-data, skipped when absent) agrees with Pinocchio built from the same
file; frames with rpy and REP 103's x-forward are re-expressed without changing the physics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from bipedctl.cli.main import app
from bipedctl.config.loader import config_path
from bipedctl.config.robot import RobotSpec
from bipedctl.model import build_model, load_robot
from bipedctl.model.legs import default_subsystems
from bipedctl.model.urdf import to_urdf
from bipedctl.model.urdf_import import ImportProblem, import_urdf

runner = CliRunner()


def _spec(data: dict) -> RobotSpec:
    spec = RobotSpec.model_validate(data)
    return RobotSpec.model_validate(data | {"subsystems": default_subsystems(spec)})


def _same_dynamics(a, b, rng, tol: float) -> None:
    for _ in range(5):
        qe, qde = rng.normal(size=a.n_ext), rng.normal(size=a.n_ext)
        for f, args in (("mass_matrix", (qe,)), ("bias", (qe, qde)), ("com", (qe,))):
            got, want = getattr(b.floating, f)(*args), getattr(a.floating, f)(*args)
            np.testing.assert_allclose(np.array(got), np.array(want), atol=tol, err_msg=f)
        for fa, fb in zip(a.floating.feet(qe), b.floating.feet(qe), strict=True):
            np.testing.assert_allclose(np.array(fb), np.array(fa), atol=tol, err_msg="feet")


@pytest.mark.parametrize("robot", ["biped2d", "biped3d"])
def test_export_then_import_is_the_same_robot(robot, rng):
    spec = load_robot(config_path("robots", robot))
    if len(spec.base.translation) != 3:
        pytest.skip("the import makes a 3D floating base; the planar robot exports for viewing only")
    imp = import_urdf(to_urdf(spec), forward="+y", symmetrize=0)
    twin = _spec(imp.spec)
    assert [j.name for j in twin.joints] == [j.name for j in spec.joints]
    assert any("folded" in note for note in imp.notes)  # the hips' massless helper links
    _same_dynamics(build_model(spec), build_model(twin), rng, 1e-10)


def test_rotated_frames_and_x_forward_change_nothing(rng):
    """The biped's URDF rewritten in REP 103's world (x forward) with every link frame turned
    at random (joint origins with rpy, axes in the turned frames, inertias given in rotated
    inertial frames): the import gives back the same dynamics."""
    import xml.etree.ElementTree as ET

    from scipy.spatial.transform import Rotation

    spec = load_robot(config_path("robots", "biped3d"))
    root = ET.fromstring(to_urdf(spec))
    names = [lk.get("name") for lk in root.findall("link")]
    # Q: the URDF frame of each link in our world-aligned axes; the root's is REP 103's world
    Q = {n: Rotation.from_rotvec(rng.normal(size=3)) for n in names}
    Q["torso"] = Rotation.from_euler("z", 90, degrees=True)

    def put(el, key, v):
        el.set(key, " ".join(f"{float(x):.17g}" for x in v))

    def get(el, key):
        return np.array([float(x) for x in el.get(key).split()])

    for j in root.findall("joint"):
        P, C = Q[j.find("parent").get("link")], Q[j.find("child").get("link")]
        o = j.find("origin")
        put(o, "xyz", P.inv().apply(get(o, "xyz")))
        put(o, "rpy", (P.inv() * C).as_euler("xyz"))
        if j.find("axis") is not None:  # the feet's fixed joints have none
            put(j.find("axis"), "xyz", C.inv().apply(get(j.find("axis"), "xyz")))
    for lk in root.findall("link"):
        el = lk.find("inertial")
        if el is not None:
            o, R = el.find("origin"), Q[lk.get("name")]
            put(o, "xyz", R.inv().apply(get(o, "xyz")))
            put(o, "rpy", R.inv().as_euler("xyz"))  # the inertia tensor stays in the aligned axes
    imp = import_urdf(ET.tostring(root, encoding="unicode"), forward="+x", symmetrize=0)
    _same_dynamics(build_model(spec), build_model(_spec(imp.spec)), rng, 1e-10)


def test_bad_urdf_exits_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "r.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='prismatic'><parent link='a'/>"
                   "<child link='b'/></joint><link name='b'/></robot>")
    res = runner.invoke(app, ["robot", "import", str(bad), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "Traceback" not in res.output and "prismatic" in res.output, res.output
    assert not (tmp_path / "o").exists()
    bad.write_text("<robot")
    res = runner.invoke(app, ["robot", "import", str(bad), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "not XML" in res.output and not (tmp_path / "o").exists()
    with pytest.raises(ImportProblem, match="one root"):
        import_urdf("<robot name='x'><link name='a'/><link name='b'/></robot>")


def _bolt() -> Path:
    """ODRI Bolt's URDF from the example-robot-data wheel (its data, not its Python module)."""
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    path = Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/bolt_description/robots/bolt.urdf"))
    if not path.is_file():
        pytest.skip("example-robot-data has no bolt.urdf")
    return path


def test_third_party_biped_agrees_with_pinocchio(rng):
    pin = pytest.importorskip("pinocchio")
    path = _bolt()
    spec = _spec(import_urdf(path.read_text(), forward="+x", symmetrize=0).spec)
    model = build_model(spec)
    pm = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    data = pm.createData()
    assert sum(lk.mass for lk in spec.links) == pytest.approx(sum(i.mass for i in pm.inertias), abs=1e-12)
    ours = [j.name for j in spec.joints]
    idx = [pm.joints[pm.getJointId(name)].idx_v for name in ours]
    qidx = [pm.joints[pm.getJointId(name)].idx_q for name in ours]
    forward = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])  # REP 103 → ours: x forward becomes +y
    for _ in range(5):
        joints = rng.uniform(-1, 1, size=len(ours))
        q = pin.neutral(pm)
        q[qidx] = joints
        qe = np.concatenate([np.zeros(6), joints])
        M_pin = pin.crba(pm, data, q)
        M = np.array(model.floating.mass_matrix(qe))
        np.testing.assert_allclose(M[6:, 6:], M_pin[np.ix_(idx, idx)], atol=1e-10)
        g_pin = pin.rnea(pm, data, q, np.zeros(pm.nv), np.zeros(pm.nv))
        g = np.array(model.floating.bias(qe, np.zeros(model.n_ext))).ravel()
        np.testing.assert_allclose(g[6:], g_pin[idx], atol=1e-10)
        np.testing.assert_allclose(np.array(model.floating.com(qe)).ravel(), forward @ pin.centerOfMass(pm, data, q),
                                   atol=1e-10)


def test_import_writes_a_study_that_validates(tmp_path):
    """The CLI writes robot, gait, controller and study; all four load, the robot's checks run."""
    path = _bolt()
    out = tmp_path / "bolt"
    res = runner.invoke(app, ["robot", "import", str(path), "--out", str(out)])
    assert res.exit_code == 0, res.output
    from bipedctl.cli.study import Study

    st = Study.open(out / "study.yaml")
    assert set(st.spec.model_dump()) >= {"robot", "gait", "controller"}
    # the default controller's references past the step's end (session 36), whatever the robot's size
    default = yaml.safe_load(config_path("controllers", "biped3d").read_text())
    assert st.layout.spec.reference_extension == default["reference_extension"] == "linear"
    text = (out / "robot.yaml").read_text()
    assert text.startswith("# imported from") and "averaged as mirror images" in text
    gait = yaml.safe_load((out / "gait.yaml").read_text())
    assert 0 < gait["speed"] < 0.6 and gait["step_length"] < 0.4  # a 0.44 m leg walks slower, shorter
