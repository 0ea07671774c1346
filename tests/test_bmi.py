"""The BMI core on matrix plants: Lemma 1, Theorem 1, the H2 bound against the discrete
Lyapunov solution, and the iteration's stop rules."""

import dataclasses

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov

from bipedctl.bmi import (
    ExpStepSolver,
    H2StepSolver,
    Linearization,
    design_exp,
    design_h2,
    h2_norm,
    spectral_radius,
    theorem1_step,
)
from bipedctl.bmi.linear import peak_gain
from bipedctl.bmi.plants import MatrixPlant


@pytest.mark.parametrize("a,a1,w", [(1.7, 0.8, 0.1), (-1.2, 2.0, 0.5), (0.9, -0.3, 0.05), (2.5, 1.0, 1.0)])
def test_scalar_step_matches_theorem1(a, a1, w):
    lin = Linearization(np.array([[a]]), np.ones((1, 1)), np.ones((1, 1)),
                        np.array([[[a1]]]), np.zeros((1, 1, 1)))
    step = ExpStepSolver(1, 1, w=w, regularization=1e-12, eps=1e-12).solve(lin)
    expected = theorem1_step(a, a1, w)
    assert step.dxi[0] == pytest.approx(expected, abs=1e-5)
    # and the closed form is the minimizer of the true scalar step objective
    f = lambda d: -w * (1 - (a + a1 * d) ** 2) + d**2  # noqa: E731
    assert f(expected) <= min(f(expected + 1e-3), f(expected - 1e-3))


@pytest.fixture(scope="module")
def exp_solver():
    return ExpStepSolver(6, 12, w=0.1)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("rho", [1.3, 0.95])
def test_lemma1_at_the_step_optimum(exp_solver, seed, rho):
    plant = MatrixPlant.random(6, 12, rho=rho, seed=seed, sigma=0.2)
    lin = plant(np.zeros(12))
    step = exp_solver.solve(lin)
    assert step.solver_success, step.solver_status
    # Lemma 1: sqrt(1 - µ*) = ρ(Â(Δξ*)) and η* = ‖Δξ*‖² (up to the δ·trace W bias)
    assert np.sqrt(1 - step.mu) == pytest.approx(spectral_radius(lin.A_hat(step.dxi)), rel=2e-3)
    assert np.sqrt(1 - step.mu) >= spectral_radius(lin.A_hat(step.dxi)) - 1e-9
    assert step.eta == pytest.approx(step.dxi @ step.dxi, rel=1e-4, abs=1e-9)
    # the certificate is a real one: (1-µ)W - ÂWÂᵀ ⪰ 0 (to the solver's tolerance on the
    # equations' scale, ‖W‖) and W ⪰ I
    Ah = lin.A_hat(step.dxi)
    lyap = (1 - step.mu) * step.W - Ah @ step.W @ Ah.T
    assert np.linalg.eigvalsh(lyap)[0] > -1e-7 * np.linalg.norm(step.W, 2)
    assert np.linalg.eigvalsh(step.W)[0] >= 1 - 1e-9
    # the step improves the true step objective over Δξ = 0
    assert step.objective < -0.1 * (1 - spectral_radius(lin.A) ** 2)


def test_paper_step_keeps_the_linearized_model_stable():
    plant = MatrixPlant.random(5, 8, rho=0.97, seed=3, sigma=0.2)
    step = ExpStepSolver(5, 8, w=0.1, mode="paper").solve(plant(np.zeros(8)))
    assert step.mu > 0 and step.rho_hat < 1


@pytest.mark.parametrize("seed", [0, 4])
def test_h2_step_bound_matches_lyapunov(seed):
    plant = MatrixPlant.random(6, 10, rho=0.8, nd=3, nc=2, seed=seed, sigma=0.1)
    lin = plant(np.zeros(10))
    step = H2StepSolver(6, 10, 3, 2, w=0.1).solve(lin)
    assert step.solver_success, step.solver_status
    Ah, Bh = lin.A_hat(step.dxi), lin.B_hat(step.dxi)
    Wc = solve_discrete_lyapunov(Ah, Bh @ Bh.T)
    np.testing.assert_allclose(Ah @ Wc @ Ah.T + Bh @ Bh.T - Wc, 0, atol=1e-9)  # residual
    assert step.mu == pytest.approx(np.trace(lin.C @ Wc @ lin.C.T), rel=1e-6)
    assert step.mu == pytest.approx(h2_norm(Ah, Bh, lin.C) ** 2, rel=1e-6)
    assert step.objective < 0.1 * h2_norm(lin.A, lin.B, lin.C) ** 2


