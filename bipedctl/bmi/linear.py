"""Linearized return map data and the figures of merit computed from it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_lyapunov
from scipy.optimize import minimize_scalar


@dataclass(frozen=True)
class Linearization:
    """x[k+1] = A x[k] + B d[k], c = C x at ξ, with ∂A/∂ξ_k, ∂B/∂ξ_k stacked on axis 0
    (the paper's Ā, B̄ of (23)-(24)), one slice per *free* parameter."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    dA: np.ndarray  # (p, n, n)
    dB: np.ndarray  # (p, n, nd)
    # d[k] = e[k] + s[k] v: white e of unit covariance and, with weight β > 0, a persistent
    # part along the channels' common direction v = 1/√nd, s[k] = a s[k−1] + β√(1 − a²) ε[k]
    # (unit-variance ε; stationary standard deviation β, stride-to-stride correlation a)
    persistent_weight: float = 0.0  # β
    persistent_correlation: float = 0.0  # a

    def h2_system(self) -> Linearization:
        """The system whose H2 norm is this model's: itself for white d, else the model with
        the persistent part's shaping filter appended as one more state ς = s[k−1],

            [x; ς]⁺ = [[A, aBv], [0, a]] [x; ς] + [[B, cBv], [0, c]] [e; ε],  c = β√(1 − a²),

        so that ‖·‖²_H2 = E‖C x‖² under the disturbance model (its sensitivities follow from
        ∂A/∂ξ_k, ∂B/∂ξ_k)."""
        if not self.persistent_weight:
            return self
        a, c = self.persistent_correlation, self.persistent_weight * np.sqrt(1 - self.persistent_correlation**2)
        n, m = self.B.shape
        v = np.full((m, 1), 1 / np.sqrt(m))
        Bv, dBv = self.B @ v, self.dB @ v
        A = np.block([[self.A, a * Bv], [np.zeros((1, n)), np.full((1, 1), a)]])
        B = np.block([[self.B, c * Bv], [np.zeros((1, m)), np.full((1, 1), c)]])
        dA = np.zeros((self.p, n + 1, n + 1))
        dA[:, :n, :n], dA[:, :n, n:] = self.dA, a * dBv
        dB = np.zeros((self.p, n + 1, m + 1))
        dB[:, :n, :m], dB[:, :n, m:] = self.dB, c * dBv
        return Linearization(A, B, np.hstack([self.C, np.zeros((self.C.shape[0], 1))]), dA, dB)

    def h2_norm(self) -> float:
        """‖T_dc‖_H2 under the disturbance model (:meth:`h2_system`)."""
        s = self.h2_system()
        return h2_norm(s.A, s.B, s.C)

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


def eigenvalues(A: np.ndarray) -> np.ndarray:
    """The eigenvalues of A; none for a non-finite A (a measured model that fell or missed
    its fixed point), which pictures and reports then show as missing."""
    return np.linalg.eigvals(A) if A.size and np.all(np.isfinite(A)) else np.zeros(0, dtype=complex)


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


@dataclass(frozen=True)
class StabilityRadius:
    """r(A) = min_{|z| = 1} σ_min(zI − A) at z = e^{iω}, with the singular pair (u, v) there:
    (zI − A)v = r u. r is the smallest ‖Δ‖₂ of a complex Δ with ρ(A + Δ) ≥ 1 (Hinrichsen &
    Pritchard), 1/r the H∞ norm of the resolvent (zI − A)⁻¹; 0 when A is not Schur stable.
    Unlike ρ it sees non-normality: a ρ 0.69 design with ‖A‖ = 57 has r ≈ 0.02."""

    value: float
    omega: float
    u: np.ndarray
    v: np.ndarray


def _smallest_singular(A: np.ndarray, omega: np.ndarray) -> np.ndarray:
    eye = np.eye(len(A))
    return np.linalg.svd(np.exp(1j * omega)[:, None, None] * eye - A, compute_uv=False)[:, -1]


def stability_radius(A: np.ndarray, grid: int = 361) -> StabilityRadius:
    """:class:`StabilityRadius` of A: σ_min(e^{iω}I − A) on ``grid`` frequencies of [0, π]
    (A real: the circle's lower half mirrors the upper), then refined around the least."""
    n = len(A)
    if spectral_radius(A) >= 1:
        return StabilityRadius(0.0, float("nan"), np.zeros(n), np.zeros(n))
    omegas = np.linspace(0.0, np.pi, grid)
    k = int(np.argmin(_smallest_singular(A, omegas)))
    lo, hi = omegas[max(k - 1, 0)], omegas[min(k + 1, grid - 1)]
    best = minimize_scalar(lambda w: float(_smallest_singular(A, np.array([w]))[0]), bounds=(lo, hi),
                           method="bounded", options={"xatol": 1e-10})
    omega = float(best.x)
    U, s, Vh = np.linalg.svd(np.exp(1j * omega) * np.eye(n) - A)
    return StabilityRadius(float(s[-1]), omega, U[:, -1], Vh[-1].conj())
