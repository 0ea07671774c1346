"""The stride-feedback stage: M (bipedctl.control.stride) for a fixed ξ, by an H2 problem.

Reduction chain: the plant at ξ → a two-impact linear system affine in M → an unconstrained
smooth NLP (CasADi expressions, exact gradients) → BFGS (scipy) → M per phase.

The system. a_k, b_k are the post-impact states that start the left and the right stance
of stride k. With D_s(M_s) = D_s(M⁰_s) + V_s (M_s − M⁰_s) S₀,s (PoincarePlant's phase maps,
StancePhase.stride_basis) and the impact Jacobians J_RL, J_LR:

    b_k = H_L a_k + w^b_k + G_L η^L_k,      a_{k+1} = H_R b_k + w^a_k + G_R η^R_k,
    H_L = J_LR D_L,  H_R = J_RL D_R,  G_s = J V_s M_s,

where w are white disturbances of every post-impact state component (Problem 2's d[k],
positions σ_q, rates σ_v) plus the ground's height at the touchdown (σ_h along the phase's
touchdown shift), and η white errors of the start signals z the stride feedback latches
(σ_ηq, σ_ηv): on soft ground the state a phase starts in is not the rigid model's (the
robustness matrix's compliant and MuJoCo cells: 0.1–0.7 rad/s). The cost is the H2 norm²
from (w, η) to the post-impact states, rates weighted by the robot's time √(L/g):

    J(M) = tr(W P_a W) + tr(W P_b W),   P_a = F P_a Fᵀ + H_R Q_b H_Rᵀ + Q_a,   F = H_R H_L,
    P_b = H_L P_a H_Lᵀ + Q_b,   Q_a = Q^a_w + G_R Σ_R G_Rᵀ,   Q_b = Q^b_w + G_L Σ_L G_Lᵀ.

F has the stride map's eigenvalues (and zeros), so ρ(F) = ρ(A); ρ(F) beyond ``max_rho`` is
penalized (the penalty's gradient exact from F's dominant eigenvectors). The η
term is what keeps M modest: without it the rigid figures alone drive M to where the soft
ground's start-state errors make the walk diverge.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as cs
import numpy as np
from scipy.optimize import minimize

from bipedctl.bmi.direct import radius_gradient
from bipedctl.poincare.stride import PoincarePlant

STANCES = ("R", "L")


@dataclass(frozen=True)
class StrideNoise:
    """The white disturbances of the stage's H2 problem (rad, rad/s, m)."""

    impact: tuple[float, float] = (1e-3, 1e-2)  # σ_q, σ_v of every post-impact state component
    ground: float = 2e-3  # σ_h of the touchdown height
    signals: tuple[float, float] = (1e-2, 1e-1)  # σ_ηq, σ_ηv of the latched start signals


@dataclass
class StrideResult:
    stride: dict[str, np.ndarray]
    cost: tuple[float, float]  # J(M⁰), J(M)
    spectral_radius: tuple[float, float]
    iterations: int
    evaluations: int
    status: str
    seconds: float
    history: list[dict] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"cost": {"initial": self.cost[0], "final": self.cost[1]},
                "h2_norm": {"initial": float(np.sqrt(self.cost[0])), "final": float(np.sqrt(self.cost[1]))},
                "spectral_radius": {"initial": self.spectral_radius[0], "final": self.spectral_radius[1]},
                "iterations": self.iterations, "evaluations": self.evaluations, "status": self.status,
                "seconds": self.seconds, "history": self.history}