@pytest.mark.parametrize("seed", [0, 4])
def test_h2_step_free_and_bounded_equality_forms_agree(seed):
    """The equality form without the bounds diag(L) ≥ 0 reaches the bounded form's optimum:
    the bounds only pick one of the 2ⁿ factors of the same P, and the equality itself keeps
    Â stable (P ≻ 0 solves it only then)."""
    plant = MatrixPlant.random(6, 10, rho=0.8, nd=3, nc=2, seed=seed, sigma=0.1)
    lin = plant(np.zeros(10))
    solver = H2StepSolver(6, 10, 3, 2, w=0.1)
    free, bounded = (solver._attempt(kind, lin, np.zeros(10), 0.1, 1e-10) for kind in ("free", "bounded"))
    assert free.solver_success and bounded.solver_success
    assert free.rho_hat < 1
    assert free.objective == pytest.approx(bounded.objective, rel=1e-6)
    np.testing.assert_allclose(free.dxi, bounded.dxi, atol=1e-5)


def test_h2_step_cascade_skips_a_solve_no_better_than_the_start():
    """Ipopt can converge to a KKT point above Δξ = 0: such a "solved" attempt must not end
    the cascade (the next form's better solve is the step)."""
    plant = MatrixPlant.random(6, 10, rho=0.8, nd=3, nc=2, seed=0, sigma=0.1)
    lin = plant(np.zeros(10))
    start = 0.1 * h2_norm(lin.A, lin.B, lin.C) ** 2

    class WorseFirst(H2StepSolver):
        def _attempt(self, kind, *args, **kw):
            res = super()._attempt(kind, *args, **kw)
            if kind == "free" and not kw:  # the cold free solve: pretend it stopped above the start
                tried.append(kind)
                return dataclasses.replace(res, objective=2 * start)
            tried.append(kind)
            return res

    tried = []
    step = WorseFirst(6, 10, 3, 2, w=0.1).solve(lin)
    assert tried[:2] == ["free", "bounded"]
    assert step.solver_success and step.objective < start


def test_h2_step_refuses_unstable_start():
    plant = MatrixPlant.random(4, 3, rho=1.2, seed=0)
    with pytest.raises(ValueError, match="stable"):
        H2StepSolver(4, 3, 4, 3).solve(plant(np.zeros(3)))


def test_exp_design_stabilizes_a_nonlinear_family():
    plant = MatrixPlant.random(6, 12, rho=1.25, seed=5, sigma=0.2, quadratic=0.02)
    seen = []
    res = design_exp(plant, np.zeros(12), w=0.1, max_iter=8, on_iteration=lambda r, x: seen.append(r))
    assert res.status == "converged", res.reason
    assert res.final.spectral_radius < 1 <= res.initial.spectral_radius
    assert len(seen) == len(res.iterations) >= 1
    assert res.final.spectral_radius == pytest.approx(spectral_radius(plant(res.xi).A))


def test_exp_design_reports_not_converged_when_it_cannot():
    plant = MatrixPlant.random(5, 2, rho=3.0, seed=1, sigma=1e-3)
    res = design_exp(plant, np.zeros(2), max_iter=2)
    assert res.status == "not_converged" and res.final.spectral_radius > 1


def test_frozen_parameters_do_not_move():
    plant = MatrixPlant.random(5, 8, rho=1.2, seed=2, sigma=0.2)
    plant.free = np.array([1, 3, 5])
    res = design_exp(plant, np.zeros(8), max_iter=3)
    frozen = np.setdiff1d(np.arange(8), plant.free)
    assert np.all(res.xi[frozen] == 0) and np.any(res.xi[plant.free] != 0)


def test_h2_design_reduces_the_norm_and_stays_stable():
    plant = MatrixPlant.random(6, 10, rho=0.85, nd=3, seed=7, sigma=0.1, quadratic=0.01)
    res = design_h2(plant, np.zeros(10), w=0.1, max_iter=3)
    assert res.ok and (res.status == "converged" or res.reason == "maximum iterations (3) reached"), res.reason
    assert res.final.h2_norm < res.initial.h2_norm
    assert res.final.spectral_radius < 1



