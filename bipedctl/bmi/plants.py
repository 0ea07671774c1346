"""Matrix plants for testing and benchmarking the BMI core without a robot."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bipedctl.bmi.linear import Linearization


@dataclass
class MatrixPlant:
    """A(ξ) = A0 + Σ ξ_k A_k + Σ ξ_k² Q_k (likewise B); the quadratic part (optional)
    makes the first-order model of (25) inexact, as in a real return map."""

    A0: np.ndarray
    dA: np.ndarray  # (p, n, n)
    B0: np.ndarray
    dB: np.ndarray  # (p, n, nd)
    C: np.ndarray
    free: np.ndarray
    qA: np.ndarray | None = None
    qB: np.ndarray | None = None

    def __call__(self, xi: np.ndarray) -> Linearization:
        A = self.A0 + np.tensordot(xi, self.dA, axes=1)
        B = self.B0 + np.tensordot(xi, self.dB, axes=1)
        gA, gB = self.dA.copy(), self.dB.copy()
        if self.qA is not None:
            A = A + np.tensordot(xi**2, self.qA, axes=1)
            gA = gA + 2 * xi[:, None, None] * self.qA
        if self.qB is not None:
            B = B + np.tensordot(xi**2, self.qB, axes=1)
            gB = gB + 2 * xi[:, None, None] * self.qB
        return Linearization(A, B, self.C, gA[self.free], gB[self.free])

    @classmethod
    def random(cls, n: int, p: int, *, rho: float, nd: int | None = None, nc: int = 3,
               sigma: float = 0.1, quadratic: float = 0.0, seed: int = 0) -> MatrixPlant:
        """A random family with ρ(A0) = rho and sensitivities ~ N(0, sigma²)."""
        rng = np.random.default_rng(seed)
        A0 = rng.normal(size=(n, n))
        A0 *= rho / np.max(np.abs(np.linalg.eigvals(A0)))
        nd = n if nd is None else nd
        qA = quadratic * rng.normal(size=(p, n, n)) if quadratic else None
        return cls(A0, sigma * rng.normal(size=(p, n, n)), rng.normal(size=(n, nd)) * 0.3,
                   sigma * 0.3 * rng.normal(size=(p, n, nd)), rng.normal(size=(nc, n)),
                   np.arange(p), qA=qA)


def block_diagonal(blocks: list[np.ndarray]) -> np.ndarray:
    """diag(M_1, …, M_m); each block may also carry a leading parameter axis (p, r, c)."""
    lead = blocks[0].shape[:-2]
    rows, cols = sum(b.shape[-2] for b in blocks), sum(b.shape[-1] for b in blocks)
    out = np.zeros(lead + (rows, cols))
    r = c = 0
    for b in blocks:
        out[..., r: r + b.shape[-2], c: c + b.shape[-1]] = b
        r, c = r + b.shape[-2], c + b.shape[-1]
    return out


@dataclass
class StackedPlant:
    """Several models of one closed loop sharing ξ (e.g. the rigid stride map and those of
    soft-contact simulators), as one plant: A = diag(A_j), B = diag(B_j), C = diag(C_j).

    Then ρ(A) = max_j ρ(A_j) and ‖T_dc‖²_H2 = Σ_j ‖T_j‖²_H2, so the exponential step (25)
    with this A gives one Δξ and one common margin µ with (1−µ)W − ÂWÂᵀ ⪰ 0 certifying every
    model at once (a block-diagonal W, one W_j per model, is one of its solutions), and the
    H2 step bounds the sum of the models' H2 norms. ``names`` label the models; ``weights``
    w_j scale each model's B (‖T_dc‖²_H2 = Σ_j w_j² ‖T_j‖²_H2; default 1)."""

    plants: list
    names: list[str]
    weights: list[float] | None = None

    @property
    def free(self) -> np.ndarray:
        return self.plants[0].free

    def models(self, xi: np.ndarray) -> list[Linearization]:
        return [p(xi) for p in self.plants]

    def model_block(self, A: np.ndarray, j: int) -> np.ndarray:
        """Model j's diagonal block A_j of a stacked state matrix A from :meth:`__call__`."""
        start = sum(self._sizes[:j])
        return A[start: start + self._sizes[j], start: start + self._sizes[j]]

    def __call__(self, xi: np.ndarray) -> Linearization:
        lins = self.models(xi)
        self._sizes = [ln.A.shape[0] for ln in lins]  # the blocks' layout, for model_block
        w = np.ones(len(lins)) if self.weights is None else self.weights
        pairs = list(zip(w, lins, strict=True))
        return Linearization(block_diagonal([ln.A for ln in lins]), block_diagonal([wj * ln.B for wj, ln in pairs]),
                             block_diagonal([ln.C for ln in lins]), block_diagonal([ln.dA for ln in lins]),
                             block_diagonal([wj * ln.dB for wj, ln in pairs]))
