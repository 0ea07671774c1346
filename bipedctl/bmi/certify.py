"""Theorems 2 and 3 as a diagnostic: the sufficient convexity conditions (42)-(44) at an
iterate ξ^ℓ, given the step's optimum (Δξ*, µ*).

Theorem 2: with γ* = √(1 − µ*) and F(a, γ) < 0 ⇔ ρ(A) < γ (Appendix C, Jury array), if
Σ_β ∂F_α/∂a_β (a(ξ^ℓ), γ*) ∂²a_β/∂ξ²(ξ^ℓ) ⪯ 0 for α = 1…n+1 (42) and ‖Δξ*‖ is small
enough, then ρ(A(ξ^ℓ + Δξ*)) < γ* < 1: the algorithm terminates at the next iterate.
Theorem 3 adds the H2 component F̃ = trace(Bᵀ W_o B) − µ (51) and the Hessians of b(ξ) (44).

F: F_1 = −P(1), F_2 = (−1)^{n+1} P(−1) for P(z) = det(zI − A/γ), and F_α = κ_j² − κ̄_j²
(the Jury table's last and leading entries of row j) divided by κ̄_j², which keeps the
signs and the smoothness (a positive factor) and avoids the table's 2^j growth; the ratio
κ_j/κ̄_j does not depend on how rows are scaled, so each row is normalized as it is built.

The Hessians of ν·a(ξ) are central differences of the exact gradients ν·∂a/∂ξ that every
plant already returns (2p plant evaluations; the return map is polynomial in ξ, so the
differences are accurate to rounding).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as cs
import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from bipedctl.bmi.linear import Linearization


@lru_cache(maxsize=8)
def _jury_rows(n: int) -> cs.Function:
    """c (ascending coefficients of a degree-n polynomial) ↦ the n − 1 normalized Jury
    conditions (κ_j/κ̄_j)² − 1 < 0."""
    c = cs.SX.sym("c", n + 1)
    row = [c[k] for k in range(n + 1)]  # a_0 … a_n
    out = [(row[0] / row[n]) ** 2 - 1]  # |a_0| < |a_n|
    while len(row) > 3:
        m = len(row) - 1
        new = [row[0] * row[k] - row[m] * row[m - k] for k in range(m)]  # b_k = a_0 a_k − a_m a_{m−k}
        lead = new[0]
        new = [v / cs.fabs(lead) for v in new]  # ratios are scale-free
        out.append((new[m - 1] / new[0]) ** 2 - 1)  # |b_{m−1}| < |b_0|
        row = new
    F = cs.vertcat(*out)
    return cs.Function("jury_rows", [c], [F, cs.jacobian(F, c)])


def characteristic_polynomial(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ascending coefficients c of P(z) = det(zI − M) and ∂c/∂vec(M) (row-major), from
    P and Jacobi's formula ∂P(z)/∂M = −P(z) (zI − M)⁻ᵀ at the n+1 roots of unity."""
    n = M.shape[0]
    z = np.exp(2j * np.pi * np.arange(n + 1) / (n + 1))
    p, dp = np.empty(n + 1, complex), np.empty((n + 1, n * n), complex)
    for j, zj in enumerate(z):
        X = zj * np.eye(n) - M
        p[j] = np.linalg.det(X)
        dp[j] = (-p[j] * np.linalg.inv(X).T).ravel()
    # P(z_j) = Σ_k c_k z_j^k: an inverse DFT
    c = np.fft.fft(p) / (n + 1)
    dc = np.fft.fft(dp, axis=0) / (n + 1)
    return c.real, dc.real


