"""One BMI step as one smooth NLP ("SDP via Cholesky"), built once per problem shape.

Every matrix inequality M(v) ≻ 0 becomes M(v) − εI = L Lᵀ with L lower triangular,
diag(L) ≥ 0, in its Schur-reduced form:

* exponential step (25)-(28): [[W, ÂW], [(ÂW)ᵀ, (1−µ)W]] ≻ 0  ⇔  (1−µ)W − ÂWÂᵀ ≻ 0,
  normalized by W ⪰ I (W − I = PPᵀ; the inequality is homogeneous in W, and a trace
  normalization lets W go singular), objective −wµ + η (+ δ·trace W, see below),
  η ≥ ‖Δξ‖² as a scalar constraint. Lemma 1: at the optimum √(1−µ*) = ρ(Â(Δξ*)).
* H2 step (32)-(36): P ≻ ÂPÂᵀ + B̂B̂ᵀ, X ≻ CPCᵀ, trace X < µ, η ≥ ‖Δξ‖²; X, µ and η
  are eliminated exactly (at the optimum µ = trace(CPCᵀ), η = ‖Δξ‖²), P = LLᵀ, and the
  Lyapunov inequality is imposed as an equality (+εI): it is tight at the optimum, where a
  Cholesky slack RRᵀ would vanish and leave Ipopt degenerate constraints (slack form alone:
  7/10 solved, 2–21 s; equality form: 9/10, 0.5–2 s on n = 17, p = 78). The slack form
  stays as the fallback for starts where the equality form stalls.

Both NLPs get their exact Jacobian and Hessian from :mod:`bipedctl.bmi.derivatives`
(dense matrix products instead of the SX graph: a 3D step went from 15 s to 5 s and the
build from 8.6 s to 0.4 s), and both are solved divided by their weight w (see
ExpStepSolver), which took the random H2 steps from 9/10 solved in 4.7 s to 10/10 in 0.85 s.

Why δ·trace(W): where the critical eigenvalues of Â coalesce they are typically
defective and the W that certifies them grows without bound, so the unregularized NLP
never reports success although Δξ has settled. A small trace penalty makes W unique and
bounded at a bias of ≈ √δ in the step objective (DESIGN.md §3, measured there).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import NamedTuple

import casadi as cs
import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from bipedctl.bmi.derivatives import Layout, LyapunovDerivatives, StepData, lower_indices, nlp_derivatives
from bipedctl.bmi.linear import Linearization, spectral_radius


def _tril_index(n: int) -> list[tuple[int, int]]:
    return list(zip(*(idx.tolist() for idx in lower_indices(n)), strict=True))


def _lower(v: cs.SX, n: int) -> cs.SX:
    L = cs.SX.zeros(n, n)
    for k, (i, j) in enumerate(_tril_index(n)):
        L[i, j] = v[k]
    return L


def _lower_entries(M, n: int):
    return cs.vertcat(*[M[i, j] for i, j in _tril_index(n)])


def _lower_vec(L: np.ndarray) -> np.ndarray:
    return np.array([L[i, j] for i, j in _tril_index(L.shape[0])])


def _diag_positions(n: int) -> list[int]:
    return [k for k, (i, j) in enumerate(_tril_index(n)) if i == j]


def _chol(M: np.ndarray) -> np.ndarray:
    M = 0.5 * (M + M.T)
    jitter = 0.0
    for _ in range(8):
        try:
            return np.linalg.cholesky(M + jitter * np.eye(len(M)))
        except np.linalg.LinAlgError:
            jitter = max(1e-12, 10 * jitter) * max(1.0, np.abs(M).max())
    raise np.linalg.LinAlgError("matrix not positive definite")


@dataclass(frozen=True)
class StepResult:
    """One step mapped back from the NLP, with Ipopt's verdict and the true figures."""

    dxi: np.ndarray
    mu: float
    eta: float
    W: np.ndarray  # exp: the Lyapunov certificate W; H2: the Gramian bound P
    solver_status: str
    solver_success: bool
    iterations: int
    seconds: float
    rho_hat: float  # ρ(Â(Δξ*)) of the linearized model
    objective: float  # true step objective, see each solver

    @property
    def step_norm(self) -> float:
        return float(np.linalg.norm(self.dxi))


