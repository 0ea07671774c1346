"""Stride feedback: a once-per-step update of the references (beyond the paper's (17)-(18)).

At the start of each phase, subsystem i latches its own start signals z_i(x₀) = (q_i, q̇_i,
ψ_i, ψ̇_i) and, for the rest of the phase, offsets its raw errors by

    e_c = s(σ) M_i δz_i,   ė_c = ṡ M_i δz_i,   δz_i = z_i(x₀) − z_i(x₀*),
    σ = (θ − θ₀) / (θ_end − θ_start),   s = 1 − b(σ),

with b the quintic of bipedctl.control.correction: s rises from 0 at the phase start (no
torque at the impact itself, where the contact is least certain) to 1 at its end, so the
full shift acts where the swing leg lands. It is event-based feedback of the kind HZD
practice uses for foot placement, here with a matrix M_i per subsystem and phase that the
``stride`` design stage (bipedctl.bmi.stride) chooses. On the orbit δz = 0, so the orbit
stays invariant for every M (Assumption 4); M_i reads only subsystem i's signals, so the law
stays decentralized.
"""

from __future__ import annotations

import casadi as cs
import numpy as np

from bipedctl.control.correction import blend
from bipedctl.model.robot import RobotModel


def ramp(sigma, clip=np.clip):
    """(s(σ), s'(σ)) = (1 − b(σ), −b'(σ)): 0 at the phase start, 1 at its end, C² at both."""
    b, db = blend(sigma, clip)
    return 1 - b, -db


def start_signals(model: RobotModel) -> cs.Function:
    """z(q, q̇) = (q, q̇, ψ, ψ̇): every signal a subsystem may latch (its own rows of them)."""
    n = model.n
    q, v = cs.MX.sym("q", n), cs.MX.sym("v", n)
    psi = model.global_variables(q)
    rates = cs.jtimes(psi, q, v) if psi.shape[0] else psi
    return cs.Function("start_signals", [q, v], [cs.vertcat(q, v, psi, rates)])


def start_signal_jacobian(model: RobotModel, x0: np.ndarray) -> np.ndarray:
    """S₀ = ∂z/∂x at x₀ ((2n + 2nψ) × 2n): δz = S₀ δx₀ to first order."""
    n = model.n
    q, v = cs.MX.sym("q", n), cs.MX.sym("v", n)
    z = start_signals(model)(q, v)
    jac = cs.Function("dz", [q, v], [cs.jacobian(z, cs.vertcat(q, v))])
    return np.array(jac(x0[:n], x0[n:]), dtype=float)
