"""Closed-form results of Section VI used as checks and diagnostics."""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from bipedctl.bmi.linear import spectral_radius


def theorem1_step(a: float, a_prime: float, w: float) -> float:
    """Theorem 1, (41): for n = 1, A(ξ) = a + a'Δξ, the global optimum of the
    exponential step min −w(1 − Â²) + Δξ² is Δξ = −w a a' / (w a'² + 1)."""
    return -w * a * a_prime / (w * a_prime**2 + 1.0)


def lemma1_certificate(A_hat, relative_gap: float = 1e-7) -> dict:
    """Lemma 1 at a step's Δξ*: the tightest certificate of (22)-(23) for Â = Â(Δξ*), re-solved
    with Δξ* fixed. For γ = ρ(Â)(1 + relative_gap), W = (Â/γ)W(Â/γ)ᵀ + I gives W ⪰ I and
    (1 − µ)W − ÂWÂᵀ = γ²I ⪰ 0 with µ = 1 − γ², so √(1 − µ) − ρ(Â) = relative_gap · ρ(Â):
    the step's own µ carries the δ·trace W bias, this one only the requested gap. Returns µ,
    the gap, and the least eigenvalues of the certificate matrix and of W − I, as computed."""
    A_hat = np.asarray(A_hat, dtype=float)
    rho = spectral_radius(A_hat)
    if not rho < 1:
        return {"mu": float("nan"), "gap": float("nan"), "certificate_min_eig": float("nan"),
                "w_min_eig_minus_1": float("nan"), "trace_w": float("inf")}
    gamma = rho * (1 + relative_gap) if rho > 0 else relative_gap
    W = solve_discrete_lyapunov(A_hat / gamma, np.eye(len(A_hat)))
    W = 0.5 * (W + W.T)
    lhs = gamma**2 * W - A_hat @ W @ A_hat.T
    return {"mu": float(1 - gamma**2), "gap": float(gamma - rho),
            "certificate_min_eig": float(np.linalg.eigvalsh(0.5 * (lhs + lhs.T)).min()),
            "w_min_eig_minus_1": float(np.linalg.eigvalsh(W).min() - 1), "trace_w": float(np.trace(W))}
