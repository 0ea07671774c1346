"""Exact first and second derivatives of a BMI step's NLP, computed with dense matrix
products instead of CasADi's scalar (SX) expression graph.

Both step NLPs share one constraint: the lower entries of the Cholesky-reformulated
Lyapunov inequality

    c·W − Â W Âᵀ − B̂ B̂ᵀ − εI − R Rᵀ = 0,   W = W₀ + P Pᵀ,   Â = A + Σ_k Δξ_k ∂A/∂ξ_k,

with c = 1 − µ (exponential step (25)-(28), W₀ = I, no B̂) or c = 1 (H2 step (32)-(36),
W₀ = 0). At n = 17, p = 78 the SX Hessian of the Lagrangian costs ~22 ms per evaluation
and ~8 s to build; the same numbers here cost about a millisecond, because every block
is a handful of n×n products:

* Δξ-Δξ:   −2 tr(Λ ∂A_k W ∂A_lᵀ) − 2 tr(Λ ∂B_k ∂B_lᵀ)   (+ the objective's and η's terms)
* Δξ-P:    −2 ((F_k + F_kᵀ) P)_ab,   F_k = ∂A_kᵀ Λ Â
* µ-P:     −2 (Λ P)_ab
* P-P:     2 S_ac δ_bd,   S = σ S_f + c Λ − Âᵀ Λ Â   (the objective σ f has P-P Hessian 2 S_f ⊗ I)
* R-R:     −2 Λ_ac δ_bd

where Λ is the symmetric matrix of the constraint multipliers (Λ_ij = λ_ij/2 off the
diagonal, since each off-diagonal equation stands for two entries). The sparsity
patterns are CasADi's own (structural, from the SX formulation), so Ipopt sees exactly
the problem it saw before; ``tests/test_bmi_derivatives.py`` checks every entry against
CasADi's AD on random points.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as cs
import numpy as np


@dataclass(frozen=True)
class Layout:
    """Where each block of the NLP lives in x = (Δξ, [µ], [η], lP, [lR]) and g = (lyap, [η row])."""

    n: int
    p: int
    has_mu: bool  # exponential step: c = 1 − µ
    has_eta: bool  # exponential step: η ≥ ‖Δξ‖² as the last constraint
    has_R: bool  # a Cholesky slack R Rᵀ in the Lyapunov equation
    W0: float  # W = W0·I + P Pᵀ

    @property
    def m(self) -> int:
        return self.n * (self.n + 1) // 2

    @property
    def i_mu(self) -> int:
        return self.p

    @property
    def i_eta(self) -> int:
        return self.p + int(self.has_mu)

    @property
    def i_P(self) -> int:
        return self.p + int(self.has_mu) + int(self.has_eta)

    @property
    def i_R(self) -> int:
        return self.i_P + self.m

    @property
    def nx(self) -> int:
        return self.i_R + (self.m if self.has_R else 0)


@dataclass(frozen=True)
class StepData:
    """The numbers a step's derivatives need, parsed from the NLP parameter vector."""

    A: np.ndarray  # (n, n)
    dA: np.ndarray  # (p, n, n)
    B: np.ndarray | None  # (n, nd), H2 only
    dB: np.ndarray | None  # (p, n, nd)
    S_f: np.ndarray  # the objective's P-P weight: f ∋ <S_f, P Pᵀ>
    f_dxi: float  # the objective's Δξ-Δξ Hessian is f_dxi·I
    eps: float | None = None  # the constraints' εI when it is an NLP parameter (else the solver's)


Parser = Callable[[np.ndarray], StepData]


