"""Planar pipeline end to end: gait → orbit invariance → exact Poincaré Jacobians and
sensitivities against finite differences → BMI design through the CLI."""

import json

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from bipedctl.cli.main import app
from bipedctl.config.loader import config_path
from bipedctl.poincare import PoincarePlant

runner = CliRunner()
STUDY = config_path("studies", "biped2d-exp")  # the planar fixtures live in conftest.py


@pytest.fixture(scope="module")
def plant(study, orbit):
    return PoincarePlant(study.model, orbit, study.layout)


def test_gait_meets_its_spec(orbit):
    m = orbit.metrics
    assert m["constraint_violation"] < 1e-7 and 0 <= m["fixed_point_residual"] < 1e-9
    assert m["settings"]["landing_velocity"] == pytest.approx(0.02)  # the defaults used, in the report
    # the refinement to the production grid moves T by the coarse grid's RK4 error
    assert m["speed"] == pytest.approx(0.6, rel=1e-4)
    assert m["step_length"] == pytest.approx(0.40, rel=1e-4)
    assert m["min_normal_force"] > 0.2 * 75 * 9.81 * 0.999
    assert m["max_friction_ratio"] < 0.6
    assert np.all(np.diff(orbit.phase("R").theta()) > 0)  # θ strictly monotonic


def test_orbit_invariant_under_random_controllers(plant, orbit, study):
    """P(x*, ξ) = x* within 1e-7 for random output matrices (Assumption 4)."""
    rng = np.random.default_rng(0)
    for _ in range(3):
        xi = study.layout.xi0 + 0.05 * rng.normal(size=study.layout.xi0.shape)
        assert np.abs(plant.stride(orbit.x_star, xi) - orbit.x_star).max() < 1e-7


def test_jacobians_against_finite_differences(plant, orbit, study, check_jacobians):
    rng = np.random.default_rng(1)
    xi = study.layout.xi0 + 0.2 * rng.normal(size=study.layout.xi0.shape)
    check_jacobians(plant, orbit, xi, rng)
    B, xs, eps, n = plant.full_jacobians(xi)[1], orbit.x_star, 1e-6, study.model.n
    B_fd = np.column_stack([(plant.stride(xs, xi, eps * e) - plant.stride(xs, xi, -eps * e)) / (2 * eps)
                            for e in np.eye(n)])
    assert np.abs(B_fd - B).max() / np.abs(B).max() < 1e-5


def test_sensitivity_sum_matches_the_step_recursion(plant, study):
    """∂Φ(T)/∂ξ as the sum Σ_k Λ_k ∂T_k/∂ξ Φ_k of rank-one stage terms (the production path)
    against differentiating the RK4 tangent recursion step by step (the path the post-impact
    correction needs): the same discrete map, so equal to rounding, at a random ξ."""
    rng = np.random.default_rng(3)
    xi = study.layout.xi0 + 0.2 * rng.normal(size=study.layout.xi0.shape)
    for name, ph in plant.phases.items():
        params = [int(k) for k in plant.free if study.layout.entry(int(k)).phase == name]
        entries = [study.layout.entry(k) for k in params]
        acts, cols = np.array([e.row for e in entries]), np.array([e.col for e in entries])
        wq, wv = np.array([e.wq for e in entries]), np.array([e.wv for e in entries])
        J = ph.F0 + ph.G @ ph.feedback(xi)
        Phi_sum, Psi_sum = ph._sandwich_sensitivities(J, acts, cols, wq, wv)
        Phi_rec, Psi_rec = ph._forward_sensitivities(J, np.zeros((0,)), acts, cols, wq, wv)
        assert np.abs(Phi_sum - Phi_rec).max() < 1e-12 * np.abs(Phi_rec).max()
        assert np.abs(Psi_sum - Psi_rec).max() < 1e-10 * np.abs(Psi_rec).max()