def test_h2_design_keeps_its_stability_margin():
    """On this family the free H2 iteration raises ρ from 0.70 to 0.88; with max_rho = 0.75
    every accepted iterate stays below 0.75 and the H2 norm still decreases."""
    plant = MatrixPlant.random(6, 10, rho=0.7, nd=3, seed=6, sigma=0.2, quadratic=0.01)
    free = design_h2(plant, np.zeros(10), w=1.0, max_iter=4)
    assert max(r.spectral_radius for r in free.iterations) > 0.8
    kept = design_h2(plant, np.zeros(10), w=1.0, max_iter=4, max_rho=0.75)
    assert kept.iterations and all(r.spectral_radius < 0.75 for r in kept.iterations)
    assert kept.final.h2_norm < kept.initial.h2_norm


@pytest.mark.parametrize("seed", [0, 4])
def test_step_lmis_with_the_step_fixed_against_a_conic_solver(seed):
    """With Δξ fixed at each step's optimum, the remaining problems are LMIs: an independent
    SDP solver (cvxpy + Clarabel) must find the same optima.
    H2: min trace(C P Cᵀ) s.t. P ⪰ ÂPÂᵀ + B̂B̂ᵀ equals the step's µ*.
    exp: the least γ² with γ²W ⪰ ÂWÂᵀ, W ⪰ I (bisection on feasibility) equals 1 − µ*."""
    cp = pytest.importorskip("cvxpy")
    plant = MatrixPlant.random(5, 8, rho=0.8, nd=3, nc=2, seed=seed, sigma=0.1)
    lin = plant(np.zeros(8))
    step = H2StepSolver(5, 8, 3, 2, w=0.1).solve(lin)
    Ah, Bh = lin.A_hat(step.dxi), lin.B_hat(step.dxi)
    P = cp.Variable((5, 5), symmetric=True)
    prob = cp.Problem(cp.Minimize(cp.trace(lin.C @ P @ lin.C.T)), [P - Ah @ P @ Ah.T - Bh @ Bh.T >> 0])
    prob.solve(solver=cp.CLARABEL)
    assert prob.status == "optimal"
    assert step.mu == pytest.approx(prob.value, rel=1e-5)

    unstable = MatrixPlant.random(5, 8, rho=1.3, seed=seed)
    lin = unstable(np.zeros(8))
    step = ExpStepSolver(5, 8, w=1.0).solve(lin)
    Ah = lin.A_hat(step.dxi)

    def feasible(g2: float) -> bool:
        W = cp.Variable((5, 5), symmetric=True)
        pr = cp.Problem(cp.Minimize(0), [W >> np.eye(5), g2 * W - Ah @ W @ Ah.T >> 0])
        try:
            pr.solve(solver=cp.CLARABEL)
        except cp.error.SolverError:  # Clarabel gives up near the boundary: not certified
            return False
        return pr.status == "optimal"

    lo, hi = 0.0, 4.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    # the step's µ* carries the trace regularization's small bias (≈ √δ, see steps.py)
    assert 1 - step.mu == pytest.approx(hi, abs=5e-3)
    assert np.sqrt(hi) == pytest.approx(np.max(np.abs(np.linalg.eigvals(Ah))), abs=2e-3)


def test_w_is_a_parameter_of_the_built_step(exp_solver):
    """One solver, two weights: a larger w buys a larger step for more decrease of ρ̂, and
    each solve's objective is the true step objective for its own w."""
    lin = MatrixPlant.random(6, 12, rho=1.3, seed=0, sigma=0.2)(np.zeros(12))
    small, large = exp_solver.solve(lin, w=0.01), exp_solver.solve(lin, w=1.0)
    assert small.step_norm < large.step_norm and large.rho_hat < small.rho_hat
    for s, w in ((small, 0.01), (large, 1.0)):
        assert s.objective == pytest.approx(-w * (1 - s.rho_hat**2) + s.step_norm**2)


