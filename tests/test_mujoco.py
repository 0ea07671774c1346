"""The MuJoCo model against the project's on random states, the first MuJoCo step against the
rigid simulator on stiff contact, the stance switching both soft-contact simulators share,
and bad input (contact YAML, a missing mujoco package)."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from bipedctl.cli.main import app
from bipedctl.cli.study import Study
from bipedctl.config.contact import MujocoContactSpec
from bipedctl.config.loader import config_path
from bipedctl.model.mjcf import FOOT_GEOM, BaseMap, to_mjcf, uses_free_joint
from bipedctl.sim.switching import DIVERGED, HIP_TOO_LOW, NO_SWITCH, StanceSwitching, TouchdownWatch

mujoco = pytest.importorskip("mujoco")
runner = CliRunner()


def _mujoco_state(model, qe, qde):
    spec = model.spec
    if uses_free_joint(spec):
        bm = BaseMap.of(spec)
        qpos, qvel = bm.to_mujoco(qe, qde, model.n - 3)
        T = np.eye(len(qvel))
        T[:6, :6] = bm.velocity_map(qe[3:6])
        return qpos, qvel, T, bm
    return qe, qde, np.eye(len(qe)), None


def test_mujoco_model_matches_the_projects(model, rng):
    """Total mass, M_e = Tᵀ M_mj T (T: q̇_e ↦ qvel), the unforced accelerations (bias forces
    through M), COM and foot positions on random states, and the base map's round trip."""
    m = mujoco.MjModel.from_xml_string(to_mjcf(model.spec))
    d = mujoco.MjData(m)
    assert sum(m.body_mass) == pytest.approx(model.total_mass, rel=1e-12)
    ne, nt = model.n_ext, model.n_translation
    for _ in range(5):
        qe, qde = rng.uniform(-0.6, 0.6, ne), rng.normal(size=ne)
        qe[model.spec.base.translation.index("z")] += 3.0  # in the air: no contact forces
        qpos, qvel, T, bm = _mujoco_state(model, qe, qde)
        if bm is not None:
            back = bm.from_mujoco(qpos, qvel)
            np.testing.assert_allclose(np.concatenate(back), np.concatenate([qe, qde]), atol=1e-12)
        d.qpos[:], d.qvel[:], d.ctrl[:] = qpos, qvel, 0.0
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        Me = np.array(model.floating.mass_matrix(qe))
        np.testing.assert_allclose(T.T @ M @ T, Me, atol=1e-10 * np.abs(Me).max())
        # unforced motion: qacc = T q̈_e + Ṫ q̇_e, Ṫ by central differences along q̇_e
        qdd = np.linalg.solve(Me, -np.array(model.floating.bias(qe, qde)).ravel())
        Tdot = np.zeros_like(T)
        if bm is not None:
            eps = 1e-6
            Tp, Tm = (bm.velocity_map(qe[3:6] + s * eps * qde[3:6]) for s in (1, -1))
            Tdot[:6, :6] = (Tp - Tm) / (2 * eps)
        np.testing.assert_allclose(d.qacc, T @ qdd + Tdot @ qde, atol=1e-7 * max(1, np.abs(d.qacc).max()))
        np.testing.assert_allclose(d.subtree_com[1], np.array(model.floating.com(qe)).ravel(), atol=1e-12)
        feet = [np.array(p).ravel() for p in model.floating.feet(qe)]
        for side, p in zip(("right", "left"), feet, strict=True):
            gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, FOOT_GEOM[side])
            # the sphere's centre lies one radius from the foot point towards the shank's origin
            assert np.linalg.norm(d.geom_xpos[gid] - p) == pytest.approx(m.geom_size[gid][0], rel=1e-9)
        assert nt == len(model.spec.base.translation)


