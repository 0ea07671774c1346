"""The BMI steps' numpy derivatives (bipedctl.bmi.derivatives) against CasADi's AD of the
same SX NLP, entry by entry, on random points: the full Hessian, its upper-triangle
pattern as Ipopt receives it, the constraint Jacobian and the constraints themselves."""

import casadi as cs
import numpy as np
import pytest

from bipedctl.bmi import ExpStepSolver, H2StepSolver
from bipedctl.bmi.plants import MatrixPlant
from bipedctl.bmi.steps import _stack_F


def _ad_reference(oracle: cs.Function, xv: np.ndarray, pv: np.ndarray, lf: float, lg: np.ndarray):
    x, p = cs.SX.sym("x", oracle.size1_in(0)), cs.SX.sym("p", oracle.size1_in(1))
    f, g = oracle(x, p)
    lag = lf * f + cs.dot(cs.DM(lg), g)
    fn = cs.Function("ref", [x, p], [g, cs.jacobian(g, x), cs.hessian(lag, x)[0]])
    return [np.array(v.full()) for v in fn(xv, pv)]


def _check(solver: cs.Function, deriv, callbacks: dict, pv: np.ndarray, seed: int) -> None:
    rng = np.random.default_rng(seed)
    nx, ng = solver.size1_in(0), solver.size1_out(2)
    xv, lg, lf = rng.normal(size=nx), rng.normal(size=ng), float(rng.uniform(0.5, 2.0))
    g_ref, jac_ref, hess_ref = _ad_reference(solver.oracle(), xv, pv, lf, lg)
    g, jac = deriv.constraints_and_jacobian(xv, pv)
    scale = np.abs(hess_ref).max()
    assert np.allclose(g, g_ref.ravel(), atol=1e-12 * np.abs(g_ref).max())
    assert np.allclose(jac, jac_ref, atol=1e-12 * np.abs(jac_ref).max())
    assert np.allclose(deriv.hessian(xv, pv, lf, lg), hess_ref, atol=1e-12 * scale)
    # what Ipopt gets: the upper triangle in CasADi's structural pattern, nothing dropped
    triu = np.array(callbacks["hess_lag"](xv, pv, lf, lg).full())
    assert np.allclose(triu, np.triu(hess_ref), atol=1e-12 * scale)
    jac_cb = np.array(callbacks["jac_g"](xv, pv)[1].full())
    assert np.allclose(jac_cb, jac_ref, atol=1e-12 * np.abs(jac_ref).max())


@pytest.mark.parametrize("seed", [0, 1])
def test_exp_step_derivatives_match_ad(seed):
    n, p = 4, 3
    solver = ExpStepSolver(n, p, w=0.7)
    lin = MatrixPlant.random(n, p, rho=1.3, seed=seed)(np.zeros(p))
    pv = np.concatenate([lin.A.ravel(order="F"), _stack_F(lin.dA), [0.7, 3e-3]])
    _check(solver._solver, solver.derivatives, solver._callbacks, pv, seed)


@pytest.mark.parametrize("slack", [False, True])
def test_h2_step_derivatives_match_ad(slack):
    """ε is the NLP's last parameter (0.02 here): g's εI must come from it."""
    n, p, nd, nc = 4, 3, 2, 2
    h2 = H2StepSolver(n, p, nd, nc, w=0.3)
    solver, _, deriv, callbacks = h2._form(slack)
    lin = MatrixPlant.random(n, p, rho=0.8, nd=nd, nc=nc, seed=3)(np.zeros(p))
    pv = np.concatenate([lin.A.ravel(order="F"), _stack_F(lin.dA), lin.B.ravel(order="F"),
                         _stack_F(lin.dB), lin.C.ravel(order="F"), [0.3, 0.02]])
    _check(solver, deriv, callbacks, pv, 7)
