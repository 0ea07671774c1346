"""Design across models: the stacked plant (one ξ, one margin for several stride maps), the
dominant-mode reduction that keeps it small, and the measured plant's chart conventions
checked on a simulator whose answer is known (the rigid production map itself)."""

import numpy as np
import pytest

from bipedctl.bmi import design_exp, h2_norm, spectral_radius
from bipedctl.bmi.plants import MatrixPlant, StackedPlant, block_diagonal
from bipedctl.poincare.measured import MeasuredPlant, dominant_part
from bipedctl.poincare.stride import FlowDiverged


def _pair(seed=0):
    a = MatrixPlant.random(6, 12, rho=1.3, seed=seed)
    b = MatrixPlant.random(5, 12, rho=1.1, seed=seed + 1)
    return a, b


def test_stacked_plant_is_block_diagonal(rng):
    a, b = _pair()
    st = StackedPlant([a, b], ["a", "b"])
    xi = 0.1 * rng.normal(size=12)
    la, lb, ls = a(xi), b(xi), st(xi)
    assert spectral_radius(ls.A) == pytest.approx(max(spectral_radius(la.A), spectral_radius(lb.A)), rel=1e-12)
    np.testing.assert_array_equal(ls.dA[:, :6, :6], la.dA)
    np.testing.assert_array_equal(ls.dA[:, 6:, 6:], lb.dA)
    assert not ls.dA[:, :6, 6:].any() and not ls.B[:6, la.B.shape[1]:].any()
    small = StackedPlant([MatrixPlant.random(6, 12, rho=0.8, seed=5), MatrixPlant.random(5, 12, rho=0.7, seed=6)],
                         ["a", "b"])
    ls, parts = small(xi), small.models(xi)
    assert h2_norm(ls.A, ls.B, ls.C) ** 2 == pytest.approx(sum(h2_norm(p.A, p.B, p.C) ** 2 for p in parts), rel=1e-9)
    assert block_diagonal([np.ones((2, 3, 3)), np.ones((2, 1, 2))]).shape == (2, 4, 5)


def test_exp_design_on_a_stack_stabilizes_every_model():
    """One ξ for two unstable models: the design ends below the target for both."""
    a, b = _pair(3)
    st = StackedPlant([a, b], ["a", "b"])
    res = design_exp(st, np.zeros(12), w=1.0, max_iter=15, target_rho=0.9)
    assert res.status == "converged", res.reason
    assert all(spectral_radius(m.A) < 0.9 for m in st.models(res.xi))


def test_dominant_part_keeps_the_dominant_eigenvalues_and_their_first_order_motion(rng):
    lin = MatrixPlant.random(17, 10, rho=1.5, seed=3)(np.zeros(10))
    red = dominant_part(lin, 5)  # the 5th is one of a complex pair: 6 are kept, or 5 if real
    full = sorted(np.linalg.eigvals(lin.A), key=lambda z: -abs(z))[: red.n]
    np.testing.assert_allclose(sorted(np.abs(np.linalg.eigvals(red.A))), sorted(np.abs(full)), rtol=1e-10)
    d, t = rng.normal(size=10), 1e-5
    moved = sorted(np.linalg.eigvals(lin.A_hat(t * d)), key=lambda z: -abs(z))[: red.n]
    pred = sorted(np.linalg.eigvals(red.A_hat(t * d)), key=lambda z: -abs(z))
    # first-order exact: the reduced model's error is O(t²), the motion itself O(t)
    assert np.abs(np.array(moved) - np.array(pred)).max() < 1e-3 * np.abs(np.array(moved) - np.array(full)).max()