def test_trust_region_shrinks_w_where_the_first_order_model_overshoots():
    """A family whose quadratic part dominates far from ξ = 0: the full-w step is rejected by
    the real model, re-solved with w/10 (recorded as retries) or cut by backtracking, and w
    follows the accepted fraction; the design still converges."""
    from bipedctl.bmi.iterate import _next_w

    plant = MatrixPlant.random(6, 12, rho=1.25, seed=5, sigma=0.2, quadratic=1.0)
    res = design_exp(plant, np.zeros(12), w=5.0, max_iter=20)
    assert res.status == "converged", res.reason
    recs = res.iterations
    assert any(r.retries > 0 or r.step_scale < 1 for r in recs)
    assert all(r.w <= 5.0 for r in recs) and recs[0].w == pytest.approx(5.0 / 10 ** recs[0].retries)
    for prev, nxt in zip(recs[:-1], recs[1:], strict=True):
        assert nxt.w == pytest.approx(_next_w(prev.w, prev.step_scale, 5.0) / 10**nxt.retries)
    assert _next_w(1.0, 1.0, 5.0) == 2.0 and _next_w(4.0, 1.0, 5.0) == 5.0 and _next_w(1.0, 0.25, 5.0) == 0.25
    assert _next_w(1.0, 1 / 32, 5.0) == 0.25  # at most 4x smaller


def test_trust_step_retries_with_a_tenth_of_w():
    """When no fraction (down to 1/32) of the step is accepted by the real model, the step
    is re-solved with w/10; here the model accepts only |ξ| ≤ 0.05 and the step is w."""
    from bipedctl.bmi.iterate import _trust_step
    from bipedctl.bmi.steps import StepResult

    plant = MatrixPlant(np.zeros((1, 1)), np.ones((1, 1, 1)), np.ones((1, 1)), np.zeros((1, 1, 1)),
                        np.ones((1, 1)), np.array([0]))

    def solve(w):
        return StepResult(np.array([w]), 0.0, w * w, np.eye(1), "ok", True, 1, 0.0, 0.0, -1.0)

    trial = _trust_step(solve, lambda s, w: None, plant, np.zeros(1), np.ones(1),
                        lambda ln: abs(ln.A[0, 0]) <= 0.05, 5.0, None)
    assert trial.retries == 1 and trial.w == pytest.approx(0.5) and trial.scale == 0.0625
    assert trial.xi[0] == pytest.approx(0.03125)
    why = _trust_step(solve, lambda s, w: None, plant, np.zeros(1), np.ones(1), lambda ln: False, 5.0, None)
    assert trial.__class__ is not why.__class__ and why.reason is None  # usable steps, none helped


def test_trust_step_tries_a_step_the_linear_model_rejects_on_the_real_model():
    """A step Ipopt left short of improving the linearized model is still backtracked on the
    real model, and accepted when a fraction helps; a non-finite step is never tried."""
    from bipedctl.bmi.iterate import _NoStep, _trust_step
    from bipedctl.bmi.steps import StepResult

    plant = MatrixPlant(np.zeros((1, 1)), np.ones((1, 1, 1)), np.ones((1, 1)), np.zeros((1, 1, 1)),
                        np.ones((1, 1)), np.array([0]))

    def solve(value):
        return StepResult(np.array([value]), 0.0, value**2, np.eye(1), "Maximum_Iterations_Exceeded",
                          False, 300, 0.0, 0.0, 1.0)

    def rejected(s, w):
        return "no improvement of the linearized model"

    trial = _trust_step(solve, rejected, plant, np.zeros(1), np.ones(1),
                        lambda ln: abs(ln.A[0, 0]) <= 0.05, 0.1, None)
    assert not isinstance(trial, _NoStep) and trial.retries == 0 and trial.scale == 0.5
    nan = _trust_step(lambda w: solve(np.nan), rejected, plant, np.zeros(1), np.ones(1),
                      lambda ln: True, 0.1, None)
    assert isinstance(nan, _NoStep) and nan.reason == "no improvement of the linearized model"


def test_backtracking_skips_steps_whose_model_blows_up():
    """A trial point where the real model is not finite (the closed-loop flow diverged) is
    not accepted and does not crash the design: the next fraction is tried."""
    from bipedctl.bmi.iterate import _backtrack

    base = MatrixPlant(np.array([[1.2]]), np.ones((1, 1, 1)), np.ones((1, 1)), np.zeros((1, 1, 1)),
                       np.ones((1, 1)), np.array([0]))

    class BlowsUp:
        free = base.free

        def __call__(self, xi):
            lin = base(xi)
            if abs(xi[0]) > 0.6:
                return Linearization(np.full_like(lin.A, np.nan), lin.B, lin.C, lin.dA, lin.dB)
            return lin

    found = _backtrack(BlowsUp(), np.zeros(1), np.array([-1.0]), lambda ln: spectral_radius(ln.A) < 1.2)
    assert found is not None and found[2] == 0.5 and found[1].A[0, 0] == pytest.approx(0.7)


