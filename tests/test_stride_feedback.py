"""Stride feedback (bipedctl/control/stride.py) on the planar orbit: the orbit stays invariant,
the production map's Jacobians and sensitivities stay exact with M in the law, the phase map
is affine in M as the stage's basis says, the simulator's nonlinear law linearizes to the
same map, and the stage's H2 figure is the discrete Lyapunov solution's."""

import numpy as np
import pytest
import yaml
from scipy.linalg import solve_discrete_lyapunov
from typer.testing import CliRunner

from bipedctl.bmi.stride import StrideNoise, StrideProblem, design_stride
from bipedctl.cli.main import app
from bipedctl.cli.study import Study
from bipedctl.config.errors import ConfigError
from bipedctl.control.layout import ControllerLayout, controller_yaml, load_controller
from bipedctl.control.stride import ramp
from bipedctl.poincare import PoincarePlant
from bipedctl.sim.law import PhaseLaw


def random_stride(layout, rng, size=0.05):
    mask = layout.stride_pattern()
    return {s: np.where(mask, size * rng.normal(size=mask.shape), 0.0) for s in ("R", "L")}


@pytest.fixture(scope="module")
def layout(study):
    rng = np.random.default_rng(7)
    return study.layout.with_stride(random_stride(study.layout, rng))


@pytest.fixture(scope="module")
def plant(study, orbit, layout):
    return PoincarePlant(study.model, orbit, layout)


def test_ramp_is_c2_and_goes_from_zero_to_one():
    s = np.linspace(-0.5, 1.5, 2001)
    r, dr = ramp(s)
    assert r[0] == 0 and r[-1] == 1 and np.all(np.diff(r) >= -1e-15)
    np.testing.assert_allclose(np.gradient(r, s), dr, atol=2e-3)


def test_pattern_is_decentralized(study):
    """Each subsystem's error rows read only its own start signals (q_i, q̇_i, ψ_i, ψ̇_i)."""
    lay = study.layout
    mask = lay.stride_pattern()
    for loc in lay.subsystems:
        rows = lay.error_rows(loc)
        assert set(np.flatnonzero(mask[rows].any(axis=0))) == set(lay.signal_columns(loc))
    bad = {"R": np.ones(mask.shape), "L": np.zeros(mask.shape)}
    with pytest.raises(ValueError, match="another subsystem"):
        lay.with_stride(bad)


def test_controller_yaml_round_trip(study, layout, tmp_path):
    path = tmp_path / "controller.yaml"
    path.write_text(controller_yaml(layout, layout.xi0))
    back = ControllerLayout.build(study.model, load_controller(path))
    for s in ("R", "L"):
        np.testing.assert_array_equal(back.stride[s], layout.stride[s])


def test_bad_stride_blocks_are_config_errors(study, tmp_path):
    spec = yaml.safe_load(controller_yaml(study.layout.with_stride(
        {s: np.zeros(study.layout.stride_shape()) for s in ("R", "L")}), study.layout.xi0))
    spec["subsystems"]["human"]["phases"]["R"]["stride"] = [[1.0, 2.0]]
    path = tmp_path / "wrong-shape.yaml"
    path.write_text(yaml.safe_dump(spec))
    with pytest.raises(ConfigError, match="expected shape"):
        ControllerLayout.build(study.model, load_controller(path), str(path))
    spec["stride_feedback"] = False
    path.write_text(yaml.safe_dump(spec))
    with pytest.raises(ConfigError, match="stride_feedback"):
        load_controller(path)


def test_orbit_invariant_and_jacobians_exact(plant, orbit, rng, check_law_option):
    spec = plant.layout.spec
    check_law_option(plant, orbit, rng, ControllerLayout.build(plant.model, spec.model_copy(
        update={"stride_feedback": False, "subsystems": {k: v.model_copy(update={"phases": {}})
                                                         for k, v in spec.subsystems.items()}})))


def test_phase_map_is_affine_in_the_stride_matrix(plant, orbit, study, rng):
    """D(M₁) = D(M₀) + V (M₁ − M₀) S₀, V from the basis at M₀, against the map built with M₁."""
    lay, xi = plant.layout, plant.layout.xi0
    other = lay.with_stride(random_stride(lay, rng))
    moved = PoincarePlant(study.model, orbit, other)
    for s in ("R", "L"):
        ph = plant.phases[s]
        D0 = ph.jacobian(xi, plant.free[:0])[0]
        D1 = moved.phases[s].jacobian(xi, plant.free[:0])[0]
        pred = D0 + ph.stride_basis(xi) @ (other.stride[s] - lay.stride[s]) @ ph.stride_signals()
        assert np.abs(pred - D1).max() < 1e-9 * np.abs(D1).max()