def test_measured_plant_recovers_the_rigid_jacobian(planar_plant, study):
    """Fed the rigid production map as its 'simulator', the measured plant finds the rigid
    fixed point (residual ~0) and, by central differences, the rigid A in the same chart."""
    xi = study.layout.xi0
    lin = planar_plant(xi)

    def strides(x_xi, states):
        return [planar_plant.stride(x, x_xi) for x in states]

    mp = MeasuredPlant(planar_plant, strides, step=1e-4, modes=None)
    got = mp(xi)
    assert mp.last.residual < 1e-6 and mp.last.distance < 1e-6
    np.testing.assert_allclose(got.A, lin.A, atol=5e-3 * np.abs(lin.A).max())  # FD truncation: 1.5e-3
    assert spectral_radius(mp(xi).A) == pytest.approx(spectral_radius(lin.A), rel=1e-4)  # cached; FD: 3.5e-5
    red = MeasuredPlant(planar_plant, strides, step=1e-4, modes=2)(xi)
    assert red.n in (2, 3) and spectral_radius(red.A) == pytest.approx(spectral_radius(lin.A), rel=1e-4)


def test_a_map_without_a_reachable_fixed_point_makes_the_model_unusable(planar_plant, study):
    """Strides with noise above the acceptance residual: Newton cannot get below ``accept``,
    and a Jacobian measured off the cycle is not used (NaN, which the BMI rejects)."""
    rng = np.random.default_rng(0)

    def noisy(x_xi, states):
        out = []
        for x in states:
            try:
                out.append(planar_plant.stride(x, x_xi) + 0.05 * rng.normal(size=x.size))
            except FlowDiverged:  # a simulator's fall
                out.append(None)
        return out

    xi = study.layout.xi0
    mp = MeasuredPlant(planar_plant, noisy, step=1e-2, modes=None)
    lin = mp(xi)
    assert mp.report(xi).residual > mp.accept and np.isnan(lin.A).all()
    assert mp.report(xi) is mp.last  # the report behind the cached model, not a re-measurement


def test_a_falling_stride_makes_the_model_unusable(planar_plant, study):
    mp = MeasuredPlant(planar_plant, lambda xi, xs: [None for _ in xs], modes=3)
    lin = mp(study.layout.xi0)
    assert lin.A.shape == (3, 3) and np.isnan(lin.A).all() and mp.last.residual == np.inf


# -- the nonsmooth exp step ------------------------------------------------------------------


def test_nonsmooth_step_gradient_matches_finite_differences(rng):
    from bipedctl.bmi.nonsmooth import radius_and_gradient

    lin = MatrixPlant.random(9, 14, rho=1.4, seed=2)(np.zeros(14))
    z = 0.05 * rng.normal(size=14)
    _, g = radius_and_gradient(lin, z)
    h = 1e-6
    fd = np.array([(radius_and_gradient(lin, z + h * e)[0] - radius_and_gradient(lin, z - h * e)[0]) / (2 * h)
                   for e in np.eye(14)])
    np.testing.assert_allclose(g, fd, atol=1e-7 * max(1, np.abs(g).max()))


@pytest.mark.parametrize("a, da, w", [(1.7, 0.8, 0.1), (1.2, -2.0, 5.0), (0.9, 0.3, 1.0)])
def test_nonsmooth_step_reproduces_theorem_1(a, da, w):
    """n = 1: the global step (41) Δξ = −w a a′ / (w a′² + 1)."""
    from bipedctl.bmi import theorem1_step
    from bipedctl.bmi.linear import Linearization
    from bipedctl.bmi.nonsmooth import NonsmoothExpStep

    lin = Linearization(np.array([[a]]), np.ones((1, 1)), np.ones((1, 1)), np.array([[[da]]]), np.zeros((1, 1, 1)))
    step = NonsmoothExpStep(w=w).solve(lin)
    assert step.dxi[0] == pytest.approx(theorem1_step(a, da, w), rel=1e-6, abs=1e-9)
    assert step.rho_hat == pytest.approx(abs(a + da * step.dxi[0]), rel=1e-12)


def test_design_with_nonsmooth_steps_reaches_the_target():
    from bipedctl.bmi.nonsmooth import NonsmoothExpStep

    for seed in range(3):
        p = MatrixPlant.random(17, 78, rho=1.7, seed=seed)
        res = design_exp(p, np.zeros(78), w=5.0, max_iter=30, target_rho=0.65, solver=NonsmoothExpStep(w=5.0))
        assert res.status == "converged" and res.final.spectral_radius < 0.65