def test_design_exp_then_h2_through_the_cli(cache, tmp_path, orbit):
    exp_dir = tmp_path / "exp"
    res = runner.invoke(app, ["design", "exp", str(STUDY), "--out", str(exp_dir)])
    assert res.exit_code == 0, res.output
    rep = json.loads((exp_dir / "report.json").read_text())
    assert rep["status"] == "converged"
    assert rep["final"]["spectral_radius"] < 1 < rep["initial"]["spectral_radius"]
    for key in ("spectral_radius", "h2_norm", "step_norm", "mu", "eta", "solver_status",
                "bmi_seconds", "seconds"):
        assert key in rep["iterations"][0]
    # the designed controller is accepted by analyze and reproduces the final ρ
    an = tmp_path / "an"
    res = runner.invoke(app, ["analyze", str(STUDY), "--controller", str(exp_dir / "controller.yaml"),
                              "--out", str(an)])
    assert res.exit_code == 0, res.output
    rho = json.loads((an / "report.json").read_text())["initial"]["spectral_radius"]
    assert rho == pytest.approx(rep["final"]["spectral_radius"], rel=1e-9)
    an_rep = json.loads((an / "report.json").read_text())
    starts = an_rep["start_phase_sensitivity"]  # both stances, finite, the orbit's foot loaded
    assert [r["stance"] for r in starts] == ["R", "L"]
    assert all(r["normal_force"] > 0 and 0 < r["unloading_phase_error"] < np.inf for r in starts)
    gain = an_rep["peak_gain"]
    assert gain["value"] >= rho ** gain["stride"] and gain["stride"] >= 1
    every = an_rep["all_eigenvalues"]  # all of A's eigenvalues, the first of modulus ρ
    assert len(every) == an_rep["dimension"] and np.hypot(*every[0]) == pytest.approx(rho, rel=1e-9)
    # the fixed-grid RK4 map against the adaptive simulator: one stride from x* differs by the
    # RK4 error (not zero: two integrations), and the continuous loop's fixed point is near x*
    gap = an_rep["map_simulator_gap"]
    assert 1e-10 < gap["one_stride"] < 1e-5 and gap["fixed_point_offset"] < 1e-4
    frag = an_rep["fragility"]  # ξ moved 1% along the worst first-order directions
    assert frag["spectral_radius"] == pytest.approx(rho, rel=1e-9) and len(frag["measured"]) == 4
    assert frag["worst"] >= rho and frag["radius_gradient_norm"] > 0
    margins = an_rep["within_step_margins"]  # both phases: positive sizes, times within the step
    assert [m["stance"] for m in margins] == ["R", "L"]
    for m in margins:
        assert all(v > 0 if not k.endswith("_time") else 0 <= v < orbit.T for k, v in m.items() if k != "stance")
    tol = an_rep["disturbance_tolerance"]  # the d[k] std at which the worst margin's std equals it
    assert tol["sigma"] > 0 and tol["stance"] in ("R", "L") and 0 <= tol["time"] < orbit.T
    assert tol["sigma"] == pytest.approx(1 / np.hypot(tol["propagated"], tol["direct"]), rel=1e-12)
    ctrl = yaml.safe_load((exp_dir / "controller.yaml").read_text())
    assert set(ctrl["subsystems"]) == {"human", "prosthesis"}


def test_step_iterations_reach_every_step(tmp_path):
    """The study's exp.step_iterations and h2.step_iterations are Ipopt's cap in every BMI
    step: at 2 no step can reach the convergence tolerance, and the report says so step by
    step (the H2 design starts from a normally designed exp controller)."""
    study = yaml.safe_load(STUDY.read_text())
    root = STUDY.parent
    for key in ("robot", "gait", "controller"):
        study[key] = str((root / study[key]).resolve())
    capped = study | {"exp": dict(study.get("exp", {})) | {"step_iterations": 2, "max_iter": 2},
                      "h2": dict(study.get("h2", {})) | {"step_iterations": 2, "max_iter": 2, "step": "cholesky"}}
    (tmp_path / "capped.yaml").write_text(yaml.safe_dump(capped))
    runs = [["design", "exp", str(tmp_path / "capped.yaml"), "--out", str(tmp_path / "exp")],
            ["design", "exp", str(STUDY), "--out", str(tmp_path / "stable")],
            ["design", "h2", str(tmp_path / "capped.yaml"), "--from", str(tmp_path / "stable"),
             "--out", str(tmp_path / "h2")]]
    for args in runs:
        res = runner.invoke(app, args)
        assert res.exit_code in (0, 1), res.output
    for out in ("exp", "h2"):
        steps = json.loads((tmp_path / out / "report.json").read_text())["iterations"]
        # (an H2 step at the cap is retried in the slack form, capped the same)
        assert steps and all(r["solver_status"].startswith("Maximum_Iterations_Exceeded")
                             and r["solver_iterations"] == 2 for r in steps), (out, [r["solver_status"] for r in steps])


