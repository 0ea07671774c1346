"""The compliant-contact simulator: contact physics (drop test) and a stabilized planar design
walking on LuGre ground with non-instantaneous double support."""

import json

import numpy as np
import pytest
from test_pipeline_planar import STUDY
from typer.testing import CliRunner

from bipedctl.cli.main import app
from bipedctl.config.contact import ContactSpec
from bipedctl.sim import CompliantSimulator
from bipedctl.sim.law import posture_law

runner = CliRunner()


@pytest.fixture(scope="module")
def robust_design(planar_design):
    return planar_design(0.4, 15)


def test_drop_test_settles_at_millimetre_penetration(study, orbit):
    """Straight legs held by a passive spring–damper law, dropped from 2 cm: the stored energy
    (T + V + joint springs + contact springs) never increases, and the robot comes to rest on
    both feet with each carrying half the weight at the static Hunt–Crossley penetration."""
    m = study.model
    kp, kd = 2000.0, 50.0
    law = posture_law(m, np.zeros(m.n), kp, kd)
    sim = CompliantSimulator(m, orbit, study.layout, study.layout.xi0, ContactSpec(), laws={"R": law, "L": law})
    c = sim.contact  # the default ground in this robot's units
    nt, ne = m.n_translation, m.n_ext
    qe = np.zeros(ne)
    foot_z = float(np.array(m.floating.feet(qe)[0])[2, 0])
    qe[nt - 1] = -foot_z + 0.02
    X0 = np.concatenate([qe, np.zeros(ne + 4)])
    states, mon = sim.integrate(X0, 2.0)

    def stored(X):
        T, V = (float(a) for a in m.floating.energy(X[:ne], X[ne:2 * ne]))
        joints = m.input_matrix.T @ X[nt:ne]
        feet = np.array([float(np.array(p)[2, 0]) for p in m.floating.feet(X[:ne])])
        pen = np.maximum(0, -feet)
        return T + V + 0.5 * kp * joints @ joints + np.sum(c.stiffness * pen ** (c.exponent + 1) / (c.exponent + 1))

    E = np.array([stored(states[:, k]) for k in range(0, states.shape[1], 5)])
    assert np.all(np.diff(E) < 1e-3)  # passive: no energy created (to integration tolerance)
    assert E[-1] < E[0] - 0.9 * m.total_mass * m.spec.gravity * 0.02  # the fall's energy is gone
    np.testing.assert_allclose(mon[:2, -1], sim.weight / 2, rtol=1e-4)
    expected = (sim.weight / 2 / c.stiffness) ** (1 / c.exponent)
    assert mon[3, -1] == pytest.approx(expected, rel=1e-3) and 0.5e-3 < expected < 5e-3
    assert np.abs(states[ne:2 * ne, -1]).max() < 1e-6


def test_stabilized_planar_design_walks_on_compliant_ground(study, orbit, robust_design):
    sim = CompliantSimulator(study.model, orbit, study.layout, robust_design.xi)
    r = sim.run(steps=24, keep_trajectories=True)
    assert not r.fell and r.steps == 24, r.reason
    # double support lasts: both feet loaded for several control periods after each switch
    assert 0.5e-3 < r.extras["max_penetration"] < 1e-2
    # it stays near the rigid orbit: mid-stance samples within 0.6 of the rigid mid-stance
    # state (measured: 0.03–0.45; compliance, double support and an occasional swing-foot
    # scuff move it), and every step takes a plausible time
    assert len(r.samples) == 12 and r.distances.max() < 0.6
    durations = [t[-1] - t[0] for t in r.times[1:]]
    assert all(0.5 * orbit.T < d < 1.5 * orbit.T for d in durations)


def test_simulate_cli_compliant(cache, tmp_path, robust_design, study):
    import yaml

    from bipedctl.control.layout import controller_yaml

    ctrl = tmp_path / "controller.yaml"
    ctrl.write_text(controller_yaml(study.layout, robust_design.xi))
    contact = tmp_path / "contact.yaml"
    contact.write_text(yaml.safe_dump({"stiffness": 2.0e7, "switch_force": 0.3}))
    out = tmp_path / "sim"
    res = runner.invoke(app, ["simulate", str(STUDY), "--controller", str(ctrl), "--model", "compliant",
                              "--contact", str(contact), "--steps", "6", "--out", str(out)])
    assert res.exit_code == 0, res.output
    s = json.loads((out / "summary.json").read_text())
    assert s["contact"]["stiffness"] == 2.0e7 and s["controller"]["steps_completed"] == 6
    assert 0.3 < s["controller"]["contact"]["max_penetration_mm"] < 10
    for bad, key in (("mu_coulomb: 0.9\nmu_static: 0.8\n", "mu_coulomb"), ("stifness: 1\n", "stifness"),
                     ("stiffness: -1\n", "stiffness")):
        contact.write_text(bad)
        o = tmp_path / "bad"
        res = runner.invoke(app, ["simulate", str(STUDY), "--controller", str(ctrl), "--model", "compliant",
                                  "--contact", str(contact), "--out", str(o)])
        assert res.exit_code == 2 and key in res.output and "Traceback" not in res.output
        assert not o.exists()