# -- H2 with measured mismatch channels ---------------------------------------------------------


def test_matched_channels_and_rounds(planar_plant, study):
    from bipedctl.bmi.iterate import design_h2_rounds
    from bipedctl.poincare.measured import MatchedChannels, touchdown_mismatch

    xi = study.layout.xi0
    # the rigid production map as the 'other model': no mismatch (x* is its fixed point)
    same = touchdown_mismatch(planar_plant, lambda x_xi, xs: [planar_plant.stride(x, x_xi) for x in xs], xi)
    assert np.linalg.norm(same) < 1e-8
    E = np.ones((planar_plant.chart.shape[1], 2))
    mc = MatchedChannels(planar_plant, E)
    lin, base = mc(xi), planar_plant(xi)
    np.testing.assert_array_equal(lin.B[:, -2:], E)
    assert lin.dB.shape == (base.p, base.n, base.B.shape[1] + 2) and not lin.dB[:, :, -2:].any()
    # rounds on a stable random family: update() runs before every round and once at the end
    plant = MatrixPlant.random(6, 8, rho=0.8, seed=1)
    calls = []
    res, log = design_h2_rounds(plant, np.zeros(8), rounds=2, max_iter=2, w=0.5,
                                update=lambda x: calls.append(x.copy()) or {"k": len(calls)})
    assert len(log) == len(calls) == 3 and res.ok
    assert len(res.iterations) <= 4 and np.allclose(calls[-1], res.xi)


@pytest.mark.parametrize("extra, key", [
    ("h2: {matched_channels: true}\n", "h2.matched_channels"),
    ("exp: {across_models: true}\n", "exp.across_models"),
    ("h2: {across_models: true}\n", "h2.across_models"),
    ("design_models:\n  - {name: a, model: mujoco, contact: {time_constnt: 0.004}}\n",
     "design_models[0].contact.time_constnt"),
    ("design_models:\n  - {name: a, model: mujoco}\n  - {name: a, model: mujoco}\n", "duplicate model name"),
    ("design_models:\n  - {name: a, model: soft}\n", "design_models[0].model"),
    ("design_models:\n  - {name: a, model: rigid, contact: {foot_radius: 0.01}}\n", "design_models[0].contact"),
    ("design_models:\n  - {name: a, model: mujoco, fd_axes: chart}\n", "design_models[0].fd_axes"),
    ("h2: {barrier: -1.0}\n", "h2.barrier: Input should be greater than or equal to 0"),
    ("design_models:\n  - {name: a, model: rigid, mass_error: -0.1}\n", "design_models[0].mass_error"),
    ("design_models:\n  - {name: a, model: rigid, mass_error: 1.0}\n", "design_models[0].mass_error"),
    ("design_models:\n  - {name: a, model: rigid, seed: -1}\n", "design_models[0].seed"),
    ("design_models:\n  - {name: a, model: rigid, newton: 0}\n", "design_models[0].newton"),
])
def test_bad_design_models_exit_2_and_write_nothing(tmp_path, extra, key):
    from typer.testing import CliRunner

    from bipedctl.cli.main import app
    from bipedctl.config.loader import config_path

    study = tmp_path / "study.yaml"
    study.write_text(f"name: s\nrobot: {config_path('robots', 'biped2d')}\n"
                     f"gait: {config_path('gaits', 'biped2d-0.6')}\n"
                     f"controller: {config_path('controllers', 'biped2d')}\n{extra}")
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["design", "exp", str(study), "--out", str(out)])
    assert res.exit_code == 2 and key in res.output, res.output
    assert "Traceback" not in res.output and not out.exists()


def test_design_exp_with_nonsmooth_steps_through_the_cli(tmp_path, orbit):
    """The planar study with ``--step nonsmooth``: converged, every step BFGS's."""
    import json

    from typer.testing import CliRunner

    from bipedctl.cli.main import app
    from bipedctl.config.loader import config_path

    out = tmp_path / "d"
    res = CliRunner().invoke(app, ["design", "exp", str(config_path("studies", "biped2d-exp")), "--step", "nonsmooth",
                                   "--out", str(out)])
    assert res.exit_code == 0, res.output
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "converged" and rep["final"]["spectral_radius"] < rep["settings"]["target_rho"]
    assert all(r["solver_status"].startswith("BFGS") for r in rep["iterations"])