_IPOPT = {
    "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
    "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-5, "ipopt.acceptable_iter": 10,
    # MUMPS' permuting scaling costs ~30% of each KKT solve on these nearly dense systems
    # (3D step: 18.7 -> 12.3 ms per iteration) and did not change the success rates
    "ipopt.mumps_permuting_scaling": 0,
}


class ExpStepSolver:
    """The exponential BMI step (25)-(28) at any ξ^ℓ for fixed (n, p).

    mode "paper": µ ≥ µ_min > 0, the linearized model must be Schur stable after the
    step; mode "relaxed": µ unrestricted (≤ 1), usable from far-from-stable starts.
    """

    def __init__(self, n: int, p: int, *, w: float = 0.1, mode: str = "relaxed",
                 regularization: float | None = None, eps: float = 1e-9, mu_min: float = 1e-6,
                 max_iter: int = 300) -> None:
        if mode not in ("paper", "relaxed"):
            raise ValueError(f"mode must be 'paper' or 'relaxed', not {mode!r}")
        self.n, self.p, self.w, self.mode, self.eps = n, p, w, mode, eps
        self.regularization = regularization  # δ; None: 1e-5·w, scaled with the w of each solve
        m = n * (n + 1) // 2
        self._m = m
        dxi, mu, eta = cs.SX.sym("dxi", p), cs.SX.sym("mu"), cs.SX.sym("eta")
        lP, lR = cs.SX.sym("lP", m), cs.SX.sym("lR", m)
        vecA, dA = cs.SX.sym("vecA", n * n), cs.SX.sym("dA", n * n, p)
        A_hat = cs.reshape(vecA + dA @ dxi, n, n)
        P, R = _lower(lP, n), _lower(lR, n)
        W = cs.SX.eye(n) + P @ P.T
        lyap = (1 - mu) * W - A_hat @ W @ A_hat.T - eps * cs.SX.eye(n) - R @ R.T
        g = cs.vertcat(_lower_entries(lyap, n), eta - cs.dot(dxi, dxi))
        # parameters, so that w changes without a rebuild: 1/w and δ/w. The objective is
        # solved divided by w (−µ + η/w + (δ/w)·trace W): with −wµ + η + δ·trace W and a
        # small w Ipopt's barrier terms outweigh the objective for hundreds of iterations
        # (3D, w = 1.6e-3: it ended at ρ(Â) 9.2 from ρ 1.21)
        winv, delta = cs.SX.sym("winv"), cs.SX.sym("delta_over_w")
        f = -mu + winv * eta + delta * cs.trace(W)
        x = cs.vertcat(dxi, mu, eta, lP, lR)
        nlp = {"x": x, "p": cs.vertcat(vecA, cs.vec(dA), winv, delta), "f": f, "g": g}
        self.derivatives = LyapunovDerivatives(Layout(n, p, True, True, True, 1.0),
                                               self._parse, eps)
        self._callbacks = nlp_derivatives(nlp, self.derivatives)  # kept alive with the solver
        self._solver = cs.nlpsol("exp_step", "ipopt", nlp,
                                 {**_IPOPT, "ipopt.max_iter": max_iter, **self._callbacks})
        lbx = -np.inf * np.ones(x.shape[0])
        ubx = np.inf * np.ones(x.shape[0])
        lbx[p] = mu_min if mode == "paper" else -np.inf
        ubx[p] = 1.0
        for k in _diag_positions(n):
            lbx[p + 2 + k] = 0.0
            lbx[p + 2 + m + k] = 0.0
        self._lbx, self._ubx = lbx, ubx
        self._lbg = np.zeros(m + 1)
        self._ubg = np.concatenate([np.zeros(m), [np.inf]])

    def _parse(self, params: np.ndarray) -> StepData:
        n, p = self.n, self.p
        A, dA = _unstack(params, n, n, p)
        return StepData(A, dA, None, None, params[-1] * np.eye(n), 0.0)

    def _warm_start(self, lin: Linearization, dxi0: np.ndarray) -> tuple[np.ndarray, float]:
        """A consistent feasible point, W from a Lyapunov solution for Â(Δξ⁰)/s, and trace W."""
        A0 = lin.A_hat(dxi0)
        s = max(1.05 * spectral_radius(A0), 0.05)
        W = solve_discrete_lyapunov(A0 / s, np.eye(self.n))
        W = 2.0 * W / np.linalg.eigvalsh(W)[0]  # W ⪰ 2I so that W − I ≻ 0
        mu = 1 - s**2
        lyap = (1 - mu) * W - A0 @ W @ A0.T - self.eps * np.eye(self.n)
        x0 = np.concatenate([dxi0, [mu, dxi0 @ dxi0 + 1e-6],
                             _lower_vec(_chol(W - np.eye(self.n))), _lower_vec(_chol(lyap))])
        return x0, float(np.trace(W))

    def solve(self, lin: Linearization, dxi0: np.ndarray | None = None, w: float | None = None,
              scaled_regularization: bool = False) -> StepResult:
        """The step at ``lin`` with weight ``w`` (default: the solver's own).

        ``scaled_regularization``: δ = 1e-5·w·√(2n / trace W⁰) (W⁰ the warm start's
        certificate, ⪰ 2I) instead of 1e-5·w. Where the certificate is large a fixed δ
        outweighs µ (prosthesis-only 3D at ρ 1.156, trace W⁰ ≈ 9e5: every step's optimum had
        ρ(Â) > ρ and the design stopped), but a smaller δ also makes Ipopt's convergence
        erratic on well-scaled problems, so the designs use it only to retry a failed step."""
        if (lin.n, lin.p) != (self.n, self.p):
            raise ValueError(f"solver built for (n, p) = {(self.n, self.p)}, got {(lin.n, lin.p)}")
        dxi0 = np.zeros(self.p) if dxi0 is None else dxi0
        w = self.w if w is None else w
        t0 = time.perf_counter()
        x0, trace_w0 = self._warm_start(lin, dxi0)
        delta = 1e-5 * w if self.regularization is None else self.regularization
        if scaled_regularization:
            delta *= np.sqrt(2 * self.n / trace_w0)
        params = np.concatenate([lin.A.ravel(order="F"), _stack_F(lin.dA), [1 / w, delta / w]])
        sol = self._solver(x0=x0, p=params, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg)
        stats = self._solver.stats()
        x = np.array(sol["x"]).ravel()
        p = self.p
        dxi, mu, eta = x[:p], float(x[p]), float(x[p + 1])
        P = np.zeros((self.n, self.n))
        for k, (i, j) in enumerate(_tril_index(self.n)):
            P[i, j] = x[p + 2 + k]
        rho = spectral_radius(lin.A_hat(dxi))
        return StepResult(
            dxi=dxi, mu=mu, eta=eta, W=np.eye(self.n) + P @ P.T,
            solver_status=stats["return_status"], solver_success=bool(stats["success"]),
            iterations=int(stats["iter_count"]), seconds=time.perf_counter() - t0,
            rho_hat=rho, objective=-w * (1 - rho**2) + float(dxi @ dxi))


