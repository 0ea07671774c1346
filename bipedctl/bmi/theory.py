"""Closed-form results of Section VI used as checks and diagnostics."""

from __future__ import annotations

import numpy as np
from scipy.linalg import cdf2rdf, solve_discrete_lyapunov

from bipedctl.bmi.linear import spectral_radius


def theorem1_step(a: float, a_prime: float, w: float) -> float:
    """Theorem 1, (41): for n = 1, A(ξ) = a + a'Δξ, the global optimum of the
    exponential step min −w(1 − Â²) + Δξ² is Δξ = −w a a' / (w a'² + 1)."""
    return -w * a * a_prime / (w * a_prime**2 + 1.0)


def lemma1_certificate(A_hat, relative_gap: float = 1e-7) -> dict:
    """Lemma 1 at a step's Δξ*: the tightest certificate of (22)-(23) for Â = Â(Δξ*), re-solved
    with Δξ* fixed. For γ = ρ(Â)(1 + relative_gap) and M = Â/γ, W = MWMᵀ + I gives W ⪰ I and
    (1 − µ)W − ÂWÂᵀ = γ²I ⪰ 0 with µ = 1 − γ², so √(1 − µ) − ρ(Â) = relative_gap · ρ(Â):
    the step's own µ carries the δ·trace W bias, this one only the requested gap.

    At a gap of 1e-7 W is huge (3D steps: trace 2e9–7e10), and γ²W − ÂWÂᵀ formed from it
    loses every digit (its least eigenvalue came out −245 where it is γ² ≈ 0.1). The
    inequalities are invariant under congruence, so they are solved and checked in the chart
    of Â's real eigenvectors, Â = T D T⁻¹ (D real block diagonal; the original chart where T
    is near singular): W_D = (D/γ)W_D(D/γ)ᵀ + I, and W = T W_D Tᵀ / σ_min(T)² satisfies
    W ⪰ λ_min(W_D) I and (1 − µ)W − ÂWÂᵀ = T L Tᵀ / σ_min(T)² ⪰ λ_min(L) I (λ_min(L) ≥ 0)
    with L = γ²W_D − DW_DDᵀ. Returns µ, the gap, those lower bounds (``certificate_min_eig`` =
    λ_min(L), ``w_min_eig_minus_1`` = λ_min(W_D) − 1), tr W, the chart's condition number
    and its residual ‖ÂT − TD‖ / (‖Â‖‖T‖)."""
    A_hat = np.asarray(A_hat, dtype=float)
    rho = spectral_radius(A_hat)
    if not rho < 1:
        return {"mu": float("nan"), "gap": float("nan"), "certificate_min_eig": float("nan"),
                "w_min_eig_minus_1": float("nan"), "trace_w": float("inf"), "chart_condition": float("nan"),
                "chart_residual": float("nan")}
    gamma = rho * (1 + relative_gap) if rho > 0 else relative_gap
    D, T = cdf2rdf(*np.linalg.eig(A_hat))
    sigma = np.linalg.svd(T, compute_uv=False)
    if sigma[0] > 1e8 * sigma[-1]:  # (nearly) defective: no better chart than the given one
        D, T, sigma = A_hat, np.eye(len(A_hat)), np.ones(len(A_hat))
    W_D = solve_discrete_lyapunov(D / gamma, np.eye(len(A_hat)))
    W_D = 0.5 * (W_D + W_D.T)
    L = gamma**2 * W_D - D @ W_D @ D.T
    return {"mu": float(1 - gamma**2), "gap": float(gamma - rho),
            "certificate_min_eig": float(np.linalg.eigvalsh(0.5 * (L + L.T)).min()),
            "w_min_eig_minus_1": float(np.linalg.eigvalsh(W_D).min() - 1),
            "trace_w": float(np.trace(T @ W_D @ T.T)) / sigma[-1] ** 2,
            "chart_condition": float(sigma[0] / sigma[-1]),
            "chart_residual": float(np.linalg.norm(A_hat @ T - T @ D) / (np.linalg.norm(A_hat) * sigma[0]))}