# -- the rigid map measured at the walk's scale -----------------------------------------------


def test_rigid_design_model_measures_the_rigid_map(planar_plant, study, orbit, planar_design):
    """The adaptive rigid simulator as a design model: at an FD step of 1e-4 its measured A is
    the production map's (chart conventions, fixed point at x*); at the walk's scale (1e-2)
    it is the map's secant, finite and contracting for a design with ρ 0.4."""
    from bipedctl.sim.strides import ParallelStrides

    xi = planar_design(0.4, 15).xi
    lin = planar_plant(xi)
    pool = ParallelStrides(study.model, orbit, study.layout, None, workers=1)
    try:
        small = MeasuredPlant(planar_plant, pool, step=1e-4, modes=None)
        got = small(xi)
        assert small.last.residual < 1e-6 and small.last.distance < 1e-5
        np.testing.assert_allclose(got.A, lin.A, atol=1e-3 * np.abs(lin.A).max())  # RK4 grid vs adaptive
        wide = MeasuredPlant(planar_plant, pool, step=1e-2, modes=None)(xi)
        assert np.all(np.isfinite(wide.A)) and spectral_radius(wide.A) < 1
        assert not np.allclose(wide.A, got.A, atol=1e-4 * np.abs(lin.A).max())  # the map bends at that scale
        # along the section's physical axes (orthonormal for ‖(δq, τ δq̇)‖, in S) the same
        # Jacobian comes back, expressed in the balanced chart
        tau, n = 0.3, study.model.n
        V = planar_plant.physical_directions(tau)
        w = np.concatenate([np.ones(n), np.full(n, tau)])[:, None]
        np.testing.assert_allclose((w * V).T @ (w * V), np.eye(V.shape[1]), atol=1e-12)
        U = planar_plant.balanced_chart()[0]
        np.testing.assert_allclose(U @ (U.T @ V), V, atol=1e-12)
        phys = MeasuredPlant(planar_plant, pool, step=1e-4, modes=None, directions=V)(xi)
        # rate steps along the physical axes are 1/τ ≈ 3.3× the chart's: central differences
        # err ~10× more (a wrong chart convention errs by O(1))
        np.testing.assert_allclose(phys.A, lin.A, atol=2e-3 * np.abs(lin.A).max())
    finally:
        pool.close()


@pytest.mark.parametrize("model, axes, physical", [
    ("rigid", None, True), ("compliant", None, False), ("mujoco", "physical", True), ("rigid", "balanced", False),
])
def test_design_models_measure_along_their_fd_axes(planar_plant, study, model, axes, physical):
    """Physical axes by default for the rigid map at the walk's scale, the balanced chart
    (None) for the soft models; ``fd_axes`` chooses either for any model."""
    from bipedctl.config.study import DesignModel
    from bipedctl.model.legs import RobotScale

    m = DesignModel(name="m", model=model, fd_axes=axes)
    got = study.fd_directions(m, planar_plant)
    if not physical:
        assert got is None
    else:
        np.testing.assert_array_equal(got, planar_plant.physical_directions(RobotScale.of(study.model.spec).time))


def test_a_design_whose_start_is_not_finite_stops_with_a_reason(planar_plant, study):
    falling = MeasuredPlant(planar_plant, lambda xi, xs: [None for _ in xs], modes=3)
    res = design_exp(StackedPlant([planar_plant, falling], ["rigid", "fell"]), study.layout.xi0, max_iter=3)
    assert res.status == "not_converged" and "not finite" in res.reason and not res.iterations