class StrideProblem:
    """J(M) and ρ(F(M)) of the plant at ξ, as functions of M's free entries p (the
    decentralized pattern of both phases, R then L, row by row)."""

    def __init__(self, plant: PoincarePlant, xi: np.ndarray, noise: StrideNoise, time_scale: float) -> None:
        layout, n = plant.layout, plant.model.n
        ng = len(plant.model.global_variable_names)
        self.pattern = layout.stride_pattern()
        self.index = np.flatnonzero(self.pattern.ravel())
        shape = layout.stride_shape()
        self.M0 = {s: layout.stride.get(s, np.zeros(shape)) for s in STANCES}
        D, V, S0, J, T = {}, {}, {}, {}, {}
        for s in STANCES:
            ph = plant.phases[s]
            D[s] = ph.jacobian(xi, plant.free[:0])[0]
            V[s], S0[s] = ph.stride_basis(xi), ph.stride_signals()
            T[s] = ph.touchdown_shift
        _, J["R"] = plant.impact("R", plant.x_star)  # ends the R phase: starts a
        _, J["L"] = plant.impact("L", plant.phases["L"].end)
        w = np.concatenate([np.ones(n), np.full(n, time_scale)])
        q_w = np.diag(np.concatenate([np.full(n, noise.impact[0] ** 2), np.full(n, noise.impact[1] ** 2)]))
        sig = np.concatenate([np.full(n, noise.signals[0] ** 2), np.full(n, noise.signals[1] ** 2),
                              np.full(ng, noise.signals[0] ** 2), np.full(ng, noise.signals[1] ** 2)])
        p = cs.MX.sym("p", 2 * len(self.index))
        H, Q = {}, {}
        for j, s in enumerate(STANCES):
            M = self._matrix(p[j * len(self.index):(j + 1) * len(self.index)], shape)
            Ds = cs.DM(D[s]) + cs.DM(V[s]) @ (M - cs.DM(self.M0[s])) @ cs.DM(S0[s])
            H[s] = cs.DM(J[s]) @ Ds
            G = cs.DM(J[s] @ V[s]) @ M
            ground = J[s] @ T[s]
            Q[s] = cs.DM(q_w + noise.ground ** 2 * np.outer(ground, ground)) + G @ cs.diag(cs.DM(sig)) @ G.T
        F = H["R"] @ H["L"]
        nx = 2 * n
        Pa = cs.reshape(cs.solve(cs.DM.eye(nx * nx) - cs.kron(F, F),
                                 cs.vec(H["R"] @ Q["L"] @ H["R"].T + Q["R"])), nx, nx)
        Pb = H["L"] @ Pa @ H["L"].T + Q["L"]
        Wd = cs.DM(np.diag(w))
        cost = cs.trace(Wd @ Pa @ Wd) + cs.trace(Wd @ Pb @ Wd)
        G_rho = cs.MX.sym("G_rho", nx, nx)  # ∂ρ/∂F at the current F: ρ's gradient is ⟨G_rho, ∂F/∂p⟩
        self._map = cs.Function("stride_map", [p], [F])
        self._f = cs.Function("stride_h2", [p, G_rho], [cost, cs.gradient(cost, p),
                                                        cs.gradient(cs.sum2(cs.sum1(G_rho * F)), p)])
        self.size, self.nx = 2 * len(self.index), nx
        self._unit = np.eye(nx * nx).reshape(nx * nx, nx, nx)

    def _matrix(self, p, shape) -> cs.MX:
        flat = cs.MX(int(np.prod(shape)), 1)
        for k, i in enumerate(self.index):
            flat[int(i)] = p[k]
        return cs.reshape(flat, shape[1], shape[0]).T  # row by row

    def start(self) -> np.ndarray:
        return np.concatenate([self.M0[s].ravel()[self.index] for s in STANCES])

    def matrices(self, p: np.ndarray) -> dict[str, np.ndarray]:
        out, k = {}, len(self.index)
        for j, s in enumerate(STANCES):
            M = np.zeros(self.pattern.size)
            M[self.index] = p[j * k:(j + 1) * k]
            out[s] = M.reshape(self.pattern.shape)
        return out

    def evaluate(self, p: np.ndarray) -> tuple[float, np.ndarray, float, np.ndarray]:
        """(J, ∂J/∂p, ρ(F), ∂ρ/∂p) at p."""
        rho, g = radius_gradient(np.array(self._map(p)), self._unit)  # ∂ρ/∂F_ij: unit matrices as dA
        cost, grad, grad_rho = self._f(p, g.reshape(self.nx, self.nx))
        return float(cost), np.array(grad).ravel(), rho, np.array(grad_rho).ravel()


def stabilize(problem: StrideProblem, p: np.ndarray, max_rho: float, iterations: int) -> np.ndarray:
    """BFGS on ρ(F(M)) alone from an unstable start, stopped once ρ < max_rho."""
    def fun(p):
        _, _, rho, grad_rho = problem.evaluate(p)
        return rho, grad_rho

    def callback(p):
        if problem.evaluate(p)[2] < max_rho:
            raise StopIteration

    return minimize(fun, p, jac=True, method="BFGS", callback=callback, options={"maxiter": iterations}).x


def design_stride(problem: StrideProblem, max_rho: float = 0.9, iterations: int = 100,
                  on_iteration=None) -> StrideResult:
    """BFGS on J(M) + a quadratic penalty on ρ(F) beyond ``max_rho`` (scaled by J(M⁰)), from
    the layout's M⁰ (from an unstable M⁰, first BFGS on ρ alone down to ``max_rho``; the
    result's initial ρ is M⁰'s, its initial cost that of the stabilized start)."""
    t0 = time.perf_counter()
    p0 = problem.start()
    cost0, _, rho0, _ = problem.evaluate(p0)
    if not rho0 < 1:  # e.g. a stable design with the post-impact correction added: M restores ρ first
        p0 = stabilize(problem, p0, max_rho, iterations)
        cost0, _, rho, _ = problem.evaluate(p0)
        if not rho < 1:
            raise ValueError(f"stride feedback does not stabilize this design (ρ {rho0:.4g} → {rho:.4g})")
    weight = 1e3 * cost0
    count = [0]
    history: list[dict] = []

    seen: dict[bytes, tuple[float, float]] = {}  # (J, ρ) of the points evaluated, for the records

    def fun(p):
        count[0] += 1
        cost, grad, rho, grad_rho = problem.evaluate(p)
        seen[p.tobytes()] = (cost, rho)
        excess = max(0.0, rho - max_rho)
        if not np.isfinite(cost) or rho >= 1:  # no H2 norm beyond ρ = 1: a wall the line search backs off
            return 1e6 * cost0 * (1 + rho), 1e6 * cost0 * grad_rho
        return cost + weight * excess ** 2, grad + 2 * weight * excess * grad_rho

    def figures(p) -> tuple[float, float]:
        return seen.get(p.tobytes()) or problem.evaluate(p)[::2]

    def callback(p):
        cost, rho = figures(p)
        rec = {"iteration": len(history) + 1, "cost": cost, "h2_norm": float(np.sqrt(cost)),
               "spectral_radius": rho, "max_entry": float(np.abs(p).max())}
        history.append(rec)
        if on_iteration:
            on_iteration(rec)

    res = minimize(fun, p0, jac=True, method="BFGS", callback=callback, options={"maxiter": iterations})
    cost, rho = figures(res.x)
    return StrideResult(problem.matrices(res.x), (cost0, cost), (rho0, rho), int(res.nit), count[0],
                        str(res.message), time.perf_counter() - t0, history)
