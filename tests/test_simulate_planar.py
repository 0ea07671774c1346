"""The rigid simulator (nonlinear θ-based law, adaptive RK, event location) as an
independent check of the Poincaré stage and of a design."""

import json

import numpy as np
import pytest
from test_pipeline_planar import STUDY
from typer.testing import CliRunner

from bipedctl.cli.main import app
from bipedctl.poincare import PoincarePlant
from bipedctl.sim import RigidSimulator

runner = CliRunner()


@pytest.fixture(scope="module")
def designed(planar_plant, planar_design):
    return planar_plant, planar_design(0.97, 10)


def test_simulator_stride_jacobian_matches_poincare(study, orbit, designed):
    """A of the discrete map against an independent code path: central differences
    (Richardson-extrapolated over ε = 1e-4, 5e-5) of the event-detecting continuous
    simulation (nonlinear θ-law, DOP853, rtol 1e-12), on the section, at a designed ξ.
    The difference is the production grid's RK4 error, O(h⁴): measured 1.1e-4 relative on
    the 240-step grid and 6.5e-6 on the same orbit refined to 480 steps, tested here."""
    import dataclasses

    from bipedctl.gait.optimize import StepSolution, refine_orbit

    _, res = designed
    right = StepSolution("R", orbit.nodes, orbit.T, orbit.alpha, orbit.c, orbit.theta_range)
    (step,), _, _ = refine_orbit(study.model, [right], 2, mirror=orbit.mirror)
    fine = dataclasses.replace(orbit, nodes=step.nodes, T=step.T)
    plant = PoincarePlant(study.model, fine, study.layout)
    sim = RigidSimulator(study.model, fine, study.layout, res.xi, rtol=1e-12)
    xs, U = fine.x_star, plant.chart
    P = lambda x: sim.run(x0=x, steps=2).samples[-1]  # noqa: E731

    def fd(eps):
        return U.T @ np.column_stack([(P(xs + eps * u) - P(xs - eps * u)) / (2 * eps) for u in U.T])

    D = (4 * fd(5e-5) - fd(1e-4)) / 3
    A = U.T @ plant.full_jacobians(res.xi)[0] @ U
    assert np.abs(D - A).max() < 1e-5 * np.abs(A).max()
    ev = lambda M: np.sort(np.abs(np.linalg.eigvals(M)))[::-1][:3]  # noqa: E731
    np.testing.assert_allclose(ev(D), ev(A), rtol=1e-4)  # eigenvalues of a non-normal A move more


def test_on_orbit_stays_on_orbit(study, orbit, designed):
    _, res = designed
    sim = RigidSimulator(study.model, orbit, study.layout, res.xi)
    r = sim.run(steps=20)
    assert not r.fell and r.steps == 20
    assert r.distances.max() < 1e-4  # the continuous orbit is within the grid's RK4 error


def test_decay_rate_consistent_with_spectral_radius(study, orbit, designed):
    _, res = designed
    sim = RigidSimulator(study.model, orbit, study.layout, res.xi)
    x0 = orbit.x_star.copy()
    x0[study.model.n:] += 1e-3 * np.random.default_rng(0).normal(size=study.model.n)
    r = sim.run(x0=x0, steps=24)
    assert not r.fell
    assert r.decay_rate(skip=3) == pytest.approx(res.final.spectral_radius, abs=0.05)


def test_simulate_cli(cache, tmp_path):
    exp_dir = tmp_path / "exp"
    assert runner.invoke(app, ["design", "exp", str(STUDY), "--out", str(exp_dir)]).exit_code == 0
    out = tmp_path / "sim"
    res = runner.invoke(app, ["simulate", str(STUDY), "--controller", str(exp_dir / "controller.yaml"),
                              "--steps", "6", "--out", str(out)])
    assert res.exit_code == 0, res.output
    s = json.loads((out / "summary.json").read_text())
    assert s["controller"]["steps_completed"] == 6 and not s["controller"]["fell"]
    assert (out / "trajectories.npz").is_file() and (out / "simulation.png").is_file()
    bad = runner.invoke(app, ["simulate", str(STUDY), "--model", "soft", "--out", str(tmp_path / "b")])
    assert bad.exit_code == 2 and not (tmp_path / "b").exists()