def test_simulator_law_linearizes_to_the_production_map(plant, orbit, study, check_simulator_linearization):
    """The rigid simulator's nonlinear law with stride feedback has the production map's eigenvalues."""
    check_simulator_linearization(plant, orbit, study.model)


def test_a_phase_starts_without_the_stride_torque(study, orbit, layout, rng):
    """s(0) = ṡ(0) = 0: at the phase start the law is the one without stride feedback."""
    plain = study.layout
    for s in ("R", "L"):
        law, ref = PhaseLaw(study.model, orbit, layout, s, layout.xi0), PhaseLaw(study.model, orbit, plain, s,
                                                                                  layout.xi0)
        x0 = orbit.phase(s).nodes[:, 0] + 0.02 * rng.normal(size=2 * study.model.n)
        np.testing.assert_allclose(np.array(law.fn(x0, x0)), np.array(ref.fn(x0, x0)), atol=1e-9)
        x = orbit.phase(s).nodes[:, 40]
        assert np.abs(np.array(law.fn(x, x0)) - np.array(ref.fn(x, x0))).max() > 1e-3


def test_stage_figure_is_the_lyapunov_solution_and_gradients_exact(study, plant, rng):
    noise = StrideNoise()
    prob = StrideProblem(plant, plant.layout.xi0, noise, time_scale=0.3)
    p = prob.start() + 0.05 * rng.normal(size=prob.size)
    cost, grad, rho, grad_rho = prob.evaluate(p)
    # the same figure from scipy's discrete Lyapunov solver on the matrices built by hand
    lay, n = plant.layout, study.model.n
    M = prob.matrices(p)
    ng = len(study.model.global_variable_names)
    H, Q = {}, {}
    for s, state in {"R": plant.x_star, "L": plant.phases["L"].end}.items():
        ph = plant.phases[s]
        D = ph.jacobian(lay.xi0, plant.free[:0])[0] + ph.stride_basis(lay.xi0) @ (M[s] - lay.stride[s]) @ \
            ph.stride_signals()
        J = plant.impact(s, state)[1]
        H[s], G, g = J @ D, J @ ph.stride_basis(lay.xi0) @ M[s], J @ ph.touchdown_shift
        sig = np.diag(np.r_[np.full(n, noise.signals[0] ** 2), np.full(n, noise.signals[1] ** 2),
                            np.full(ng, noise.signals[0] ** 2), np.full(ng, noise.signals[1] ** 2)])
        Q[s] = (np.diag(np.r_[np.full(n, noise.impact[0] ** 2), np.full(n, noise.impact[1] ** 2)])
                + noise.ground ** 2 * np.outer(g, g) + G @ sig @ G.T)
    F = H["R"] @ H["L"]
    Pa = solve_discrete_lyapunov(F, H["R"] @ Q["L"] @ H["R"].T + Q["R"])
    Pb = H["L"] @ Pa @ H["L"].T + Q["L"]
    w = np.r_[np.ones(n), np.full(n, 0.3)]
    assert np.isclose(cost, np.sum(w**2 * (np.diag(Pa) + np.diag(Pb))), rtol=1e-9)
    assert np.isclose(rho, max(abs(np.linalg.eigvals(F))), rtol=1e-9)
    d = 1e-6 * rng.normal(size=prob.size)
    cp, _, rp, _ = prob.evaluate(p + d)
    cm, _, rm, _ = prob.evaluate(p - d)
    assert np.isclose((cp - cm) / 2, grad @ d, rtol=1e-4)
    assert np.isclose((rp - rm) / 2, grad_rho @ d, rtol=1e-4)


def test_stage_lowers_the_figure_within_the_margin(study, orbit, planar_design):
    xi = planar_design(0.8, 10).xi
    zero = study.layout.with_stride({s: np.zeros(study.layout.stride_shape()) for s in ("R", "L")})
    plant = PoincarePlant(study.model, orbit, zero)
    prob = StrideProblem(plant, xi, StrideNoise(), time_scale=0.3)
    res = design_stride(prob, max_rho=0.9, iterations=15)
    assert res.spectral_radius[0] < 0.8 and res.cost[1] < 0.9 * res.cost[0]
    assert res.spectral_radius[1] < 0.9 + 1e-6
    final = PoincarePlant(study.model, orbit, zero.with_stride(res.stride))(xi)
    assert np.isclose(max(abs(np.linalg.eigvals(final.A))), res.spectral_radius[1], rtol=1e-6)