def test_exp_design_follows_a_model_whose_size_changes():
    """A stacked plant's measured models keep k or k + 1 dominant modes: a plant whose A grows
    by a decoupled mode at some ξ still gets a step solver of its own size."""
    base, sizes = MatrixPlant.random(5, 8, rho=1.3, seed=1), set()

    class Growing:
        free = base.free

        def __call__(self, xi):
            lin = base(xi)
            if xi[0] < -0.1:  # the design path crosses it (ξ_0 ends at −0.54)
                nd = lin.B.shape[1]
                lin = type(lin)(block_diagonal([lin.A, np.zeros((1, 1))]), np.vstack([lin.B, np.zeros((1, nd))]),
                                np.hstack([lin.C, np.zeros((lin.C.shape[0], 1))]),
                                block_diagonal([lin.dA, np.zeros((lin.p, 1, 1))]),
                                np.concatenate([lin.dB, np.zeros((lin.p, 1, nd))], axis=1))
            sizes.add(lin.n)
            return lin

    res = design_exp(Growing(), np.zeros(8), w=1.0, max_iter=15, target_rho=0.9)
    assert res.status == "converged", res.reason
    assert sizes == {5, 6}


def test_h2_design_on_a_stack_lowers_the_sum_and_keeps_every_model_stable():
    """h2.across_models: BFGS on the stacked plant's H2² (the models' sum) under ρ < max_rho,
    which then holds for every model."""
    from bipedctl.bmi.direct import design_direct

    st = StackedPlant([MatrixPlant.random(6, 12, rho=0.6, seed=5), MatrixPlant.random(5, 12, rho=0.7, seed=6)],
                      ["a", "b"])
    res, cert = design_direct(st, np.zeros(12), "h2", max_iter=40, max_rho=0.8)
    before, after = st.models(np.zeros(12)), st.models(res.xi)
    total = [sum(h2_norm(m.A, m.B, m.C) ** 2 for m in ms) for ms in (before, after)]
    assert total[1] < 0.9 * total[0] and cert["h2_squared"] == pytest.approx(total[1], rel=1e-9)
    assert all(spectral_radius(m.A) < 0.8 for m in after)


def test_a_stacked_design_from_a_falling_start_ends_with_its_reason(tmp_path):
    """The planar ξ⁰ (ρ 15.7) falls from x* ± 0.05 rad: the walk-scale model is not finite
    there, and the design says so (exit 1, no traceback) instead of failing in the step."""
    from typer.testing import CliRunner

    from bipedctl.cli.main import app
    from bipedctl.config.loader import config_path

    study = tmp_path / "study.yaml"
    study.write_text(f"name: s\nrobot: {config_path('robots', 'biped2d')}\n"
                     f"gait: {config_path('gaits', 'biped2d-0.6')}\n"
                     f"controller: {config_path('controllers', 'biped2d')}\n"
                     "exp: {across_models: true}\n"
                     "design_models:\n  - {name: walk, model: rigid, fd_step: 0.05}\n")
    res = CliRunner().invoke(app, ["design", "exp", str(study), "--out", str(tmp_path / "d")])
    assert res.exit_code == 1 and "not finite" in res.output, res.output
    assert "Traceback" not in res.output


def test_a_cycle_beyond_the_first_search_is_found_where_the_walk_settles(planar_plant, study):
    """A contracting map (x ↦ x_c + (x − x_c)/2) whose cycle x_c sits 0.05 from x* in the chart:
    with the Newton search off, the search from x* leaves a residual of 0.025, above
    ``accept``, and the model stays unusable; walking ``settle`` strides first lands on the
    cycle, where the measured model is the map's own Jacobian (ρ 1/2)."""
    xi = study.layout.xi0
    U, d, _ = planar_plant.balanced_chart()
    x_c = planar_plant.x_star + 0.05 * U[:, 0] * d[0]

    def strides(x_xi, states):
        return [x_c + 0.5 * (x - x_c) for x in states]

    off = MeasuredPlant(planar_plant, strides, step=1e-4, modes=None, newton=0, settle=0)
    assert np.isnan(off(xi).A).all() and off.last.residual > off.accept, off.last
    mp = MeasuredPlant(planar_plant, strides, step=1e-4, modes=None, newton=0, settle=40)
    got = mp(xi)
    assert mp.last.residual < 1e-9 and mp.last.distance == pytest.approx(0.05, rel=1e-6), mp.last
    np.testing.assert_allclose(got.A, 0.5 * np.eye(got.n), atol=1e-8)
    assert np.abs(mp.fixed_point - x_c).max() < 1e-10