def test_reduced_exp_steps_through_the_cli(tmp_path):
    """`design exp --step reduced` designs the planar walk with every step solved (its
    gradient zero), and the report records the step solver; a wrong --step is exit 2."""
    res = runner.invoke(app, ["design", "exp", str(STUDY), "--step", "reduced", "--out", str(tmp_path / "r")])
    assert res.exit_code == 0, res.output
    report = json.loads((tmp_path / "r" / "report.json").read_text())
    assert report["settings"]["step"] == "reduced" and report["final"]["spectral_radius"] < 1
    assert report["iterations"] and all(r["solver_status"].startswith("BFGS")
                                        and "not at a minimum" not in r["solver_status"]
                                        for r in report["iterations"])
    res = runner.invoke(app, ["design", "exp", str(STUDY), "--step", "newton", "--out", str(tmp_path / "bad")])
    assert res.exit_code == 2 and "--step" in res.output and not (tmp_path / "bad").exists()


def test_w_growth_widens_the_trust_region_through_the_cli(tmp_path):
    """The study's exp.w_growth reaches the design: from w = 0.01 the recorded w doubles after
    each full step (at w_growth 1 it stays 0.01), and the report lists the setting."""
    study = yaml.safe_load(STUDY.read_text())
    for key in ("robot", "gait", "controller"):
        study[key] = str((STUDY.parent / study[key]).resolve())
    ws = {}
    for g in (1, 50):
        f = tmp_path / f"g{g}.yaml"
        f.write_text(yaml.safe_dump(study | {"exp": dict(study.get("exp", {})) | {"w": 0.01, "w_growth": g,
                                                                                   "max_iter": 3}}))
        res = runner.invoke(app, ["design", "exp", str(f), "--out", str(tmp_path / f"o{g}")])
        assert res.exit_code in (0, 1), res.output
        rep = json.loads((tmp_path / f"o{g}" / "report.json").read_text())
        assert rep["settings"]["w_growth"] == g
        ws[g] = [r["w"] for r in rep["iterations"]]
    assert ws[1] == [0.01] * len(ws[1]) and ws[50][:3] == [0.01, 0.02, 0.04]


