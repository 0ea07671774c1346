"""BMI steps on reduced forms, drop-ins for the Cholesky NLPs of bipedctl.bmi.steps:

* :class:`NonsmoothExpStep`: BFGS with a weak-Wolfe line search on the true step objective of
  the linearized model,

      f(Δξ) = −w (1 − ρ(Â(Δξ))²) + ‖Δξ‖²,   Â(Δξ) = A + Σ_k Δξ_k ∂A/∂ξ_k,

  the objective the Cholesky NLP of (25)-(28) bounds (Lemma 1: at the BMI's optimum
  √(1−µ*) = ρ(Â(Δξ*)) and η* = ‖Δξ*‖²). ρ is not smooth where the dominant eigenvalues
  coalesce, but it is differentiable almost everywhere, with
  ∂|λ|/∂ξ_k = Re(λ̄/|λ| · uᴴ A_k v / uᴴ v) (u, v the left and right eigenvectors of the
  dominant λ); BFGS with a weak-Wolfe line search handles such functions where a strong-Wolfe
  search (scipy's) stops early (DESIGN.md §3, the nonsmooth baseline). It needs no
  certificate W and costs milliseconds on plain matrices, which keeps stacked multi-model
  plants (n = 20–40) tractable, where one Cholesky NLP step took minutes. Without the NLP's
  bound on the certificate its steps land on strongly non-normal Â (3D default: H2 138
  against 8.0).
* :class:`ReducedExpStep`: the exponential step with W eliminated through a Lyapunov
  equation, smooth, with the certificate's size as a regularizing barrier.
* :class:`ReducedH2Step`: the H2 step (32)-(36) with P the Lyapunov Gramian.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from bipedctl.bmi.direct import bfgs, bfgs_update, h2_squared_gradient, newton_polish, radius_gradient, weak_wolfe
from bipedctl.bmi.linear import Linearization, spectral_radius
from bipedctl.bmi.steps import StepResult


def radius_and_gradient(lin: Linearization, dxi: np.ndarray) -> tuple[float, np.ndarray]:
    """ρ(Â(Δξ)) and its gradient in Δξ (at the dominant eigenvalue)."""
    return radius_gradient(lin.A_hat(dxi), lin.dA)


class NonsmoothExpStep:
    """Drop-in for :class:`ExpStepSolver` in :func:`design_exp` (same ``solve``)."""

    def __init__(self, w: float = 0.1, max_iter: int = 300, tol: float = 1e-10) -> None:
        self.w, self.max_iter, self.tol = w, max_iter, tol

    def solve(self, lin: Linearization, dxi0: np.ndarray | None = None, w: float | None = None,
              scaled_regularization: bool = False) -> StepResult:
        w = self.w if w is None else w
        t0 = time.perf_counter()

        def f(z):
            r, g = radius_and_gradient(lin, z)
            return -w * (1 - r**2) + z @ z, 2 * w * r * g + 2 * z

        x = np.zeros(lin.p) if dxi0 is None else np.asarray(dxi0, dtype=float).copy()
        fx, gx = f(x)
        H = np.eye(lin.p) / max(1.0, np.linalg.norm(gx))
        status, it = "maximum iterations", 0
        for it in range(1, self.max_iter + 1):  # noqa: B007  (it is reported)
            d = -H @ gx
            if gx @ d >= 0:  # lost descent (nonsmooth point): restart from the gradient
                H = np.eye(lin.p) / max(1.0, np.linalg.norm(gx))
                d = -H @ gx
            found = weak_wolfe(f, x, fx, gx, d)
            if found is None:
                status = "line search failed (a local minimum of the nonsmooth objective)"
                break
            t, fn, gn = found
            s, y = t * d, gn - gx
            x, improvement, fx, gx = x + s, fx - fn, fn, gn
            if s @ y > 1e-16:
                H = bfgs_update(H, s, y)
            if improvement < self.tol * max(1.0, abs(fx)):
                status = "converged"
                break
        rho_hat = spectral_radius(lin.A_hat(x))
        no_certificate = np.full((lin.n, lin.n), np.nan)  # this step finds Δξ without a W
        return StepResult(x, 1 - rho_hat**2, float(x @ x), no_certificate, f"BFGS {status}", status == "converged", it,
                          time.perf_counter() - t0, rho_hat, float(fx))


class _PolishedStep:
    """A reduced step's end: BFGS stops where no decrease is measurable; Newton steps on the
    smooth step objective (:func:`newton_polish`) then finish it, and the step is solved when
    the Newton decrement λ² = ∇fᵀH⁻¹∇f says the minimum is reached to working precision
    (λ²/2 ≤ rtol max(1, |f|)). A gradient-norm test cannot say that where the curvature is
    large: the 3D default's first exp step ends with ‖∇f‖ = 6e-4 at curvature 4.5e8 and λ² =
    3e-11 (a Newton step would move Δξ by 4e-6). rtol is ten times the rounding of f itself: on
    the 3D H2 steps the Lyapunov solves give µ to 1e-11 of |µ| (its spread under 1e-13
    perturbations of Δξ), and a smaller promised decrease cannot be measured."""

    rtol = 1e-10
    # the last solve's end: point, objective, decrement λ² and gradient norm (nan before one)
    last_point, last_objective, last_decrement, last_gradient = None, float("nan"), float("nan"), float("nan")

    def _polished(self, f, z: np.ndarray, fz: float) -> bool:
        self.last_point, self.last_objective, self.last_decrement = z, fz, float("inf")
        if np.isfinite(fz):
            self.last_point, self.last_objective, self.last_decrement = newton_polish(f, z, rtol=self.rtol)
        self.last_gradient = float(np.linalg.norm(f(self.last_point)[1]))
        return bool(self.last_decrement / 2 <= self.rtol * max(1.0, abs(self.last_objective)))


class ReducedExpStep(_PolishedStep):
    """Drop-in for :class:`ExpStepSolver` in :func:`design_exp`: the exponential step (25)-(28)
    on a smooth reduced form. For Δξ and r > ρ(Â(Δξ)) the Lyapunov solution

        W_r = M W_r Mᵀ + I,   M = Â/r,

    is a certificate with W_r ⪰ I and (1 − µ)W_r − ÂW_rÂᵀ = r²I ≻ 0 for µ = 1 − r², so the
    step's feasible set is reached with the slack fixed to r²I and W eliminated:

        min_{Δξ, r}  −w (1 − r²) + ‖Δξ‖² + δ w tr W_r.

    δ w tr W_r plays the role of the Cholesky NLP's δ·trace W (it bounds the certificate where
    the critical eigenvalues coalesce) and is a barrier besides: tr W_r → ∞ as r → ρ(Â)⁺.
    The function is smooth inside (its gradient comes from the adjoint Lyapunov solution V =
    MᵀVM + I: ∂ tr W_r/∂M = 2VMW_r), so BFGS ends where the gradient vanishes. On six of the
    3D default study's seven steps it reached the Cholesky NLP's true step objective or a lower
    one (−3.17 against −1.75 for the first; the seventh −2.11 against −2.18) in 0.09–1.05 s,
    where Ipopt took 55–531 iterations and 0.6–7.2 s (the NLP's optimum is degenerate for its
    Cholesky factors, its W ill-conditioned: results/README.md)."""

    def __init__(self, w: float = 0.1, regularization: float = 1e-5, max_iter: int = 3000) -> None:
        self.w, self.regularization, self.max_iter = w, regularization, max_iter

    @staticmethod
    def objective(lin: Linearization, w: float, delta: float, z: np.ndarray) -> tuple[float, np.ndarray]:
        """(f, ∇f) at z = (Δξ, r); inf outside r > ρ(Â(Δξ))."""
        dxi, r = z[:-1], z[-1]
        A_hat = lin.A_hat(dxi)
        if not r > spectral_radius(A_hat):
            return np.inf, np.zeros_like(z)
        tr, G = certificate_trace(A_hat, r)
        g = np.empty_like(z)
        g[:-1] = 2 * dxi + delta * w * np.tensordot(lin.dA, G, axes=([1, 2], [0, 1])) / r
        g[-1] = 2 * w * r - delta * w * float(np.sum(G * A_hat)) / r**2
        return -w * (1 - r**2) + float(dxi @ dxi) + delta * w * tr, g

    def solve(self, lin: Linearization, dxi0: np.ndarray | None = None, w: float | None = None,
              scaled_regularization: bool = False) -> StepResult:
        """The step at ``lin``; ``scaled_regularization`` scales δ by √(2n / tr W⁰) as
        :meth:`ExpStepSolver.solve` does (W⁰ the start's certificate)."""
        w = self.w if w is None else w
        t0 = time.perf_counter()
        x0 = np.zeros(lin.p) if dxi0 is None else np.asarray(dxi0, dtype=float)
        r0 = max(1.05 * spectral_radius(lin.A_hat(x0)), 0.05)  # the Cholesky NLP's warm start
        delta = self.regularization
        if scaled_regularization:
            delta *= np.sqrt(2 * lin.n / np.trace(solve_discrete_lyapunov(lin.A_hat(x0) / r0, np.eye(lin.n))))

        def f(z):
            return self.objective(lin, w, delta, z)

        z, fz, status, it = bfgs(f, np.append(x0, r0), max_iter=self.max_iter, tol=1e-14, smooth=True)
        solved = self._polished(f, z, fz)
        z, fz = self.last_point, self.last_objective
        dxi, r = z[:-1], float(z[-1])
        rho_hat = spectral_radius(lin.A_hat(dxi))
        W = solve_discrete_lyapunov(lin.A_hat(dxi) / r, np.eye(lin.n))
        return StepResult(dxi, 1 - r**2, float(dxi @ dxi), W,
                          f"BFGS {status}" + ("" if solved else " (not at a minimum)"), solved, it,
                          time.perf_counter() - t0, rho_hat, -w * (1 - rho_hat**2) + float(dxi @ dxi))


class ReducedH2Step(_PolishedStep):
    """Drop-in for :class:`H2StepSolver` in :func:`design_h2`: the H2 step (32)-(36) on its
    reduced form. For a fixed Δξ with Â(Δξ) Schur stable the LMIs' best bound is attained at
    the Lyapunov solution P = ÂPÂᵀ + B̂B̂ᵀ, with µ = tr(CPCᵀ) = ‖T(Â, B̂, C)‖²_H2, so the
    step is

        min_Δξ  w µ(Δξ) + ‖Δξ‖²,

    a smooth function of Δξ alone (exact gradient by the Lyapunov adjoint), minimized by
    BFGS with the weak-Wolfe search (an unstable trial is "too far"). µ is the true H2² of
    the linearized model, not a bound that Ipopt may leave loose at its iteration cap, and
    the step is solved at its minimum (:class:`_PolishedStep`; issue: every H2 step of the 3D
    studies ended at Ipopt's cap).

    The margin ρ(Â) < cap is a barrier, not a wall: ``barrier`` · µ⁰ tr W_c / n is added, W_c =
    M W_c Mᵀ + I the certificate of M = Â/cap (tr W_c ≥ n, → ∞ as ρ(Â) → cap; µ⁰ the start's
    H2²). Where H2 keeps falling up to the cap (a mode C barely sees, or max_rho binding) the
    walled step ended on the cap with a nonzero gradient, "not solved"; with the barrier its
    minimum is inside, smooth, and the step reaches it. The reported µ and objective are the
    true H2² and w µ + ‖Δξ‖²."""

    def __init__(self, w: float = 0.1, max_iter: int = 3000, max_rho: float = 1.0, barrier: float = 1e-5) -> None:
        self.w, self.max_iter, self.max_rho, self.barrier = w, max_iter, max_rho, barrier

    def solve(self, lin: Linearization, dxi0: np.ndarray | None = None, w: float | None = None) -> StepResult:
        w = self.w if w is None else w
        t0 = time.perf_counter()
        x0 = np.zeros(lin.p) if dxi0 is None else np.asarray(dxi0, dtype=float)
        rho0 = spectral_radius(lin.A_hat(x0))
        if rho0 >= 1:
            raise ValueError("the H2 step starts from an exponentially stable design (ρ(A) < 1)")
        # where the marginal mode is (nearly) unobservable or unreachable, µ stays finite as
        # ρ(Â) → 1 and the step runs to the boundary (3 of 4 random n = 17 steps at w = 1);
        # the step stops halfway from ρ(A) to 1 at most, and design_h2 scales it back to the
        # margin it keeps
        cap = max(self.max_rho, 0.5 * (1 + rho0))
        start = _after(lin, x0)
        weight = self.barrier * w * h2_squared_gradient(start)[0] / lin.n

        def f(z):  # the Cholesky step's objective w µ + η, in the same units, and the barrier
            after = _after(lin, z)
            if spectral_radius(after.A) >= cap:
                return np.inf, np.zeros_like(z)
            mu, g = h2_squared_gradient(after)
            if not weight:
                return w * mu + z @ z, w * g + 2 * z
            tr, G = certificate_trace(after.A, cap)
            g_tr = np.tensordot(lin.dA, G, axes=([1, 2], [0, 1])) / cap
            return w * mu + z @ z + weight * tr, w * g + 2 * z + weight * g_tr

        x, fx, status, it = bfgs(f, x0, max_iter=self.max_iter, tol=1e-14, smooth=weight > 0)
        solved = self._polished(f, x, fx)
        x, fx = self.last_point, self.last_objective
        after = _after(lin, x).h2_system()
        P = solve_discrete_lyapunov(after.A, after.B @ after.B.T)
        mu = float(np.trace(after.C @ P @ after.C.T))
        return StepResult(x, mu, float(x @ x), P, f"BFGS {status}" + ("" if solved else " (not at a minimum)"),
                          solved, it, time.perf_counter() - t0, spectral_radius(after.A), w * mu + float(x @ x))


def certificate_trace(A: np.ndarray, r: float) -> tuple[float, np.ndarray]:
    """tr W, W = M W Mᵀ + I with M = A/r (the Lyapunov certificate of ρ(A) < r: tr W ≥ n,
    → ∞ as ρ(A) → r), and G = ∂ tr W/∂M = 2VMW from the adjoint V = MᵀVM + I."""
    M = A / r
    W = solve_discrete_lyapunov(M, np.eye(len(A)))
    V = solve_discrete_lyapunov(M.T, np.eye(len(A)))
    return float(np.trace(W)), 2 * V @ M @ W


def _after(lin: Linearization, dxi: np.ndarray) -> Linearization:
    """The linearized model after the step: Â, B̂ with the same sensitivities, C and
    disturbance model."""
    return replace(lin, A=lin.A_hat(dxi), B=lin.B_hat(dxi))