def test_design_ends_when_the_trust_region_collapses():
    """A design resumed with w below W_FLOOR of the user's w stops with that reason instead
    of solving steps at w ~ 1e-16 (seen on the w = 0.05 3D study: 3.9e-16 by iteration 7)."""
    import bipedctl.bmi.iterate as it

    plant = MatrixPlant.random(4, 3, rho=1.3, seed=0)
    last = it.IterationRecord(1, 1.3, [], np.inf, 0, 0, 0, 1.3, 0, "x", 1, 0, 0, w=1e-7)
    res = it.design_exp(plant, np.zeros(3), w=1.0, max_iter=5, history=[last])
    assert res.status == "not_converged" and "trust region collapsed" in res.reason
    assert len(res.iterations) == 1  # no step was solved
    h2 = it.design_h2(MatrixPlant.random(4, 3, rho=0.8, seed=0), np.zeros(3), w=1.0, max_iter=5,
                      history=[last])
    assert "trust region collapsed" in h2.reason and h2.status == "converged"  # keeps the last design


def test_peak_gain_is_the_largest_power_norm():
    """max_k ‖A^k‖ over the horizon: ρ for a symmetric A (at k = 1), the transient hump of a
    non-normal A with the same spectrum (brute force), never below ρ^k."""
    rng = np.random.default_rng(0)
    S = rng.normal(size=(5, 5))
    A_sym = 0.8 * (S + S.T) / spectral_radius(S + S.T)
    assert peak_gain(A_sym) == (pytest.approx(0.8), 1)
    A = np.array([[0.8, 50.0], [0.0, 0.7]])
    powers = [np.linalg.norm(np.linalg.matrix_power(A, k), 2) for k in range(1, 51)]
    gain, k = peak_gain(A)
    assert gain == pytest.approx(max(powers)) and k == 1 + int(np.argmax(powers)) and k > 1
    assert gain > 10 * spectral_radius(A)