def test_stance_switching_rules():
    """The rules both soft-contact simulators use: no switch before 0.4 T, the swing foot's
    force decides, a low hip or a joint rate past the limit wins over a switch at the same
    sample, a step past 3 T is a fall."""
    sw = StanceSwitching(step_time=0.5, switch_force=100.0, min_hip_height=0.7, theta_gain=np.array([1.0, 0.0]),
                         theta_mid=0.1)
    t = np.array([0.1, 0.2, 0.3])
    forces = np.array([[700.0, 700, 700], [0, 50, 150]])  # right, left
    assert sw.scan(t, forces, np.full(3, 0.9)) == (2, "switch")
    assert sw.scan(t, forces, np.array([0.9, 0.9, 0.6])) == (2, HIP_TOO_LOW)
    assert sw.scan(t, forces, np.full(3, 0.9), np.array([1.0, 2.0, 3.0])) == (2, "switch")  # no limit set
    fast = StanceSwitching(step_time=0.5, switch_force=100.0, min_hip_height=0.7, theta_gain=np.array([1.0, 0.0]),
                           theta_mid=0.1, max_rate=2.5)
    assert fast.scan(t, forces, np.full(3, 0.9), np.array([1.0, 2.0, 3.0])) == (2, DIVERGED)
    assert fast.scan(t, forces, np.full(3, 0.9), np.array([1.0, 2.6, 1.0])) == (1, DIVERGED)
    assert fast.scan(t, forces, np.array([0.9, 0.6, 0.9]), np.array([1.0, 2.6, 1.0])) == (1, HIP_TOO_LOW)
    assert sw.switch(0.3) == "L" and not sw.sampled
    assert sw.scan(np.array([0.4]), np.array([[500.0], [700]]), np.array([0.9])) == (0, None)  # 0.1 s < 0.4 T
    assert sw.section_index(np.array([[0.05, 0.1, 0.2], [0, 0, 0]])) == 1 and sw.sampled
    assert sw.section_index(np.array([[0.3], [0]])) is None  # once per left stance
    assert sw.scan(np.array([1.9]), np.array([[0.0], [700]]), np.array([0.9])) == (0, NO_SWITCH)


def test_touchdown_watch_keeps_the_last_contact_free_state_extrapolated_to_the_ground():
    """x⁻ of a step (the soft simulators' impact state): the last downward crossing of the
    ground after 0.4 T, extrapolated from the two samples above it (not interpolated with the
    sample below, which carries the contact's impulse); the switch state when none was seen."""
    w = TouchdownWatch(min_interval=0.2, touchdown=np.array([9.0, 9.0]))
    assert np.array_equal(w.switch(0.0, np.zeros(2)), [9.0, 9.0])  # the walk's own start
    w.see(0.1, 0.01, np.array([0.0, 0.0]))
    w.see(0.15, -0.001, np.array([1.0, 0.0]))  # a scuff 0.15 s after the switch: not a touchdown
    assert w.touchdown is None
    for t, h, x in ((0.3, 0.02, [2.0, 1.0]), (0.4, 0.01, [3.0, 2.0]), (0.5, -0.005, [7.0, 0.0])):
        w.see(t, h, np.array(x))
    np.testing.assert_allclose(w.touchdown, [4.0, 3.0])  # one sample on from (3, 2), at h = 0
    w.see(0.6, 0.004, np.array([5.0, 5.0]))  # a bounce, and down again: the last crossing wins
    w.see(0.7, -0.004, np.array([6.0, 6.0]))
    np.testing.assert_allclose(w.touchdown, [5.0, 5.0])  # only one sample above: no extrapolation
    np.testing.assert_allclose(w.switch(0.8, np.zeros(2)), [5.0, 5.0])
    assert w.touchdown is None
    np.testing.assert_allclose(w.switch(0.9, np.ones(2)), [1.0, 1.0])  # none seen: the switch state