def jury_function(A: np.ndarray, gamma: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """F(a, γ) ∈ R^{n+1} (F < 0 ⇔ ρ(A) < γ) and ∂F/∂a, a = vec(A) row-major."""
    n = A.shape[0]
    c, dc = characteristic_polynomial(A / gamma)
    dc = dc / gamma
    s1, s2 = np.ones(n + 1), (-1.0) ** np.arange(n + 1)
    F = [-(s1 @ c), (-1.0) ** (n + 1) * (s2 @ c)]
    dF = [-(s1 @ dc), (-1.0) ** (n + 1) * (s2 @ dc)]
    if n >= 2:
        rows, drows = (np.array(v) for v in _jury_rows(n)(c))
        F += list(rows.ravel())
        dF += list(drows @ dc)
    return np.array(F), np.array(dF)


def h2_function(A: np.ndarray, B: np.ndarray, C: np.ndarray, mu: float):
    """F̃ = trace(Bᵀ W_o B) − µ of (51) with its gradients: ∂F̃/∂A = 2 W_o A W_c, ∂F̃/∂B = 2 W_o B."""
    Wo = solve_discrete_lyapunov(A.T, C.T @ C)
    Wc = solve_discrete_lyapunov(A, B @ B.T)
    return float(np.trace(B.T @ Wo @ B)) - mu, 2 * Wo @ A @ Wc, 2 * Wo @ B


def contracted_hessians(plant, xi: np.ndarray, nu_a: np.ndarray, nu_b: np.ndarray | None = None,
                        rel_step: float = 1e-4) -> np.ndarray:
    """H_α = Σ_β ν_αβ ∂²a_β/∂ξ² (+ ν̄_αβ ∂²b_β/∂ξ²) over the free parameters, (K, p, p)."""
    free = plant.free

    def grad(lin: Linearization) -> np.ndarray:
        g = np.einsum("kab,pab->kp", nu_a, lin.dA)
        if nu_b is not None:
            g = g + np.einsum("kab,pab->kp", nu_b, lin.dB)
        return g

    H = np.zeros((len(nu_a), len(free), len(free)))
    for j, k in enumerate(free):
        h = rel_step * max(1.0, abs(xi[k]))
        e = np.zeros_like(xi)
        e[k] = h
        H[:, :, j] = (grad(plant(xi + e)) - grad(plant(xi - e))) / (2 * h)
    return 0.5 * (H + H.transpose(0, 2, 1))


@dataclass(frozen=True)
class Certificate:
    theorem: str  # "2" (exponential) or "3" (H2)
    gamma: float  # γ* = √(1 − µ*) (Theorem 2) or 1 (Theorem 3)
    max_eigenvalues: list[float]  # λ_max of each H_α; (42)/(44) hold iff all ≤ tolerance
    tolerance: float
    holds: bool
    step_norm: float  # ‖Δξ*‖: the theorem also needs it below an unknown ε
    observed: bool  # did the real model reach the theorem's conclusion at ξ^ℓ + Δξ*?

    def to_dict(self) -> dict:
        return self.__dict__.copy()


def _verdict(H: np.ndarray, scale: float) -> tuple[list[float], float, bool]:
    lam = [float(np.linalg.eigvalsh(h)[-1]) for h in H]
    tol = 1e-6 * max(scale, 1e-12)
    return lam, tol, all(v <= tol for v in lam)


def certify_exp(plant, xi: np.ndarray, dxi: np.ndarray, mu: float) -> Certificate:
    """Theorem 2 at ξ^ℓ for the exponential step's optimum (Δξ*, µ*)."""
    gamma = float(np.sqrt(max(1.0 - mu, 1e-300)))
    lin = plant(xi)
    n = lin.n
    _, dF = jury_function(lin.A, gamma)
    H = contracted_hessians(plant, xi, dF.reshape(-1, n, n))
    lam, tol, holds = _verdict(H, float(np.abs(H).max()))
    trial = xi.copy()
    trial[plant.free] += dxi
    rho_next = float(np.max(np.abs(np.linalg.eigvals(plant(trial).A))))
    return Certificate("2", gamma, lam, tol, holds, float(np.linalg.norm(dxi)), rho_next < gamma)


def certify_h2(plant, xi: np.ndarray, dxi: np.ndarray, mu: float) -> Certificate:
    """Theorem 3 at ξ^ℓ for the H2 step's optimum (Δξ*, µ*): F(a, 1) and F̃(a, b, µ*)."""
    lin = plant(xi)
    n, nd = lin.n, lin.B.shape[1]
    _, dF = jury_function(lin.A, 1.0)
    _, dA_h2, dB_h2 = h2_function(lin.A, lin.B, lin.C, mu)
    nu_a = np.concatenate([dF.reshape(-1, n, n), dA_h2[None]])
    nu_b = np.concatenate([np.zeros((n + 1, n, nd)), dB_h2[None]])
    H = contracted_hessians(plant, xi, nu_a, nu_b)
    lam, tol, holds = _verdict(H, float(np.abs(H).max()))
    trial = xi.copy()
    trial[plant.free] += dxi
    nxt = plant(trial)
    ok = float(np.max(np.abs(np.linalg.eigvals(nxt.A)))) < 1
    if ok:
        Wc = solve_discrete_lyapunov(nxt.A, nxt.B @ nxt.B.T)
        ok = float(np.trace(nxt.C @ Wc @ nxt.C.T)) < mu
    return Certificate("3", 1.0, lam, tol, holds, float(np.linalg.norm(dxi)), ok)