def test_planar_design_is_the_same_with_one_and_two_blas_threads(tmp_path, cache):
    """Reproducibility across thread counts: the planar exp design, run in fresh processes
    with OPENBLAS_NUM_THREADS = 1 and 2, ends at the same ρ and H2 to 1e-9 relative."""
    import json
    import os
    import subprocess
    import sys

    from bipedctl.config.loader import config_path

    out = {}
    for threads in (1, 2):
        env = os.environ | {"OPENBLAS_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads)}
        folder = tmp_path / f"t{threads}"
        subprocess.run([sys.executable, "-m", "bipedctl.cli.main", "design", "exp",
                        str(config_path("studies", "biped2d-exp")), "--out", str(folder)],
                       env=env, check=True, capture_output=True)
        out[threads] = json.loads((folder / "report.json").read_text())["final"]
    assert out[1]["spectral_radius"] == pytest.approx(out[2]["spectral_radius"], rel=1e-9)
    assert out[1]["h2_norm"] == pytest.approx(out[2]["h2_norm"], rel=1e-9)


def _stalling_family(seed: int = 0) -> MatrixPlant:
    """ρ(A0) = 1.7, A_k ~ N(0, 0.1²) dense, a quadratic term (bench/bench_direct.py's families,
    built independently of MatrixPlant.random)."""
    rng = np.random.default_rng(1000 + seed)
    n, p = 8, 20
    A0 = rng.normal(size=(n, n))
    A0 *= 1.7 / np.max(np.abs(np.linalg.eigvals(A0)))
    return MatrixPlant(A0, 0.1 * rng.normal(size=(p, n, n)), 0.3 * rng.normal(size=(n, n)),
                       0.03 * rng.normal(size=(p, n, n)), rng.normal(size=(3, n)), np.arange(p),
                       qA=0.02 * rng.normal(size=(p, n, n)))


def test_the_papers_w_converges_when_the_trust_region_may_grow():
    """w = 0.1 on a family where the fixed weight stalls (ρ 1.07 after 30 steps, target 0.65):
    letting w widen to 100 × 0.1 after full steps reaches the target, each step's Lemma 1
    relation holding to the δ bias."""
    plant = _stalling_family()
    stuck = design_exp(plant, np.zeros(20), w=0.1, max_iter=30, target_rho=0.65)
    assert stuck.status == "not_converged" and stuck.final.spectral_radius > 1
    res = design_exp(plant, np.zeros(20), w=0.1, max_iter=30, target_rho=0.65, w_growth=100)
    assert res.status == "converged" and len(res.iterations) <= 15
    assert max(r.w for r in res.iterations) > 0.1  # it did widen
    for r in res.iterations:
        assert r.solver_status != "Maximum_Iterations_Exceeded"
        if r.mu < 1:
            assert abs(np.sqrt(1 - r.mu) - r.rho_hat) < 5e-2  # Lemma 1, up to the δ·trace W bias


@pytest.mark.parametrize("seed", range(3))
def test_lemma1_certificate_is_checked_where_it_is_well_conditioned(seed):
    """A non-normal Â (eigenvector condition ~1e4, as the 3D steps' 400–5000) at the gap
    1e-7: W has trace ~1e11, and γ²W − ÂWÂᵀ formed from it loses digits (on the 3D default
    its least eigenvalue came out −245); in the eigenvector chart the same inequality reads
    γ²W_D − DW_DDᵀ = γ²I, checked to 1e-7, with W ⪰ I."""
    from scipy.linalg import solve_discrete_lyapunov

    from bipedctl.bmi.theory import lemma1_certificate

    rng = np.random.default_rng(seed)
    n = 17
    U, _, Vt = np.linalg.svd(rng.normal(size=(n, n)))
    T = U @ np.diag(np.logspace(0, -4, n)) @ Vt
    D = np.diag(rng.uniform(0.05, 0.3, size=n))
    D[:2, :2] = 0.42 * np.array([[np.cos(0.9), -np.sin(0.9)], [np.sin(0.9), np.cos(0.9)]])
    A = T @ D @ np.linalg.inv(T)
    c = lemma1_certificate(A)
    gamma2 = 1 - c["mu"]
    assert c["gap"] == pytest.approx(0.42e-7, rel=1e-6)
    assert c["certificate_min_eig"] == pytest.approx(gamma2, rel=1e-7)
    assert c["w_min_eig_minus_1"] >= -1e-12 and c["chart_residual"] < 1e-13
    W = solve_discrete_lyapunov(A / np.sqrt(gamma2), np.eye(n))  # the original chart
    direct = np.linalg.eigvalsh(gamma2 * W - A @ W @ A.T).min()
    assert abs(direct - gamma2) > 100 * abs(c["certificate_min_eig"] - gamma2), direct


@pytest.mark.parametrize("step", ["cholesky", "reduced"])
def test_every_accepted_step_carries_a_tight_lemma1_certificate(step):
    """Each accepted exp step's Â(Δξ*) gets Lemma 1's tight certificate, re-solved with Δξ*
    fixed: √(1 − µ) − ρ(Â) ≤ 1e-6, (1 − µ)W − ÂWÂᵀ ⪰ 0 and W ⪰ I, checked here from the
    returned µ against an independent Lyapunov solve, not only by the report's own figures."""
    from bipedctl.bmi.nonsmooth import ReducedExpStep
    from bipedctl.bmi.theory import lemma1_certificate

    plant = _stalling_family()
    solver = ReducedExpStep() if step == "reduced" else None
    res = design_exp(plant, np.zeros(20), w=5.0, max_iter=12, target_rho=0.65, solver=solver)
    assert res.status == "converged"
    for r in res.iterations:
        c = r.lemma1
        assert 0 < c["gap"] <= 1e-6 and c["certificate_min_eig"] > 0
        assert c["w_min_eig_minus_1"] >= -1e-12 * c["trace_w"]
        gamma = np.sqrt(1 - c["mu"])
        assert gamma - c["gap"] == pytest.approx(r.rho_hat, rel=1e-9)
    # on a matrix with a known radius
    A = np.array([[0.5, 2.0], [0.0, -0.3]])
    c = lemma1_certificate(A)
    W = solve_discrete_lyapunov(A / np.sqrt(1 - c["mu"]), np.eye(2))
    assert np.sqrt(1 - c["mu"]) - 0.5 == pytest.approx(5e-8, rel=1e-6)
    assert np.linalg.eigvalsh((1 - c["mu"]) * W - A @ W @ A.T).min() > 0