def test_bad_study_inputs(tmp_path):
    bad = tmp_path / "study.yaml"
    bad.write_text("name: x\nrobot: r.yaml\ngait: g.yaml\ncontroller: c.yaml\nbogus: 1\n")
    res = runner.invoke(app, ["design", "exp", str(bad), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "bogus" in res.output and "Traceback" not in res.output
    assert not (tmp_path / "o").exists()
    bad.write_text("name: x\nrobot: r.yaml\ngait: g.yaml\ncontroller: c.yaml\noutput: torque\n")
    res = runner.invoke(app, ["design", "exp", str(bad), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "output" in res.output and "Traceback" not in res.output
    assert not (tmp_path / "o").exists()
    gait = tmp_path / "gait.yaml"
    gait.write_text("robot: x.yaml\nspeed: -0.6\nstep_length: 0.4\n")
    res = runner.invoke(app, ["gait", str(gait), "--out", str(tmp_path / "g")])
    assert res.exit_code == 2 and "speed" in res.output and not (tmp_path / "g").exists()


def test_impact_state_disturbances_against_finite_differences(study, orbit, planar_plant):
    """disturbances "impact_states": B = [D_R J_LR D_L, D_R] (every state component after the
    R→L and the L→R impact) against the nonlinear stride with d added there, and ∂B/∂ξ_k
    against central differences in ξ; the velocity columns of the L→R block are the paper's B."""
    from bipedctl.poincare import PoincarePlant

    rng = np.random.default_rng(3)
    plant = PoincarePlant(study.model, orbit, study.layout, disturbances="impact_states")
    xi = study.layout.xi0 + 0.2 * rng.normal(size=study.layout.xi0.shape)
    DP, B, dDP, dB = plant.full_jacobians(xi)
    xs, nx, eps = orbit.x_star, len(orbit.x_star), 1e-6
    assert B.shape == (nx, 2 * nx)
    B_fd = np.column_stack([(plant.stride(xs, xi, eps * e) - plant.stride(xs, xi, -eps * e)) / (2 * eps)
                            for e in np.eye(2 * nx)])
    assert np.abs(B_fd - B).max() / np.abs(B).max() < 1e-5
    np.testing.assert_allclose(B[:, nx + planar_plant.channels], planar_plant.full_jacobians(xi)[1], rtol=1e-12)
    for k in rng.choice(len(plant.free), 4, replace=False):
        e = np.zeros_like(xi)
        e[plant.free[k]] = 1e-5
        Bp, Bm = plant.full_jacobians(xi + e)[1], plant.full_jacobians(xi - e)[1]
        assert np.abs((Bp - Bm) / 2e-5 - dB[k]).max() < 1e-5 * np.abs(dB[k]).max()
    assert plant(xi).B.shape == (plant.chart.shape[1], 2 * nx)


def test_ground_height_disturbances_against_finite_differences(study, orbit):
    """disturbances "ground_height": B = [DP w_R, D_R J_LR w_L] (w = v/(h_x v), the end state's
    shift per metre of a higher touchdown) against the nonlinear stride with the guards
    raised; w against the flow run to a raised guard itself; ∂B/∂ξ_k against central
    differences in ξ (a missing term of either column would fail)."""
    from bipedctl.poincare import PoincarePlant

    rng = np.random.default_rng(4)
    plant = PoincarePlant(study.model, orbit, study.layout, disturbances="ground_height")
    xi = study.layout.xi0 + 0.2 * rng.normal(size=study.layout.xi0.shape)
    DP, B, dDP, dB = plant.full_jacobians(xi)
    P, xs, eps = plant.phases["R"].projection, orbit.x_star, 1e-6
    B_fd = np.column_stack([P @ (plant.stride(xs, xi, eps * e) - plant.stride(xs, xi, -eps * e)) / (2 * eps)
                            for e in np.eye(2)])
    np.testing.assert_allclose(B_fd, P @ B, rtol=1e-5, atol=1e-6 * np.abs(B).max())
    right = plant.phases["R"]
    start = right.phase.nodes[:, 0]
    shift = (right.flow(start, xi, ground=eps)[0] - right.flow(start, xi, ground=-eps)[0]) / (2 * eps)
    np.testing.assert_allclose(shift, right.touchdown_shift, rtol=1e-5, atol=1e-6 * np.abs(shift).max())
    assert shift[1] * right.touchdown_shift[1] > 0  # earlier, not later: the sign of δ/ḣ
    for k in rng.choice(len(plant.free), 4, replace=False):
        e = np.zeros_like(xi)
        e[plant.free[k]] = 1e-5
        Bp, Bm = plant.full_jacobians(xi + e)[1], plant.full_jacobians(xi - e)[1]
        assert np.abs((Bp - Bm) / 2e-5 - dB[k]).max() < 1e-5 * np.abs(dB[k]).max()
    assert plant(xi).B.shape == (plant.chart.shape[1], 2)


def test_rigid_walk_on_stairs_matches_the_map_to_first_order(study, orbit):
    """RigidSimulator.run(ground=…): one stride with the L→R touchdown δ higher ends where the
    map's ground-height column says, to first order in δ; a flat ground is the default."""
    from bipedctl.poincare import PoincarePlant
    from bipedctl.sim import RigidSimulator

    xi = study.layout.xi0
    plant = PoincarePlant(study.model, orbit, study.layout, disturbances="ground_height")
    _, B, _, _ = plant.full_jacobians(xi)
    sim = RigidSimulator(study.model, orbit, study.layout, xi, rtol=1e-10)
    flat = sim.run(steps=2).samples[-1]
    np.testing.assert_array_equal(flat, sim.run(steps=2, ground=np.zeros(2)).samples[-1])
    P = plant.phases["R"].projection
    for delta in (1e-4, -1e-4):
        walked = sim.run(steps=2, ground=np.array([delta, 0.0])).samples[-1]
        predicted = B[:, 1] * delta
        assert np.linalg.norm(P @ (walked - flat) - P @ predicted) < 0.05 * np.linalg.norm(P @ predicted)


def test_state_output_is_the_chart(study, orbit, planar_plant):
    """output "state": C maps the chart s to x − x* itself, and the COM-velocity C of the
    same plant is its C_full times that; A and B do not depend on the output."""
    from bipedctl.poincare import PoincarePlant

    xi = study.layout.xi0
    com, state = planar_plant(xi), PoincarePlant(study.model, orbit, study.layout, output="state")(xi)
    np.testing.assert_allclose(state.C.T @ state.C, np.diag(planar_plant._balance ** 2), atol=1e-12)
    np.testing.assert_allclose(com.C, planar_plant.C_full @ state.C, atol=1e-12)
    np.testing.assert_allclose(state.A, com.A, atol=0)
    U = planar_plant.chart
    A_section = U.T @ planar_plant.full_jacobians(xi)[0] @ U
    np.testing.assert_allclose(planar_plant.in_section_chart(com.A), A_section, atol=1e-12 * np.abs(A_section).max())


def test_feedback_is_decentralized(plant, study):
    """u_i depends only on x_i, θ, θ̇, ψ_i, ψ̇_i: every column of subsystem i's feedback rows
    lies in its own coordinates, the support of θ = c·q, or the support of ψ_i(q)."""
    model, layout = study.model, study.layout
    rng = np.random.default_rng(3)
    xi = layout.xi0 + rng.normal(size=layout.xi0.shape)
    n = model.n
    for ph in plant.phases.values():
        U = ph.feedback(xi)  # (N, 4, m, 2n)
        c_support = set(np.flatnonzero(ph.phase.law.c))
        for name, rs in model.spec.subsystems.items():
            allowed = set(model.index(rs.coordinates)) | c_support
            psi_cols = set()
            for g in rs.global_variables:
                link = next(v.link for v in model.spec.global_variables if v.name == g)
                psi_cols |= _ancestors(model, link)
            allowed |= psi_cols
            rows = [model.actuators.index(a) for a in rs.actuators]
            used = np.flatnonzero(np.abs(U[:, :, rows, :]).max(axis=(0, 1, 2)) > 0)
            used = {j % n for j in used}
            assert used <= allowed, (ph.stance, name, sorted(used - allowed))
            assert used, "feedback must act"


def _ancestors(model, link):
    """Coordinates that move a link's orientation: base rotations and joints up the tree."""
    by = {lk.name: lk for lk in model.spec.links}
    out = set(model.index([r.name for r in model.spec.base.rotation]))
    while by[link].parent is not None:
        out |= set(model.index([j.name for j in by[link].joints]))
        link = by[link].parent
    return out


def test_gait_phasing_must_name_known_coordinates(tmp_path):
    robot = config_path("robots", "biped2d")
    gait = tmp_path / "gait.yaml"
    gait.write_text(f"robot: {robot}\nstep_length: 0.4\nphasing: {{torso_pitch: -1, neck: 1}}\n")
    res = runner.invoke(app, ["gait", str(gait), "--out", str(tmp_path / "g")])
    assert res.exit_code == 2 and "phasing.neck" in res.output and "Traceback" not in res.output
    assert not (tmp_path / "g").exists()


def test_ragged_controller_matrix_is_a_config_error(tmp_path):
    """An H block whose first row is short ends in exit 2 naming the key, not a traceback."""
    ctrl = yaml.safe_load(config_path("controllers", "biped2d").read_text())
    ctrl["subsystems"]["human"]["phases"] = {"R": {"H": [[1.0], [0.0, 1.0, 0.0]]}}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(ctrl))
    res = runner.invoke(app, ["analyze", "--controller", str(tmp_path / "c.yaml"),
                              str(config_path("studies", "biped2d-exp")), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "Traceback" not in res.output, res.output
    assert "subsystems.human.phases.R.H" in res.output and "equal rows" in res.output
    assert not (tmp_path / "o").exists()


def test_reports_are_strict_json(tmp_path):
    from bipedctl.cli.common import write_json

    write_json(tmp_path / "r.json", {"rho": np.inf, "h2": [1.0, np.nan], "ok": np.float64(0.5)})
    text = (tmp_path / "r.json").read_text()
    assert json.loads(text) == {"rho": None, "h2": [1.0, None], "ok": 0.5}


@pytest.mark.parametrize("extra, key, words", [
    ({"speed": 5.0}, "speed", "Froude"),
    ({"speed": 0.05}, "step_length", "outside"),
    ({"step_length": 2.0, "speed": 1.2}, "step_length", "beyond"),
    ({"clearance": 0.6}, "clearance", "half"),
    ({"torque_limit": 1.0}, "torque_limit", "against gravity"),
])
def test_gaits_the_robot_cannot_walk_exit_2_before_any_solve(tmp_path, extra, key, words):
    """Checked in the robot's own units (leg length, √(L/g)) in well under a second."""
    import time

    gait = yaml.safe_load(config_path("gaits", "biped2d-0.6").read_text()) | extra
    gait["robot"] = str(config_path("robots", "biped2d"))
    (tmp_path / "g.yaml").write_text(yaml.safe_dump(gait))
    t0 = time.perf_counter()
    res = runner.invoke(app, ["gait", str(tmp_path / "g.yaml"), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "Traceback" not in res.output, res.output
    assert f"g.yaml: {key}:" in res.output and words in res.output
    assert not (tmp_path / "o").exists() and time.perf_counter() - t0 < 5
