"""Linearized return map data and the figures of merit computed from it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_lyapunov


@dataclass(frozen=True)
class Linearization:
    """x[k+1] = A x[k] + B d[k], c = C x at ξ, with ∂A/∂ξ_k, ∂B/∂ξ_k stacked on axis 0
    (the paper's Ā, B̄ of (23)-(24)), one slice per *free* parameter."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    dA: np.ndarray  # (p, n, n)
    dB: np.ndarray  # (p, n, nd)

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def p(self) -> int:
        return self.dA.shape[0]

    def A_hat(self, dxi: np.ndarray) -> np.ndarray:
        """Â(Δξ) = A + Σ_k Δξ_k ∂A/∂ξ_k, the first-order model of (25)."""
        return self.A + np.tensordot(dxi, self.dA, axes=1)

    def B_hat(self, dxi: np.ndarray) -> np.ndarray:
        return self.B + np.tensordot(dxi, self.dB, axes=1)


def spectral_radius(A: np.ndarray) -> float:
    """ρ(A); inf for a non-finite A (a measured model that fell or missed its fixed point)."""
    if not A.size:
        return 0.0
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if np.all(np.isfinite(A)) else float("inf")


def dominant_eigenvalues(A: np.ndarray, k: int = 4) -> np.ndarray:
    ev = np.linalg.eigvals(A)
    return ev[np.argsort(-np.abs(ev))][:k]


def controllability_gramian(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """W_c solving W_c = A W_c Aᵀ + B Bᵀ (A Schur stable)."""
    return solve_discrete_lyapunov(A, B @ B.T)


def h2_norm(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> float:
    """‖T_dc‖_H2 = sqrt(trace(C W_c Cᵀ)); inf when A is not Schur stable."""
    if spectral_radius(A) >= 1.0:
        return float("inf")
    return float(np.sqrt(max(np.trace(C @ controllability_gramian(A, B) @ C.T), 0.0)))


def peak_gain(A: np.ndarray, horizon: int = 50) -> tuple[float, int]:
    """max_{1≤k≤horizon} ‖A^k‖₂ and its k: how far a perturbation can grow before it decays
    (transient growth, which ρ(A) < 1 does not bound; it depends on the chart of A)."""
    best, k_best, P = 0.0, 0, np.eye(A.shape[0])
    for k in range(1, horizon + 1):
        P = P @ A
        g = float(np.linalg.norm(P, 2))
        if g > best:
            best, k_best = g, k
    return best, k_best