def test_a_collapsing_robot_ends_the_run_with_hip_too_low(study, orbit):
    """Joints held by a weak spring (kp 1 N m/rad): the robot folds, and the run ends as a
    fall at the hip-height limit (0.8 × the orbit's lowest hip), not at an integrator failure."""
    law = posture_law(study.model, orbit.x_star[: study.model.n], 1.0, 0.1)
    sim = CompliantSimulator(study.model, orbit, study.layout, study.layout.xi0, laws={"R": law, "L": law})
    r = sim.run(steps=4)
    assert r.fell and r.reason == "fell: hip too low" and r.steps <= 1  # 1: the touchdown at t = 0
    assert 0.6 < sim.min_hip_height < 0.8


def test_a_robot_whipped_by_its_motors_ends_the_run_as_diverged(study, orbit):
    """Constant full torque on every motor spins the legs up: the run ends when a joint rate
    passes RATE_FACTOR × the orbit's largest, in the first step, long before CVODES would have
    to give up on the flailing state (which once cost minutes and read as an integrator failure)."""
    import casadi as cs

    from bipedctl.sim.switching import DIVERGED, rate_limit

    m = study.model
    x = cs.MX.sym("x", 2 * m.n)
    law = cs.Function("whip", [x], [cs.DM.ones(len(m.actuators)) * 3 * m.total_mass * m.spec.gravity])
    sim = CompliantSimulator(m, orbit, study.layout, study.layout.xi0, laws={"R": law, "L": law})
    r = sim.run(steps=4, keep_trajectories=True)
    assert r.fell and r.reason == DIVERGED and r.steps <= 1
    rates = np.abs(np.hstack(r.states)[m.n:]).max(axis=0)
    assert rates[-1] > rate_limit(orbit) and rates[:-1].max() <= rate_limit(orbit)


def test_next_touchdown_is_one_stride_of_the_compliant_return_map(study, orbit, robust_design):
    """From x* the compliant stride lands near x* again (the ground's own cycle is close to
    the rigid orbit for a stable design), on the touchdown section: the left foot point at
    ground level; the strides interface returns the same."""
    from bipedctl.sim.compliant import CompliantStrides

    sim = CompliantSimulator(study.model, orbit, study.layout, robust_design.xi)
    y = sim.next_touchdown(orbit.x_star)
    n = study.model.n
    assert y is not None and 0 < np.linalg.norm(y - orbit.x_star) < 0.3  # 0.23 (rates of 5 rad/s)
    qe, _ = study.model.pinned("R").base(y[:n], y[n:])
    left = float(np.array(study.model.floating.feet(qe)[1])[2, 0])
    right = float(np.array(study.model.floating.feet(qe)[0])[2, 0])
    assert abs(left - right) < 5e-3  # both feet at ground level, up to the stance foot's penetration
    pool = CompliantStrides(study.model, orbit, study.layout, sim.contact)
    (y2,) = pool(robust_design.xi, [orbit.x_star])
    np.testing.assert_allclose(y2, y, atol=1e-9)
    from bipedctl.sim.strides import ParallelStrides

    procs = ParallelStrides(study.model, orbit, study.layout, sim.contact)
    try:  # the process pool: the same strides, in the order given
        y3 = procs(robust_design.xi, [orbit.x_star, y])
    finally:
        procs.close()
    np.testing.assert_allclose(y3[0], y, atol=1e-9)
    np.testing.assert_allclose(y3[1], sim.next_touchdown(y), atol=1e-9)


def test_the_compliant_stride_map_is_continuous_for_finite_differences(study, orbit, planar_plant):
    """The stance switch is placed where the swing foot's force crosses the threshold, not on
    the control grid. On the grid, P(x* + s v) jumped by 3.5× its typical increment wherever
    the switch moved to the next grid point, and central differences at steps 1e-3 and 3e-4
    gave slopes 85 and 157; now the increments are even and the slopes agree."""
    sim = CompliantSimulator(study.model, orbit, study.layout, study.layout.xi0)
    n = study.model.n
    v = np.zeros(2 * n)
    v[n:] = np.random.default_rng(1).normal(size=n)
    v /= np.linalg.norm(v)

    def chart(s):
        return planar_plant.chart_coordinates(sim.next_touchdown(orbit.x_star + s * v) - orbit.x_star)

    ys = np.array([chart(s) for s in np.linspace(-1e-3, 1e-3, 11)])
    inc = np.linalg.norm(np.diff(ys, axis=0), axis=1)
    assert inc.max() < 2 * np.median(inc)
    slopes = [np.linalg.norm(chart(h) - chart(-h)) / (2 * h) for h in (1e-3, 3e-4)]
    assert slopes[0] == pytest.approx(slopes[1], rel=0.15)


def test_cycle_shift_predicts_where_the_compliant_cycle_sits(study, orbit, planar_plant, robust_design):
    """The one-stride mismatch r from x* and (I − A)⁻¹ r, the fixed-point shift it predicts
    to first order, against the fixed point the measured plant finds on compliant ground."""
    from bipedctl.poincare.measured import cycle_shift
    from bipedctl.sim.compliant import CompliantStrides

    # the early switch (at 20% of the weight, the default before session 25) keeps the cycle
    # near x*, where the first-order prediction holds (at 0.5: 0.207 predicted, 0.136 measured)
    pool = CompliantStrides(study.model, orbit, study.layout, ContactSpec(switch_force=0.2))
    planar_plant.balanced_chart()
    c = cycle_shift(planar_plant, pool, robust_design.xi)
    meas = c["measured"]
    assert c["mismatch"] > 0 and meas["residual"] < 1e-3
    assert c["predicted_shift"] == pytest.approx(meas["distance"], rel=0.3)
    assert c["shift_cosine"] > 0.9