def test_the_secant_update_learns_the_measured_sensitivity_along_the_step(planar_plant, study, rng):
    """A 'simulator' whose map moves twice as fast in ξ as the rigid one (the rigid map at
    ξ⁰ + 2(ξ − ξ⁰)). The borrowed rigid sensitivities are then half the truth. After two
    measured models the corrected ones predict the second from the first exactly, match the
    true directional derivative along the step, and are unchanged across it."""
    xi0 = study.layout.xi0
    free = planar_plant.free

    def strides(x_xi, states):
        return [planar_plant.stride(x, xi0 + 2 * (x_xi - xi0)) for x in states]

    mp = MeasuredPlant(planar_plant, strides, step=1e-4, modes=None, secant=True)
    first = mp(xi0)
    np.testing.assert_array_equal(first.dA, planar_plant(xi0).dA)  # nothing learnt yet
    s = np.zeros_like(xi0)
    s[free] = 1e-3 * rng.normal(size=len(free))
    second = mp(xi0 + s)
    E = mp._correction
    # the secant equation, at the first model: A_j(ξ⁰) + Σ s_k (∂A/∂ξ_k + E_k) = A_j(ξ⁰ + s)
    pred = first.A + np.tensordot(s[free], first.dA + E, axes=1)
    np.testing.assert_allclose(pred, second.A, atol=1e-10 * np.abs(second.A).max())
    u = s[free] / np.linalg.norm(s[free])
    rigid_slope = np.tensordot(u, first.dA, axes=1)
    learnt = np.tensordot(u, first.dA + E, axes=1)
    assert np.abs(learnt - 2 * rigid_slope).max() < 0.05 * np.abs(rigid_slope).max()
    t = rng.normal(size=len(free))
    t -= (t @ u) * u  # across the step
    assert np.abs(np.tensordot(t, E, axes=1)).max() < 1e-10 * np.abs(E).max()
    np.testing.assert_allclose(second.dA, planar_plant(xi0 + s).dA + E, rtol=0, atol=1e-12)


def test_a_sample_robot_design_model_walks_the_perturbed_robot_with_the_designs_law(study, orbit):
    """``mass_error`` and ``seed``: the pool's strides are those of the robot perturbed as the
    ±10% cells perturb theirs (that seed's draw), walked by the law built on the study's
    robot; the nominal design model's stride from x* stays on the orbit."""
    from bipedctl.config.study import DesignModel
    from bipedctl.model import build_model
    from bipedctl.model.mismatch import perturbed_robot
    from bipedctl.sim.rigid import RigidSimulator
    from bipedctl.sim.strides import ParallelStrides

    m = DesignModel(name="heavy", model="rigid", mass_error=0.1, seed=7)
    robot = study.design_robot(m)
    want = perturbed_robot(study.model.spec, 0.1, np.random.default_rng(7))
    assert [lk.mass for lk in robot.spec.links] == [lk.mass for lk in want.links] != \
        [lk.mass for lk in study.model.spec.links]
    assert study.design_robot(DesignModel(name="n", model="rigid")) is study.model
    xi = study.layout.xi0
    pool = ParallelStrides(robot, orbit, study.layout, None, workers=1, law_model=study.model)
    nominal = ParallelStrides(study.model, orbit, study.layout, None, workers=1)
    try:
        (y,) = pool(xi, [orbit.x_star])
        (y0,) = nominal(xi, [orbit.x_star])
    finally:
        pool.close()
        nominal.close()
    ref = RigidSimulator(build_model(want), orbit, study.layout, xi, law_model=study.model).next_touchdown(orbit.x_star)
    np.testing.assert_allclose(y, ref, atol=1e-6)
    np.testing.assert_allclose(y0, orbit.x_star, atol=1e-5)
    assert np.abs(y - orbit.x_star).max() > 1e-3