def test_simulate_on_stairs_and_footholds(study, designed, tmp_path):
    """--ground-step / --ground-roughness: the CLI walks the rigid simulator's ground profile
    (the same walk as RigidSimulator.run(ground=...) from the same seed), records it in
    summary.json, and rejects out-of-range values and uneven compliant ground (exit 2, no
    output)."""
    from bipedctl.cli.simulate import make_simulator
    from bipedctl.cli.study import Study
    from bipedctl.control.layout import controller_yaml

    ctrl = tmp_path / "controller.yaml"
    ctrl.write_text(controller_yaml(study.layout, designed[1].xi))
    base = ["simulate", str(STUDY), "--controller", str(ctrl), "--steps", "6", "--perturb", "0.001"]
    res = runner.invoke(app, base + ["--ground-step", "0.0005", "--out", str(tmp_path / "up")])
    assert res.exit_code == 0, res.output
    s = json.loads((tmp_path / "up" / "summary.json").read_text())
    assert s["ground"] == {"step": 0.0005, "roughness": 0.0} and s["controller"]["steps_completed"] == 6
    st = Study.open(STUDY, ctrl)
    orbit = st.orbit()
    rng = np.random.default_rng(0)
    x0 = orbit.x_star.copy()
    x0[st.model.n:] += 0.001 * rng.normal(size=st.model.n)
    sim = make_simulator(st, orbit, st.layout.xi0, "rigid", steps=6)
    direct = sim.run(x0, 6, np.zeros((6, st.model.n)), ground=np.full(6, 0.0005))
    walked = np.load(tmp_path / "up" / "trajectories.npz")["samples"]
    np.testing.assert_allclose(walked, direct.samples, atol=1e-9)
    flat = sim.run(x0, 6, np.zeros((6, st.model.n))).samples
    assert np.abs(walked - flat).max() > 1e-4  # the stairs changed the walk
    # footholds: two seeds draw two different profiles
    res = runner.invoke(app, base + ["--ground-roughness", "0.001", "--trials", "2", "--max-fall-rate", "1",
                                     "--out", str(tmp_path / "rough")])
    assert res.exit_code == 0, res.output
    a, b = json.loads((tmp_path / "rough" / "summary.json").read_text())["monte_carlo"]["controller"]["trials"]
    assert a["mean_com_velocity_deviation"] != b["mean_com_velocity_deviation"]
    for bad in (["--ground-step", "0.5"], ["--ground-roughness", "-0.001"],
                ["--model", "compliant", "--ground-step", "0.002"]):
        out = tmp_path / "bad"
        res = runner.invoke(app, base + bad + ["--out", str(out)])
        assert res.exit_code == 2 and not out.exists(), (bad, res.output)
        assert "ground" in res.output and "Traceback" not in res.output


def test_monte_carlo_runs_every_controller_on_the_same_seeds(cache, tmp_path):
    """--trials K --compare F: both controllers, the same K seeds; the same controller twice
    gives identical trials, and different seeds give different trials."""
    exp_dir = tmp_path / "exp"
    assert runner.invoke(app, ["design", "exp", str(STUDY), "--out", str(exp_dir)]).exit_code == 0
    ctrl, out = str(exp_dir / "controller.yaml"), tmp_path / "mc"
    res = runner.invoke(app, ["simulate", str(STUDY), "--controller", ctrl, "--compare", ctrl, "--steps", "4",
                              "--perturb", "0.001", "--disturbance", "0.001", "--trials", "2", "--out", str(out)])
    assert res.exit_code == 0, res.output
    mc = json.loads((out / "summary.json").read_text())["monte_carlo"]
    assert set(mc) == {"controller", "compare"} and mc["controller"] == mc["compare"]
    a, b = mc["controller"]["trials"]
    assert (a["seed"], b["seed"]) == (0, 1) and a["mean_com_velocity_deviation"] != b["mean_com_velocity_deviation"]
    assert 0 <= mc["controller"]["fall_rate"] <= 1 and mc["controller"]["mean_steps"] <= 4
    assert mc["controller"]["mean_com_velocity_deviation"] == pytest.approx(
        (a["mean_com_velocity_deviation"] + b["mean_com_velocity_deviation"]) / 2)
    assert mc["controller"]["max_com_velocity_deviation"] == max(a["max_com_velocity_deviation"],
                                                                 b["max_com_velocity_deviation"])
    # --max-fall-rate decides the exit status of a Monte Carlo run: kicks of 3 rad/s fell every walk
    args = ["simulate", str(STUDY), "--controller", ctrl, "--steps", "4", "--perturb", "3", "--trials", "2"]
    res = runner.invoke(app, args + ["--out", str(tmp_path / "f0")])
    assert res.exit_code == 1, res.output
    assert json.loads((tmp_path / "f0" / "summary.json").read_text())["monte_carlo"]["controller"]["fall_rate"] == 1
    assert runner.invoke(app, args + ["--max-fall-rate", "1", "--out", str(tmp_path / "f1")]).exit_code == 0