def lower_indices(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the lower-triangle entries of an n×n matrix, column-major: the
    order of every Cholesky factor's variables and of the Lyapunov equations in the NLPs."""
    pairs = [(i, j) for j in range(n) for i in range(j, n)]
    return np.array([i for i, _ in pairs]), np.array([j for _, j in pairs])


class LyapunovDerivatives:
    """jac_g and hess_lag of one step NLP as numpy, for ``nlpsol``'s options of those names."""

    def __init__(self, layout: Layout, parse: Parser, eps: float) -> None:
        self.lay, self._parse, self.eps = layout, parse, eps
        self._parsed: tuple[np.ndarray, StepData] | None = None
        self.I, self.J = lower_indices(layout.n)

    def parse(self, params: np.ndarray) -> StepData:
        """The step data of ``params``, parsed once per solve (Ipopt calls with the same p)."""
        if self._parsed is None or not np.array_equal(self._parsed[0], params):
            self._parsed = (np.array(params), self._parse(params))
        return self._parsed[1]

    def _unpack(self, x: np.ndarray, params: np.ndarray):
        lay, n = self.lay, self.lay.n
        d = self.parse(params)
        dxi = x[:lay.p]
        P = np.zeros((n, n))
        P[self.I, self.J] = x[lay.i_P:lay.i_P + lay.m]
        R = np.zeros((n, n))
        if lay.has_R:
            R[self.I, self.J] = x[lay.i_R:lay.i_R + lay.m]
        c = 1.0 - x[lay.i_mu] if lay.has_mu else 1.0
        A_hat = d.A + np.tensordot(dxi, d.dA, axes=1)
        B_hat = None if d.B is None else d.B + np.tensordot(dxi, d.dB, axes=1)
        W = lay.W0 * np.eye(n) + P @ P.T
        return d, dxi, P, R, c, A_hat, B_hat, W

    def constraints_and_jacobian(self, x: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """g(x) and the dense ∂g/∂x."""
        lay, I, J = self.lay, self.I, self.J
        d, dxi, P, R, c, A_hat, B_hat, W = self._unpack(x, params)
        eps = self.eps if d.eps is None else d.eps
        lyap = c * W - A_hat @ W @ A_hat.T - eps * np.eye(lay.n) - R @ R.T
        if B_hat is not None:
            lyap -= B_hat @ B_hat.T
        g = [lyap[I, J]]
        jac = np.zeros((lay.m + int(lay.has_eta), lay.nx))
        M = d.dA @ (W @ A_hat.T)  # ∂A_k W Âᵀ
        if B_hat is not None:
            M = M + d.dB @ B_hat.T
        jac[:lay.m, :lay.p] = -(M[:, I, J] + M[:, J, I]).T
        if lay.has_mu:
            jac[:lay.m, lay.i_mu] = -W[I, J]
        a, b = I[None, :], J[None, :]  # column (a, b): the entry P_ab (or R_ab)
        Ia, Ja = I[:, None] == a, J[:, None] == a
        Q = A_hat @ P
        dP = c * (Ia * P[J[:, None], b] + P[I[:, None], b] * Ja)
        dP -= A_hat[I[:, None], a] * Q[J[:, None], b] + Q[I[:, None], b] * A_hat[J[:, None], a]
        jac[:lay.m, lay.i_P:lay.i_P + lay.m] = dP
        if lay.has_R:
            jac[:lay.m, lay.i_R:] = -(Ia * R[J[:, None], b] + R[I[:, None], b] * Ja)
        if lay.has_eta:
            g.append([x[lay.i_eta] - dxi @ dxi])
            jac[lay.m, :lay.p] = -2 * dxi
            jac[lay.m, lay.i_eta] = 1.0
        return np.concatenate(g), jac

    def hessian(self, x: np.ndarray, params: np.ndarray, sigma: float, lam: np.ndarray) -> np.ndarray:
        """The dense Hessian of σ f + λᵀ g (blocks in the module docstring)."""
        lay, n, p, m = self.lay, self.lay.n, self.lay.p, self.lay.m
        d, dxi, P, R, c, A_hat, B_hat, W = self._unpack(x, params)
        L = np.zeros((n, n))
        L[self.I, self.J] = lam[:m]
        Lam = 0.5 * (L + L.T)
        H = np.zeros((lay.nx, lay.nx))
        flat = d.dA.reshape(p, -1)
        Hxx = -2 * (Lam @ d.dA @ W).reshape(p, -1) @ flat.T
        if d.dB is not None:
            Hxx -= 2 * (Lam @ d.dB).reshape(p, -1) @ d.dB.reshape(p, -1).T
        Hxx += (sigma * d.f_dxi - (2 * lam[m] if lay.has_eta else 0.0)) * np.eye(p)
        H[:p, :p] = 0.5 * (Hxx + Hxx.T)
        F = d.dA.transpose(0, 2, 1) @ (Lam @ A_hat)
        GP = (F + F.transpose(0, 2, 1)) @ P
        sP = slice(lay.i_P, lay.i_P + lay.m)
        H[:p, sP] = -2 * GP[:, self.I, self.J]
        if lay.has_mu:
            H[lay.i_mu, sP] = -2 * (Lam @ P)[self.I, self.J]
        S = sigma * d.S_f + c * Lam - A_hat.T @ Lam @ A_hat
        same_col = self.J[:, None] == self.J[None, :]
        H[sP, sP] = 2 * S[self.I[:, None], self.I[None, :]] * same_col
        if lay.has_R:
            H[lay.i_R:, lay.i_R:] = -2 * Lam[self.I[:, None], self.I[None, :]] * same_col
        return np.triu(H) + np.triu(H, 1).T


class _NumpyFunction(cs.Callback):
    """A CasADi Function evaluated by numpy, with fixed output sparsity patterns."""

    def __init__(self, name: str, ins: list[cs.Sparsity], outs: list[cs.Sparsity],
                 names: tuple[list[str], list[str]], fn: Callable[..., list[np.ndarray]]) -> None:
        cs.Callback.__init__(self)
        self._ins, self._outs, self._fn, self._names = ins, outs, fn, names
        self._nz = [np.array(s.get_triplet()).reshape(2, -1) for s in outs]
        self.construct(name, {})

    def get_n_in(self) -> int:
        return len(self._ins)

    def get_n_out(self) -> int:
        return len(self._outs)

    def get_sparsity_in(self, i: int) -> cs.Sparsity:
        return self._ins[i]

    def get_sparsity_out(self, i: int) -> cs.Sparsity:
        return self._outs[i]

    def get_name_in(self, i: int) -> str:
        return self._names[0][i]

    def get_name_out(self, i: int) -> str:
        return self._names[1][i]

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg, res) -> int:
        # copy-free: the inputs and outputs are CasADi's own nonzero buffers (column-major)
        dense = self._fn(*[np.frombuffer(a, dtype=np.float64) for a in arg])
        for buf, (r, c), M in zip(res, self._nz, dense, strict=True):
            if buf is None:  # an output the caller does not want
                continue
            np.frombuffer(buf, dtype=np.float64)[:] = M[r, c] if M.ndim == 2 else M[r]
        return 0


def nlp_derivatives(nlp: dict, deriv: LyapunovDerivatives) -> dict:
    """nlpsol options {"jac_g", "hess_lag"} backed by ``deriv``, with the SX NLP's own
    structural sparsity. The returned Function objects must stay referenced while the
    solver lives (they are kept in the returned dict: keep it)."""
    x, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
    lam_f, lam_g = cs.SX.sym("lam_f"), cs.SX.sym("lam_g", g.shape[0])
    jac_sp = cs.jacobian_sparsity(g, x)
    lag = lam_f * f + cs.dot(lam_g, g)
    hess_sp = cs.triu(cs.jacobian_sparsity(cs.gradient(lag, x), x))
    ins = [cs.Sparsity.dense(x.shape[0]), cs.Sparsity.dense(p.shape[0])]
    jac = _NumpyFunction("nlp_jac_g", ins, [cs.Sparsity.dense(g.shape[0]), jac_sp],
                         (["x", "p"], ["g", "jac_g_x"]),
                         lambda xv, pv: list(deriv.constraints_and_jacobian(xv, pv)))
    hess = _NumpyFunction("nlp_hess_l", ins + [cs.Sparsity.dense(1), cs.Sparsity.dense(g.shape[0])],
                          [hess_sp], (["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
                          lambda xv, pv, lf, lg: [deriv.hessian(xv, pv, float(lf[0]), lg)])
    return {"jac_g": jac, "hess_lag": hess}
