"""Physics checks of a built model on random states (``bipedctl robot check``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from bipedctl.model.robot import OTHER, STANCES, RobotModel


@dataclass(frozen=True)
class Check:
    name: str
    passed: bool
    detail: str


def _arr(x) -> np.ndarray:
    return np.array(x, dtype=float).ravel()


def run_checks(model: RobotModel, samples: int = 20, seed: int = 0) -> list[Check]:
    rng = np.random.default_rng(seed)
    n = model.n
    states = [(rng.uniform(-0.5, 0.5, n), rng.uniform(-1, 1, n)) for _ in range(samples)]
    checks = []
    for s in STANCES:
        worst_sym, min_eig = 0.0, np.inf
        for q, _ in states:
            M = np.array(model.pinned(s).mass_matrix(q))
            worst_sym = max(worst_sym, float(np.abs(M - M.T).max()))
            min_eig = min(min_eig, float(np.linalg.eigvalsh(M)[0]))
        checks.append(Check(f"M_{s} symmetric positive definite", worst_sym < 1e-10 and min_eig > 0,
                            f"max|M-Mᵀ| = {worst_sym:.1e}, min eig = {min_eig:.3e}"))
        checks.append(_energy_check(model, s, states[0]))
        worst_v, worst_p = 0.0, 0.0
        for q, qd in states:
            qdp, impulse, _ = (_arr(a) for a in model.pinned(s).impact(q, qd))
            worst_v = max(worst_v, _impulse_residual(model, s, q, qd, qdp, impulse))
            jump = model.total_mass * (_arr(model.pinned(OTHER[s]).com(q, qdp)[1])
                                       - _arr(model.pinned(s).com(q, qd)[1]))
            worst_p = max(worst_p, float(np.abs(jump - impulse)[_rows(model)].max()))
        checks.append(Check(f"impact {s}→{OTHER[s]}: M_e Δq̇_e = J_newᵀ Λ", worst_v < 1e-8,
                            f"max residual = {worst_v:.1e} N·m·s"))
        checks.append(Check(f"impact {s}→{OTHER[s]}: momentum jump = impulse", worst_p < 1e-8,
                            f"max error = {worst_p:.1e} N·s"))
    return checks


def _impulse_residual(model: RobotModel, s: str, q, qd, qd_plus, impulse) -> float:
    """max |M_e (q̇_e⁺ − q̇_e⁻) − J_newᵀ Λ| over every floating-base row, q̇_e⁺ being the floating
    velocity with the new stance foot at rest: the whole impact (45), not only its momentum."""
    qe, qde_minus = (_arr(a) for a in model.pinned(s).base(q, qd))
    qde_plus = _arr(model.pinned(OTHER[s]).base(q, qd_plus)[1])
    J_new = np.array(model.floating.foot_jacobian(qe, OTHER[s]))[_rows(model)]
    lam = impulse[_rows(model)]
    return float(np.abs(np.array(model.floating.mass_matrix(qe)) @ (qde_plus - qde_minus) - J_new.T @ lam).max())


def _rows(model: RobotModel) -> list[int]:
    return [{"x": 0, "y": 1, "z": 2}[a] for a in model.spec.base.translation]


def _energy_check(model: RobotModel, s: str, state) -> Check:
    n = model.n
    fd = model.pinned(s).forward_dynamics
    u0 = np.zeros(len(model.actuators))
    x0 = np.concatenate([0.4 * state[0], 0.5 * state[1]])

    def energy(x):
        T, V = model.pinned(s).energy(x[:n], x[n:])
        return float(T) + float(V), float(T)

    sol = solve_ivp(lambda _t, x: np.concatenate([x[n:], _arr(fd(x[:n], x[n:], u0))]),
                    (0, 0.5), x0, method="DOP853", rtol=1e-12, atol=1e-12)
    E0, T0 = energy(x0)
    drift = max(abs(energy(x)[0] - E0) for x in sol.y.T) / (abs(E0) + T0)
    return Check(f"energy conserved, unactuated stance {s} (0.5 s)", sol.success and drift < 1e-8,
                 f"relative drift = {drift:.1e}")
