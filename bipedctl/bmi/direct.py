"""Direct nonsmooth design (HIFOO-style): BFGS with a weak-Wolfe line search on the real
figures of merit of the closed loop, ξ ↦ ρ(A(ξ)) or ξ ↦ ‖T_dc(ξ)‖²_H2, with their exact
gradients from the plant's sensitivities ∂A/∂ξ_k, ∂B/∂ξ_k (the paper's Ā, B̄ of (23)-(24)).

Unlike the iteration (29) there is no first-order model of the step and no trust-region
weight w: every trial point is the real linearization at ξ (the orbit does not depend on ξ,
so A(ξ), B(ξ) are exact Jacobians of the return map there). The free, frozen and
decentralized structure is the plant's: only the free entries of ξ move.

Gradients (u, v left and right eigenvectors of the dominant eigenvalue λ; P, Q the
controllability and observability Gramians, P = APAᵀ + BBᵀ, Q = AᵀQA + CᵀC):

    ∂ρ/∂ξ_k = Re(λ̄/|λ| · uᴴ A_k v / uᴴ v)
    ∂‖T‖²/∂ξ_k = 2 tr(Q A_k P Aᵀ) + 2 tr(Q B_k Bᵀ)

ρ is not differentiable where dominant eigenvalues coalesce; BFGS with a weak-Wolfe search
(Lewis & Overton) still makes progress there, where a strong-Wolfe search stalls.
Each result carries a certificate: W of (1 − µ)W − AWAᵀ ≻ 0 for exp (Lemma 1's µ), the
Gramian P with µ = tr(C P Cᵀ) for H2.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve, eig, solve_discrete_lyapunov

from bipedctl.bmi.iterate import Callback, DesignResult, Evaluation, IterationRecord, Plant
from bipedctl.bmi.linear import Linearization, spectral_radius, stability_radius


def modulus_gradients(A: np.ndarray, dA: np.ndarray, top: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(|λ_i|, ∂|λ_i|/∂ξ_k) for the ``top`` eigenvalues of A by modulus (default: all; rows i,
    columns the parameters k of dA (p, n, n)): Re(λ̄_i/|λ_i| · u_iᴴ A_k v_i / u_iᴴ v_i), 0 where
    λ_i = 0."""
    lam, left, right = eig(A, left=True, right=True)
    idx = np.argsort(-np.abs(lam))[:top]
    lam, left, right = lam[idx], left[:, idx], right[:, idx]
    num = np.einsum("xi,pxy,yi->ip", left.conj(), dA, right)  # u_iᴴ A_k v_i for every i, k at once
    den = np.einsum("xi,xi->i", left.conj(), right)
    mod = np.abs(lam)
    phase = np.divide(np.conj(lam), mod, out=np.zeros_like(lam), where=mod > 0)
    return mod, np.real(phase[:, None] * num / den[:, None])


def radius_gradient(A: np.ndarray, dA: np.ndarray) -> tuple[float, np.ndarray]:
    """ρ(A) and ∂ρ/∂ξ_k for A's sensitivities dA (p, n, n), at the dominant eigenvalue."""
    mod, grad = modulus_gradients(A, dA, top=1)
    return float(mod[0]), grad[0]


def h2_squared_gradient(lin: Linearization) -> tuple[float, np.ndarray]:
    """‖T_dc‖²_H2 = tr(C P Cᵀ) and its gradient (inf and zeros when A is not Schur stable),
    under the model's disturbance model (:meth:`Linearization.h2_system`)."""
    lin = lin.h2_system()
    A, B, C = lin.A, lin.B, lin.C
    if spectral_radius(A) >= 1.0:
        return float("inf"), np.zeros(lin.p)
    P = solve_discrete_lyapunov(A, B @ B.T)
    Q = solve_discrete_lyapunov(A.T, C.T @ C)
    QAP = Q @ A @ P  # tr(Q A_k P Aᵀ) = ⟨A_k, Q A P⟩ (Q, P symmetric)
    grad = 2 * np.einsum("pij,ij->p", lin.dA, QAP) + 2 * np.einsum("pij,ij->p", lin.dB, Q @ B)
    return float(np.trace(C @ P @ C.T)), grad


def resolvent_gradient(A: np.ndarray, dA: np.ndarray) -> tuple[float, np.ndarray]:
    """1/r(A) (the H∞ norm of (zI − A)⁻¹ on the unit circle, r the stability radius of
    bmi/linear.stability_radius) and its gradient: at the minimizing z with singular pair
    (u, v), ∂r/∂ξ_k = −Re(uᴴ A_k v), so ∂(1/r)/∂ξ_k = Re(uᴴ A_k v)/r² (inf and zeros when A
    is not Schur stable)."""
    sr = stability_radius(A)
    if sr.value <= 0:
        return float("inf"), np.zeros(dA.shape[0])
    grad = np.real(np.einsum("x,pxy,y->p", sr.u.conj(), dA, sr.v))
    return 1.0 / sr.value, grad / sr.value**2