def test_mujoco_phases_start_at_the_rigid_impact_of_the_touchdown(study, orbit):
    """From x* the first phase's x₀ is the orbit's own post-impact start, and on stiff contact
    the next touchdown state is near the orbit's end of step (the planar robot)."""
    from bipedctl.sim.law import switch_starts
    from bipedctl.sim.mujoco_sim import MujocoSimulator

    c = MujocoContactSpec(time_constant=0.001, foot_radius=0.001, timestep=1e-4, control_period=2.5e-4)
    sim = MujocoSimulator(study.model, orbit, study.layout, study.layout.xi0, c)
    seen = []
    sim.switch_starts = {s: (lambda x, f=f: seen.append(np.array(x)) or [f(x)])
                         for s, f in switch_starts(study.model).items()}
    r = sim.run(steps=3)
    assert not r.fell and len(seen) == 3
    np.testing.assert_allclose(seen[0], orbit.x_star, atol=1e-12)
    gap = np.linalg.norm(seen[1] - orbit.phase("L").nodes[:, -1])
    print("x⁻ of step 2 off the orbit's end:", gap)
    assert gap < 0.1


@pytest.fixture(scope="module")
def study3d():
    st = Study.open(config_path("studies", "biped3d-exp"), config_path("controllers", "biped3d"))
    return st, st.orbit()


def test_first_mujoco_step_follows_the_rigid_orbit_on_stiff_contact(study3d):
    """From x* on stiff contact (1 mm spheres, 1 ms, 0.1 ms steps) MuJoCo's first mid-left-stance
    sample lies within a few mrad of the rigid orbit's; softer contact moves it further."""
    from bipedctl.sim.mujoco_sim import MujocoSimulator

    st, orbit = study3d
    n = st.model.n
    gaps = {}
    for tc, radius, dt in ((0.001, 0.001, 1e-4), (0.02, 0.01, 1e-3)):
        c = MujocoContactSpec(time_constant=tc, foot_radius=radius, timestep=dt, control_period=max(dt, 1e-3))
        sim = MujocoSimulator(st.model, orbit, st.layout, st.layout.xi0, c)
        r = sim.run(steps=2)
        assert len(r.samples) >= 1
        gaps[tc] = np.abs(r.samples[0][:n] - sim.mid_state[:n]).max()
    assert gaps[0.001] < 1e-2  # measured 7.4 mrad (torso yaw); a wrong state map is O(0.1)
    assert gaps[0.02] > 2 * gaps[0.001]