def _designed(tmp_path, planar_design, study):
    """A design folder with the planar exp design (ρ < 0.8) for `design stride --from`."""
    src = tmp_path / "exp"
    src.mkdir()
    res = planar_design(0.8, 10)
    (src / "controller.yaml").write_text(controller_yaml(study.layout, res.xi))
    return src, res


def test_design_stride_cli(tmp_path, planar_design, study):
    """`design stride --from DIR` writes a controller with stride blocks and a report; a
    missing folder is a clear error with exit 2 and no output."""
    src, res = _designed(tmp_path, planar_design, study)
    study_file = str(study.paths["study"])
    out = tmp_path / "stride"
    r = CliRunner().invoke(app, ["design", "stride", study_file, "--from", str(src), "--out", str(out),
                                 "--iterations", "10"])
    assert r.exit_code == 0, r.output
    ctrl = yaml.safe_load((out / "controller.yaml").read_text())
    assert ctrl["stride_feedback"] is True
    assert "stride" in ctrl["subsystems"]["prosthesis"]["phases"]["L"]
    report = yaml.safe_load((out / "report.json").read_text())
    assert report["cost"]["final"] < report["cost"]["initial"]
    bad = tmp_path / "nowhere"
    r = CliRunner().invoke(app, ["design", "stride", study_file, "--from", str(bad), "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "no designed controller" in r.output
    assert not (tmp_path / "x").exists()


def test_a_bad_stride_block_exits_2_before_any_work(study, tmp_path):
    spec = yaml.safe_load(controller_yaml(study.layout.with_stride(
        {s: np.zeros(study.layout.stride_shape()) for s in ("R", "L")}), study.layout.xi0))
    spec["subsystems"]["prosthesis"]["phases"]["L"]["stride"] = [[0.0] * 3]
    src = tmp_path / "bad"
    src.mkdir()
    (src / "controller.yaml").write_text(yaml.safe_dump(spec))
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["design", "stride", str(study.paths["study"]), "--from", str(src),
                                 "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert "subsystems.prosthesis.phases.L.stride" in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_design_stride_adds_the_impact_correction_first(tmp_path, planar_design, study, orbit):
    """`--impact-correction f` designs M for the law with the post-impact correction: the
    written controller carries f, and its production map has the report's ρ; an f outside
    (0, 0.8] is bad input (exit 2, nothing written)."""
    src, res = _designed(tmp_path, planar_design, study)
    study_file = str(study.paths["study"])
    out = tmp_path / "stride"
    r = CliRunner().invoke(app, ["design", "stride", study_file, "--from", str(src), "--out", str(out),
                                 "--iterations", "10", "--impact-correction", "0.1"])
    assert r.exit_code == 0, r.output
    report = yaml.safe_load((out / "report.json").read_text())
    corrected = PoincarePlant(study.model, orbit, study.layout.with_options(impact_correction=0.1))(res.xi)
    assert np.isclose(max(abs(np.linalg.eigvals(corrected.A))), report["spectral_radius"]["initial"], rtol=1e-6)
    written = Study.open(study.paths["study"], out / "controller.yaml")
    assert written.layout.spec.impact_correction == 0.1 and written.layout.spec.stride_feedback
    final = PoincarePlant(written.model, orbit, written.layout)(written.layout.xi0)
    assert np.isclose(max(abs(np.linalg.eigvals(final.A))), report["return_map_spectral_radius"], rtol=1e-6)
    r = CliRunner().invoke(app, ["design", "stride", study_file, "--from", str(src), "--out", str(tmp_path / "x"),
                                 "--impact-correction", "0.9"])
    assert r.exit_code == 2 and "--impact-correction" in r.output
    assert not (tmp_path / "x").exists()


def test_impact_correction_on_a_family_without_output_errors_exits_2(tmp_path):
    """The correction blends output errors: a state-feedback controller cannot take it."""
    from bipedctl.config.loader import config_path

    src = tmp_path / "sf"
    src.mkdir()
    (src / "controller.yaml").write_text(config_path("controllers", "biped2d-state-feedback").read_text())
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["design", "stride", str(config_path("studies", "biped2d-state-feedback")),
                                 "--from", str(src), "--out", str(out), "--impact-correction", "0.1"])
    assert r.exit_code == 2, r.output
    assert "impact_correction" in r.output and "Traceback" not in r.output
    assert not out.exists()