def weak_wolfe(f, x, fx, gx, d, c1: float = 1e-4, c2: float = 0.9, max_iter: int = 40):
    """Weak-Wolfe bracketing/bisection (Lewis & Overton): t with sufficient decrease and
    ∇f(x + t d)ᵀd ≥ c2 ∇f(x)ᵀd; returns (t, f, g), or None when no such t was found. A
    non-finite f (an unstable trial for the H2 objective) counts as too far."""
    lo, hi, t = 0.0, np.inf, 1.0
    slope = gx @ d
    for _ in range(max_iter):
        ft, gt = f(x + t * d)
        if not np.isfinite(ft) or ft > fx + c1 * t * slope:
            hi = t
        elif gt @ d < c2 * slope:
            lo = t
        else:
            return t, ft, gt
        t = 2 * lo if hi == np.inf else 0.5 * (lo + hi)
    return (lo, *f(x + lo * d)) if lo > 0 else None


Objective = Callable[[np.ndarray], tuple[float, np.ndarray]]


def bfgs_update(H: np.ndarray, s: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The BFGS inverse-Hessian update (I − ρsyᵀ) H (I − ρysᵀ) + ρssᵀ, ρ = 1/sᵀy, as its
    rank-two expansion: O(p²) where the product form costs two p×p products (at p = 275
    22 ms against 2 ms per iteration, most of a reduced n = 27 step's time)."""
    sy = s @ y
    Hy = H @ y
    return H + ((sy + y @ Hy) / sy**2) * np.outer(s, s) - (np.outer(Hy, s) + np.outer(s, Hy)) / sy


def bfgs(f: Objective, x0: np.ndarray, *, max_iter: int, stop: Callable[[np.ndarray, float], bool] | None = None,
         tol: float = 1e-10, on_iteration: Callable[[int, np.ndarray, float, float], None] | None = None,
         smooth: bool = False) -> tuple[np.ndarray, float, str, int]:
    """Minimize f (value, gradient) from x0 by BFGS with :func:`weak_wolfe`; the inverse
    Hessian restarts from a scaled identity when the direction stops descending (a kink).
    ``smooth``: f is smooth, so a failed line search is not read as a nonsmooth minimum.
    Returns (x, f(x), status, iterations)."""
    x = np.asarray(x0, dtype=float).copy()
    fx, gx = f(x)
    if not np.isfinite(fx):
        return x, fx, "the starting point is outside the objective's domain", 0
    eye = np.eye(len(x))
    H = eye / max(1.0, np.linalg.norm(gx))
    for it in range(1, max_iter + 1):
        d = -H @ gx
        if gx @ d >= 0:
            H = eye / max(1.0, np.linalg.norm(gx))
            d = -H @ gx
        found = weak_wolfe(f, x, fx, gx, d)
        if found is None:
            why = "" if smooth else " (a local minimum of the nonsmooth objective)"
            return x, fx, "line search failed" + why, it - 1
        t, fn, gn = found
        s, y = t * d, gn - gx
        x, gain, fx, gx = x + s, fx - fn, fn, gn
        if on_iteration:
            on_iteration(it, x, fx, float(np.linalg.norm(s)))
        if stop is not None and stop(x, fx):
            return x, fx, "target met", it
        sy = s @ y
        if sy > 1e-16 * np.linalg.norm(s) * np.linalg.norm(y):
            H = bfgs_update(H, s, y)
        if gain < tol * max(1.0, abs(fx)):
            return x, fx, "converged (no further decrease)", it
    return x, fx, "maximum iterations", max_iter


def gradient_jacobian(f: Objective, x: np.ndarray, rel_step: float = 1e-6) -> np.ndarray:
    """The Hessian of f at x by central differences of its exact gradient, symmetrized (a
    coordinate whose trial leaves f's domain is differenced over a tenth of the step, up to
    three times)."""
    H = np.empty((len(x), len(x)))
    for i in range(len(x)):
        h = rel_step * max(1.0, abs(x[i]))
        for _ in range(4):
            e = np.zeros_like(x)
            e[i] = h
            (fp, gp), (fm, gm) = f(x + e), f(x - e)
            if np.isfinite(fp) and np.isfinite(fm):
                break
            h *= 0.1
        H[:, i] = (gp - gm) / (2 * h)
    return 0.5 * (H + H.T)


def newton_polish(f: Objective, x0: np.ndarray, *, rtol: float = 1e-12, max_iter: int = 6
                  ) -> tuple[np.ndarray, float, float]:
    """Newton steps on a smooth f from a BFGS end point x0, the Hessian by
    :func:`gradient_jacobian`, with a backtracking (Armijo) search. Returns (x, f(x), λ²) with
    λ² = ∇fᵀ H⁻¹ ∇f the Newton decrement at x (inf where H is not positive definite: no
    minimum there). λ²/2 is the decrease a Newton step still promises, so x is a minimum to
    working precision when λ²/2 ≤ rtol max(1, |f|), whatever the conditioning: BFGS ends
    where no decrease is measurable, and where the curvature is large (3D exp step: 4.5e8)
    the gradient there can stay at 6e-4 while λ² is 3e-11."""
    x = np.asarray(x0, dtype=float).copy()
    fx, gx = f(x)
    for k in range(max_iter + 1):
        try:
            d = -cho_solve(cho_factor(gradient_jacobian(f, x)), gx)
        except np.linalg.LinAlgError:
            return x, fx, np.inf
        decrement = float(-gx @ d)
        if decrement / 2 <= rtol * max(1.0, abs(fx)) or k == max_iter:
            break
        for t in 0.5 ** np.arange(30):
            ft, gt = f(x + t * d)
            if np.isfinite(ft) and ft <= fx - 1e-4 * t * decrement:
                x, fx, gx = x + t * d, ft, gt
                break
        else:
            break  # no measurable decrease along the Newton direction
    return x, fx, decrement


def exp_certificate(A: np.ndarray, slack: float = 1e-3) -> tuple[float, np.ndarray]:
    """Lemma 1's margin µ = 1 − ρ̄² with ρ̄ = ρ(A)(1 + slack) and the W ≻ 0 solving
    ρ̄² W − A W Aᵀ = I, so that (1 − µ)W − AWAᵀ = I ≻ 0 holds exactly."""
    rb = spectral_radius(A) * (1 + slack)
    W = solve_discrete_lyapunov(A / rb, np.eye(len(A)) / rb**2)
    return 1 - rb**2, W


@dataclass
class _Counter:
    """Plant evaluations, each a full A(ξ), B(ξ) with sensitivities, memoized on the last ξ."""

    plant: Plant
    evaluations: int = 0
    _last: tuple | None = None

    def __call__(self, xi: np.ndarray) -> Linearization:
        if self._last is not None and np.array_equal(self._last[0], xi):
            return self._last[1]
        lin = self.plant(xi)
        self.evaluations += 1
        self._last = (xi.copy(), lin)
        return lin


def design_direct(plant: Plant, xi0: np.ndarray, kind: str, *, max_iter: int = 200,
                  target_rho: float | None = None, max_rho: float = 1.0, scale: np.ndarray | None = None,
                  chart: np.ndarray | None = None, barrier: float = 0.0, target_h2: float | None = None,
                  on_iteration: Callback | None = None) -> tuple[DesignResult, dict]:
    """BFGS on ρ(A(ξ)) (``kind`` "exp", stopping below ``target_rho`` if given), on
    ‖T_dc(ξ)‖²_H2 subject to ρ(A(ξ)) < max_rho, or halfway from the start's ρ to 1 if it is
    beyond ("h2", which needs a stable start), or on 1/r(T A(ξ) T⁻¹), r the stability radius ("robust": the largest
    unstructured error of A, measured in the chart T, that the design survives; T =
    ``chart``, default I). ``scale`` sets the units z = ξ_free / scale, as in :func:`design_exp`.
    ``barrier`` > 0 adds −barrier·H2²(ξ⁰)·log(1 − ρ/cap) to the H2 objective: its minimum then
    lies inside the cap, where the line search meets the Wolfe conditions, instead of on
    the cap, where it bisects against the infinite wall (dozens of plant evaluations per
    iteration; minutes each for a measured model). ``target_h2``: "h2" stops once the H2 norm
    is at most this.
    Returns the result (the report's schema: one record per BFGS iteration) and the
    certificate with the number of plant evaluations."""
    t_start = time.perf_counter()
    xi0 = np.array(xi0, dtype=float)
    free = plant.free
    d = np.ones(len(free)) if scale is None else np.asarray(scale, dtype=float)
    evals = _Counter(plant)
    first = evals(xi0)
    initial = Evaluation.of(first)
    # from a start beyond max_rho, halfway from its ρ to 1 (as the reduced H2 step): a cap at
    # the start's own ρ would put the start on the wall, outside the objective's domain
    rho0 = initial.spectral_radius
    cap = max_rho if rho0 < max_rho else 0.5 * (rho0 + 1)

    def xi_of(z: np.ndarray) -> np.ndarray:
        xi = xi0.copy()
        xi[free] = xi0[free] + d * z
        return xi

    if kind == "exp":
        def f(z):
            lin = evals(xi_of(z))
            if not np.all(np.isfinite(lin.A)):
                return float("inf"), np.zeros(len(z))
            r, g = radius_gradient(lin.A, lin.dA)
            return r, g * d
        stop = None if target_rho is None else (lambda _z, fz: fz < target_rho)
    elif kind == "robust":
        T = np.eye(first.n) if chart is None else np.asarray(chart, dtype=float)
        T_inv = np.linalg.inv(T)

        def f(z):
            lin = evals(xi_of(z))
            if not np.all(np.isfinite(lin.A)):
                return float("inf"), np.zeros(len(z))
            j, g = resolvent_gradient(T @ lin.A @ T_inv, np.einsum("xi,pij,jy->pxy", T, lin.dA, T_inv))
            return j, g * d
        stop = None
    elif kind == "h2":
        if initial.spectral_radius >= 1:
            return (DesignResult("h2", "not_converged", "the starting design is not exponentially stable "
                                 f"(ρ = {initial.spectral_radius:.4f})", initial, initial, xi0, [], "bfgs"),
                    {"plant_evaluations": evals.evaluations})
        weight = barrier * initial.h2_norm**2  # the barrier in units of the start's H2²

        def f(z):
            lin = evals(xi_of(z))
            if not np.all(np.isfinite(lin.A)) or spectral_radius(lin.A) >= cap:
                return float("inf"), np.zeros(len(z))
            j, g = h2_squared_gradient(lin)
            if barrier:
                r, gr = radius_gradient(lin.A, lin.dA)
                j, g = j - weight * np.log1p(-r / cap), g + weight * gr / (cap - r)
            return j, g * d
        stop = None if target_h2 is None else (lambda z, _fz: Evaluation.of(evals(xi_of(z))).h2_norm <= target_h2)
    else:
        raise ValueError(f"unknown design kind {kind!r}")

    records: list[IterationRecord] = []
    clock = [time.perf_counter()]

    def record(it: int, z: np.ndarray, fz: float, step: float) -> None:
        lin = evals(xi_of(z))
        ev = Evaluation.of(lin)
        now = time.perf_counter()
        mu = ev.h2_norm**2 if kind == "h2" else 1 - ev.spectral_radius**2
        rec = IterationRecord(it, ev.spectral_radius, ev.eigenvalues, ev.h2_norm, step, mu, float(z @ z),
                              ev.spectral_radius, fz, "BFGS", 1, now - clock[0], now - clock[0])
        clock[0] = now
        records.append(rec)
        if on_iteration:
            on_iteration(rec, xi_of(z))

    z, fz, status, _ = bfgs(f, np.zeros(len(free)), max_iter=max_iter, stop=stop, on_iteration=record)
    xi = xi_of(z)
    lin = evals(xi)
    final = Evaluation.of(lin)
    if not np.isfinite(final.spectral_radius):
        converged, cert = False, {}
    elif kind in ("exp", "robust"):
        converged = (final.spectral_radius < 1 if kind == "robust"
                     else target_rho is None or final.spectral_radius < target_rho)
        mu, W = exp_certificate(lin.A)
        cert = {"lemma1_mu": mu, "W_min_eigenvalue": float(np.linalg.eigvalsh(W).min()),
                "W_condition": float(np.linalg.cond(W))}
        if kind == "robust":
            cert["stability_radius"] = 1.0 / fz if np.isfinite(fz) and fz > 0 else 0.0
    else:
        converged = (final.h2_norm < initial.h2_norm if target_h2 is None else final.h2_norm <= target_h2) \
            and final.spectral_radius < cap
        shaped = lin.h2_system()
        P = solve_discrete_lyapunov(shaped.A, shaped.B @ shaped.B.T)
        cert = {"h2_bound_mu": float(np.trace(shaped.C @ P @ shaped.C.T)), "h2_squared": lin.h2_norm() ** 2,
                "rho_cap": cap}
    cert |= {"plant_evaluations": evals.evaluations, "bfgs_status": status,
             "seconds": time.perf_counter() - t_start}
    result = DesignResult("exp" if kind == "robust" else kind, "converged" if converged else "not_converged",
                          f"BFGS: {status}", initial, final, xi, records, "bfgs")
    return result, cert