def test_3d_mujoco_walk_through_the_cli(tmp_path):
    """Ten MuJoCo steps of the shipped 3D exp design from the study's default contact file,
    with the same summary fields as the other models."""
    out = tmp_path / "mj"
    ctrl = Path(__file__).parents[1] / "results" / "biped3d-exp" / "controller.yaml"
    res = runner.invoke(app, ["simulate", "--model", "mujoco", "--controller", str(ctrl), "--steps", "10",
                              "--contact", str(config_path("contact", "mujoco")), "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["model"] == "mujoco" and summary["contact"]["time_constant"] == 0.004
    c = summary["controller"]
    assert not c["fell"] and c["steps_completed"] == 10
    assert 0 < c["contact"]["max_penetration_mm"] < 10 and "torso_yaw" in c


def test_export_mjcf_compiles(tmp_path):
    out = tmp_path / "robot.xml"
    res = runner.invoke(app, ["robot", "export-mjcf", "-o", str(out)])
    assert res.exit_code == 0, res.output
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nu == 6 and m.nv == 12  # free joint (6) + 6 joints


@pytest.mark.parametrize("text, key", [
    ("time_constant: -1\n", "time_constant"),
    ("foot_radius: 0.01\nfoot_radious: 0.02\n", "foot_radious"),
    ("time_constant: 0.0001\ntimestep: 0.001\n", "below 2 × timestep"),
    ("timestep: 0.003\n", "below 2 × timestep"),  # against the default time constant, in the robot's units
    ("friction: [1, 2\n", "invalid YAML"),
])
def test_bad_mujoco_contact_file_exits_2_and_writes_nothing(tmp_path, text, key):
    bad = tmp_path / "contact.yaml"
    bad.write_text(text)
    out = tmp_path / "out"
    for args in (["simulate", "--model", "mujoco", "--contact", str(bad), "--out", str(out)],
                 ["robot", "export-mjcf", "--contact", str(bad), "-o", str(out / "r.xml")]):
        res = runner.invoke(app, args)
        assert res.exit_code == 2 and key in res.output, res.output
        assert "Traceback" not in res.output and not out.exists()


def test_missing_mujoco_package_is_bad_input(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    out = tmp_path / "out"
    res = runner.invoke(app, ["simulate", "--model", "mujoco", "--out", str(out)])
    assert res.exit_code == 2 and "pip install 'bipedctl[mujoco]'" in res.output, res.output
    assert not out.exists()


def test_mujoco_stride_map_lands_on_its_section_and_a_whipped_robot_falls(study3d):
    """One stride of the MuJoCo return map from x* (the shipped exp design, stiff contact) ends
    near x* with the left sphere touching the floor; under constant full motor torque the
    stride ends as a fall at the joint-rate limit within the first step."""
    import casadi as cs

    from bipedctl.sim.mujoco_sim import Fell, MujocoSimulator, MujocoStrideMap

    st, orbit = study3d
    ctrl = Path(__file__).parents[1] / "results" / "biped3d-exp" / "controller.yaml"
    design = Study.open(config_path("studies", "biped3d-exp"), ctrl)
    c = MujocoContactSpec(time_constant=0.001, foot_radius=0.001, timestep=1e-4, control_period=1e-3)
    sm = MujocoStrideMap(MujocoSimulator(st.model, orbit, design.layout, design.layout.xi0, c))
    y, x, n = sm.stride(orbit.x_star), orbit.x_star, st.model.n
    assert np.abs(y[:n] - x[:n]).max() < 1e-2  # measured 4 mrad
    assert np.linalg.norm(y[n:] - x[n:]) < 0.05 * np.linalg.norm(x[n:])  # measured 1.6%
    sm.sim.place(y)
    assert abs(sm.sim.data.geom_xpos[sm.sim.feet[1]][2] - sm.radius) < 1e-6  # placed on the section
    m = st.model
    x = cs.MX.sym("x", 2 * m.n)
    whip = cs.Function("whip", [x], [cs.DM.ones(len(m.actuators)) * 3 * m.total_mass * m.spec.gravity])
    fast = MujocoStrideMap(MujocoSimulator(st.model, orbit, st.layout, st.layout.xi0, c, laws={"R": whip, "L": whip}))
    with pytest.raises(Fell, match="joint rates"):
        fast.stride(orbit.x_star, max_time=0.5 * orbit.T)


def test_mujoco_ground_per_foot_is_the_floor_when_flat_and_steps_up_with_stairs(study3d):
    """A plane per foot at height 0 walks as the one floor does; with ground[k] = 2 mm each
    foot's plane moves 2 mm above the other's while it swings, so after six touchdowns (the
    first is the start's, on the flat) the feet stand on planes 8 and 10 mm up and the torso
    has climbed with them."""
    from bipedctl.sim.mujoco_sim import MujocoSimulator

    st, orbit = study3d
    ctrl = Path(__file__).parents[1] / "results" / "biped3d-exp" / "controller.yaml"
    design = Study.open(config_path("studies", "biped3d-exp"), ctrl)
    c = MujocoContactSpec(time_constant=0.004, foot_radius=0.01)
    flat = MujocoSimulator(st.model, orbit, design.layout, design.layout.xi0, c).run(steps=3)
    per_foot = MujocoSimulator(st.model, orbit, design.layout, design.layout.xi0, c, uneven_ground=True)
    same = per_foot.run(steps=3, ground=np.zeros(3))
    np.testing.assert_allclose(same.samples, flat.samples, atol=1e-9)
    stairs = per_foot.run(steps=6, ground=np.full(6, 0.002), keep_trajectories=True)
    assert not stairs.fell, stairs.reason
    levels = sorted(per_foot.data.mocap_pos[g][2] for g in per_foot.grounds)
    np.testing.assert_allclose(levels, [0.008, 0.010], atol=1e-12)
    climbed = stairs.base_translations[-1][-1, -1] - stairs.base_translations[0][-1, 0]
    assert 0.006 < climbed < 0.016
    with pytest.raises(ValueError, match="uneven_ground"):
        MujocoSimulator(st.model, orbit, design.layout, design.layout.xi0, c).run(steps=1, ground=np.zeros(1))