def _solved(step: StepResult) -> bool:
    return step.solver_success and step.rho_hat < 1


def _stack_F(dA: np.ndarray) -> np.ndarray:
    """vec of the (n², p) matrix whose column k is vec(∂A/∂ξ_k), column-major."""
    return np.stack([d.ravel(order="F") for d in dA], axis=1).ravel(order="F")


def _unstack(params: np.ndarray, r: int, c: int, p: int, start: int = 0):
    """The inverse of (vec A, _stack_F(dA)) read from ``params`` at ``start``: A (r, c), dA (p, r, c)."""
    k = r * c
    A = params[start:start + k].reshape(c, r).T
    dA = params[start + k:start + k + k * p].reshape(p, c, r).transpose(0, 2, 1)
    return A, dA


class _H2Form(NamedTuple):
    """One built form of the H2 step NLP."""

    solver: cs.Function
    lbx: np.ndarray
    derivatives: LyapunovDerivatives
    callbacks: dict  # nlpsol's jac_g / hess_lag, referenced for the solver's lifetime


class H2StepSolver:
    """The H2 BMI step (32)-(36) for fixed (n, p, nd, nc): min wµ + η, with
    µ = trace(CPCᵀ) bounding ‖T_dc‖²_H2 of the linearized model after the step.

    Two forms of the Lyapunov inequality: the equality P = ÂPÂᵀ + B̂B̂ᵀ + εI (tight at the
    optimum; fast and accurate) first, and, when Ipopt does not solve that one to a stable
    Â, the slack form P − ÂPÂᵀ − B̂B̂ᵀ − εI = RRᵀ (slower, degenerate at the optimum, but
    it recovers the starts where the equality form stalls). ε is an NLP parameter; each form
    gets one solver per Ipopt cap it is run with (free, bounded, continuation), each built
    when first needed, with derivative callbacks of its own.

    The equality form is solved without bounds first ("free"), then with diag(L) ≥ 0. The
    bounds are not needed: P = LLᵀ whatever the signs of diag(L), and the equality with ε > 0
    has a solution P ≻ 0 only where Â is Schur stable, so it keeps the step stable itself.
    They only choose among 2ⁿ equal factors, and their barrier, where pivots of P vanish (a
    singular Gramian), is what Ipopt spent its iterations on: the first 3D step took 182
    iterations with them and 51 without, to a lower objective (2.59157 against 2.59192),
    and the default 3D H2 design went from 47 s to 16 s. Neither form solves every start
    (on four 3D starts at four w each, the free form failed 2 of 16 and the bounded 5 of 16,
    never both on one), hence the cascade; the free form's cap ``free_iter`` keeps its
    failures cheap (its solves took 6–122 iterations).

    Why ε, and a continuation on it: the controllability Gramian of a stride map can be
    singular. On the 3D default study A has three zero singular values (the impacts), (A, B)
    reaches 14 of the 17 directions, and the Gramian's eigenvalues run from 1e4 to 1e-12 along
    a subspace that turns with ξ (12° to 50° between the shipped designs). P = LLᵀ then needs
    vanishing pivots at the optimum, and at ε = 1e-10 (in the step's units, where the start's
    H2² is 1) Ipopt never converged: every 3D step ended at its cap, and µ bounded nothing
    (31.6 against a true H2² of 36.4; 4.39 for the true step objective after 3000
    iterations). Where the start's Gramian is numerically singular (eigenvalues below
    ``singular`` of the largest) the step is solved at ε = 1e-2 (the first 3D step: 55
    iterations, and on 5 of 5 rounding perturbations of its data, where ε = 1e-3 failed on
    1 of 5), then warm-started at ε/√10, ε/10, … down to ``refine_eps``, each solve kept
    while it solves and lowers the true objective (2.6094 → 2.5930 → 2.5919 in 17 + 11
    iterations, the reduced step's optimum being 2.5916). Elsewhere the step starts at
    ``eps_floor``, and a start no form solves falls back on ε, then the slack form.
    µ, the objective and the certificate P are those of the Lyapunov solution at Â(Δξ*),
    B̂(Δξ*) itself: the bound is the true H2² of the step's model, whatever ε."""

    def __init__(self, n: int, p: int, nd: int, nc: int, *, w: float = 0.1,
                 eps: float = 1e-2, eps_floor: float = 1e-10, singular: float = 1e-8,
                 refine_eps: float | None = 1e-6, max_iter: int = 300, free_iter: int = 120,
                 refine_iter: int = 100) -> None:
        self.n, self.p, self.nd, self.nc, self.w, self.eps = n, p, nd, nc, w, eps
        self.eps_floor, self.singular = eps_floor, singular
        # max_iter caps every solve (a study's h2.step_iterations): the free form's and the
        # continuation's own caps only lower it
        self.refine_eps, self.refine_iter = refine_eps, min(refine_iter, max_iter)
        self.max_iter, self.free_iter = max_iter, min(free_iter, max_iter)
        self._m = n * (n + 1) // 2
        self._nlps: dict[bool, dict] = {}
        self._forms: dict[tuple[bool, int], _H2Form] = {}
        self._form(slack=False, max_iter=self.free_iter)

    def _nlp(self, slack: bool) -> dict:
        """The NLP of one form, ε and 1/(wσ²) its last two parameters."""
        if slack in self._nlps:
            return self._nlps[slack]
        n, p, nd, nc, m = self.n, self.p, self.nd, self.nc, self._m
        dxi, lL, lR = cs.SX.sym("dxi", p), cs.SX.sym("lL", m), cs.SX.sym("lR", m if slack else 0)
        vecA, dA = cs.SX.sym("vecA", n * n), cs.SX.sym("dA", n * n, p)
        vecB, dB = cs.SX.sym("vecB", n * nd), cs.SX.sym("dB", n * nd, p)
        Cm = cs.SX.sym("C", nc, n)
        # the parameter winv is 1/(w·σ²): the problem is solved with B/σ so that µ starts
        # near 1, and divided by w·σ² for the reason given in ExpStepSolver
        winv, eps = cs.SX.sym("winv"), cs.SX.sym("eps")
        A_hat = cs.reshape(vecA + dA @ dxi, n, n)
        B_hat = cs.reshape(vecB + dB @ dxi, n, nd)
        L = _lower(lL, n)
        P = L @ L.T
        lyap = P - A_hat @ P @ A_hat.T - B_hat @ B_hat.T - eps * cs.SX.eye(n)
        if slack:
            R = _lower(lR, n)
            lyap = lyap - R @ R.T
        mu = cs.trace(Cm @ P @ Cm.T)
        nlp = {"x": cs.vertcat(dxi, lL, lR), "p": cs.vertcat(vecA, cs.vec(dA), vecB, cs.vec(dB), cs.vec(Cm), winv, eps),
               "f": mu + winv * cs.dot(dxi, dxi), "g": _lower_entries(lyap, n)}
        self._nlps[slack] = nlp
        return nlp

    def _form(self, slack: bool, max_iter: int | None = None) -> _H2Form:
        """The solver of one form with Ipopt's iteration cap ``max_iter`` (default: the cold
        solves'); its ``lbx`` are the bounds diag(L) ≥ 0 (and diag(R) ≥ 0)."""
        max_iter = self.max_iter if max_iter is None else max_iter
        if (slack, max_iter) in self._forms:
            return self._forms[slack, max_iter]
        n, p, m = self.n, self.p, self._m
        nlp = self._nlp(slack)
        # derivatives of its own for each solver: two solvers sharing one pair of callbacks
        # broke the second's first evaluation (Invalid_Number_Detected at iteration 0)
        deriv = LyapunovDerivatives(Layout(n, p, False, False, slack, 0.0), self._parse, 0.0)
        callbacks = nlp_derivatives(nlp, deriv)
        # the free form's iterates can overflow on a start it does not solve (Ipopt then stops
        # and the cascade goes on): no CasADi warning for those evaluations
        solver = cs.nlpsol(f"h2_step_{'slack' if slack else 'eq'}", "ipopt", nlp,
                           {**_IPOPT, "ipopt.max_iter": max_iter, "show_eval_warnings": False, **callbacks})
        lbx = -np.inf * np.ones(nlp["x"].shape[0])
        for k in _diag_positions(n):
            lbx[p + k] = 0.0
            if slack:
                lbx[p + m + k] = 0.0
        self._forms[slack, max_iter] = _H2Form(solver, lbx, deriv, callbacks)
        return self._forms[slack, max_iter]

    def _parse(self, params: np.ndarray) -> StepData:
        n, p, nd, nc = self.n, self.p, self.nd, self.nc
        A, dA = _unstack(params, n, n, p)
        B, dB = _unstack(params, n, nd, p, n * n * (p + 1))
        C = params[-2 - nc * n:-2].reshape(n, nc).T
        return StepData(A, dA, B, dB, C.T @ C, 2.0 * params[-2], float(params[-1]))

    def solve(self, lin: Linearization, dxi0: np.ndarray | None = None, w: float | None = None) -> StepResult:
        """The step at ``lin`` with weight ``w`` (default: the solver's own)."""
        dxi0 = np.zeros(self.p) if dxi0 is None else dxi0
        w = self.w if w is None else w
        if spectral_radius(lin.A_hat(dxi0)) >= 1:
            raise ValueError("the H2 step starts from an exponentially stable design (ρ(A) < 1)")
        t0 = time.perf_counter()
        # ε only where the start's Gramian is numerically singular; where it is not, ε = 1e-2
        # first slowed the random n = 17 steps down (one solved at ε ≈ 0 in 245 iterations)
        A0, B0 = lin.A_hat(dxi0), lin.B_hat(dxi0)
        gramian = solve_discrete_lyapunov(A0, B0 @ B0.T)  # the start's, shared by its cold attempts
        ev = np.linalg.eigvalsh(gramian)
        # numerically singular: eigenvalues below ``singular`` of the largest (3D default 1e-16,
        # the random families 1e-2–1e-4)
        first = self.eps if ev[0] < self.singular * ev[-1] else self.eps_floor
        # the equality form without bounds, then with them, at ε; where neither solves, the
        # same at the regularized ε, then the slack form. A solve counts only if it improves on
        # Δξ = Δξ⁰: Ipopt also converges to KKT points above the start (a random n = 17 step:
        # "solved" at 1221 from a start at 1265, where the unsolved free form was at 26)
        start = w * float(np.trace(lin.C @ gramian @ lin.C.T)) + float(dxi0 @ dxi0)

        def good(r: StepResult) -> bool:
            return _solved(r) and r.objective < start

        tries = [(kind, first) for kind in ("free", "bounded")]
        if first != self.eps:
            tries += [(kind, self.eps) for kind in ("free", "bounded")]
        res, used = None, first
        for kind, eps in tries + [("slack", first)]:
            alt = self._attempt(kind, lin, dxi0, w, eps, gramian)
            if res is None or (alt.rho_hat < 1 and (res.rho_hat >= 1 or good(alt) > good(res) or (
                    good(alt) == good(res) and alt.objective < res.objective))):
                res, used = alt, eps
            if good(res):
                break
        # continuation: ε lowered by √10 per warm-started solve, each kept while it solves and
        # lowers the true objective (3D: 2.6094 at 1e-2 → 2.5919 at 1e-3 in 17 + 11 iterations)
        eps, total = used / np.sqrt(10), res.iterations
        while _solved(res) and self.refine_eps is not None and eps >= self.refine_eps * (1 - 1e-9):
            fine = self._attempt("free", lin, res.dxi, w, eps, max_iter=self.refine_iter)
            total += fine.iterations
            if not (_solved(fine) and fine.objective < res.objective):
                break
            res, eps = fine, eps / np.sqrt(10)
        res = dataclasses.replace(res, iterations=total)
        return dataclasses.replace(res, seconds=time.perf_counter() - t0)

    def _attempt(self, kind: str, lin: Linearization, dxi0: np.ndarray, w: float, eps: float,
                 gramian: np.ndarray | None = None, max_iter: int | None = None) -> StepResult:
        """One solve from Δξ⁰ of the equality form without bounds (``kind`` "free"), with them
        ("bounded") or of the slack form ("slack"); ``gramian``: the start's P = ÂPÂᵀ + B̂B̂ᵀ,
        if already solved."""
        slack = kind == "slack"
        if max_iter is None and kind == "free":
            max_iter = self.free_iter
        form = self._form(slack, max_iter)
        solver = form.solver
        lbx = -np.inf * np.ones_like(form.lbx) if kind == "free" else form.lbx
        n, p = self.n, self.p
        A0, B0 = lin.A_hat(dxi0), lin.B_hat(dxi0)
        # scale: with B/σ, σ² = the H2² of the start, P and µ are O(1) (µ = σ² µ̃, w̃ = w σ²)
        gramian = solve_discrete_lyapunov(A0, B0 @ B0.T) if gramian is None else gramian
        sigma = np.sqrt(max(np.trace(lin.C @ gramian @ lin.C.T), 1e-300))
        B0s = B0 / sigma
        q = max(1e-6, 1e-6 * np.trace(B0s @ B0s.T) / n) if slack else 0.0
        P0 = solve_discrete_lyapunov(A0, B0s @ B0s.T + (q + eps) * np.eye(n))
        x0 = [dxi0, _lower_vec(_chol(P0))] + ([_lower_vec(np.sqrt(q) * np.eye(n))] if slack else [])
        params = np.concatenate([lin.A.ravel(order="F"), _stack_F(lin.dA),
                                 lin.B.ravel(order="F") / sigma, _stack_F(lin.dB) / sigma,
                                 lin.C.ravel(order="F"), [1 / (w * sigma**2), eps]])
        sol = solver(x0=np.concatenate(x0), p=params, lbx=lbx, lbg=0, ubg=0)
        stats = solver.stats()
        dxi = np.array(sol["x"]).ravel()[:p]
        A, B = lin.A_hat(dxi), lin.B_hat(dxi)
        rho = spectral_radius(A)
        # the certificate: the Gramian of the step's model itself (µ its exact H2², the bound
        # (32)-(36) attained), not the NLP's regularized P
        P = solve_discrete_lyapunov(A, B @ B.T) if rho < 1 else np.full((n, n), np.nan)
        mu = float(np.trace(lin.C @ P @ lin.C.T)) if rho < 1 else np.inf
        return StepResult(
            dxi=dxi, mu=mu, eta=float(dxi @ dxi), W=P,
            solver_status=stats["return_status"] + (" (slack form)" if slack else ""),
            solver_success=bool(stats["success"]), iterations=int(stats["iter_count"]), seconds=0.0,
            rho_hat=rho, objective=w * mu + float(dxi @ dxi))