def test_h2_design_rejects_disturbances_better_than_exp(study, orbit, designed):
    """Section VII-D in the planar model: under the same random post-impact velocity
    disturbances the H2 design's COM-velocity deviation is smaller than the exp design's.
    (At 1e-3 rad/s per joint; at 1e-2 both designs of this planar gait fall.)"""
    from bipedctl.bmi import design_h2

    plant, exp = designed
    h2 = design_h2(plant, exp.xi, w=0.1, max_iter=3)
    assert h2.final.h2_norm < exp.final.h2_norm
    sims = [RigidSimulator(study.model, orbit, study.layout, xi) for xi in (exp.xi, h2.xi)]
    for seed in range(3):
        d = 1e-3 * np.random.default_rng(seed).normal(size=(20, study.model.n))
        r_exp, r_h2 = (s.run(steps=20, disturbances=d) for s in sims)
        assert not r_exp.fell and not r_h2.fell
        assert r_h2.com_velocity_deviation.mean() < r_exp.com_velocity_deviation.mean()


@pytest.mark.parametrize("kwargs, x_scale, reason", [
    ({"friction": 0.02}, 1.0, "fell: friction cone left"),  # the orbit needs |F_t| / F_n up to ~0.2
    ({}, -0.5, "fell: stance foot lifted in double support"),  # walking backwards: the trailing foot is held
    ({"min_hip_height": 5.0}, 1.0, "fell: hip too low"),
])
def test_falls_end_the_run_cleanly_and_say_why(study, orbit, kwargs, x_scale, reason):
    n = study.model.n
    x0 = orbit.x_star.copy()
    x0[n:] *= x_scale
    r = RigidSimulator(study.model, orbit, study.layout, study.layout.xi0, **kwargs).run(x0, 5)
    assert r.fell and r.reason == reason and r.steps == 0


def test_a_stalled_step_is_a_fall_with_its_reason(study, orbit, designed):
    """A step that needs more dynamics evaluations than ``max_evaluations`` ends the walk with
    its own reason instead of running on (a stiff failing 3D step once ran for 30 minutes)."""
    _, res = designed
    sim = RigidSimulator(study.model, orbit, study.layout, res.xi)
    sim.max_evaluations = 50
    r = sim.run(steps=3)
    assert r.fell and r.steps == 0 and "integrator stalled" in r.reason
    sim.max_evaluations = 200_000
    assert not sim.run(steps=3).fell


def test_decay_rate_ignores_the_error_floor():
    """ρ^k down to a 1e-4 floor, as a converged rigid walk does: the fit recovers ρ; a walk
    that does not converge keeps its whole record."""
    from bipedctl.sim.rigid import SimulationResult

    def result(d):
        return SimulationResult(len(d), False, "completed", np.zeros((len(d), 2)), np.asarray(d), np.zeros(len(d)))

    k = np.arange(50)
    floored = np.maximum(0.01 * 0.6**k, 1e-4) * (1 + 0.1 * np.sin(k))
    assert result(floored).decay_rate(skip=0) == pytest.approx(0.6, abs=0.02)
    naive = np.exp(np.polyfit(k, np.log(floored), 1)[0])
    assert naive > 0.85  # what the old fit over the flat tail reported
    assert result(0.01 * 1.05**k).decay_rate(skip=0) == pytest.approx(1.05, rel=1e-9)
