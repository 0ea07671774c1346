"""The feedforward law u*(θ) and the production integrator of one stance phase.

The integrator is fixed-step RK4 in time. The orbit is the RK4 trajectory of the
feedforward-only dynamics ẋ = f_s(x) + g_s(x) u*(θ(q)) on the same grid the Poincaré
stage uses, so it is a fixed point of the discrete map by construction.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import casadi as cs
import numpy as np

from bipedctl.model.robot import RobotModel


def bezier(alpha, s):
    """Σ_k α[:, k] C(d, k) s^k (1 − s)^(d−k) for a coefficient matrix α (m × (d+1))."""
    d = alpha.shape[1] - 1
    basis = [comb(d, k) * s**k * (1 - s) ** (d - k) for k in range(d + 1)]
    out = alpha[:, 0] * basis[0]
    for k in range(1, d + 1):
        out = out + alpha[:, k] * basis[k]
    return out


@dataclass(frozen=True)
class FeedforwardLaw:
    """u*(θ) = Bézier_α(s), s = (θ − θ⁺)/(θ⁻ − θ⁺), θ = c·q (one stance phase)."""

    alpha: np.ndarray  # (m, d+1)
    c: np.ndarray  # (n,)
    theta_range: tuple[float, float]  # (θ⁺ at the phase start, θ⁻ at its end)

    def phase(self, q):
        th0, th1 = self.theta_range
        return (cs.dot(cs.DM(self.c), q) - th0) / (th1 - th0)

    def __call__(self, q):
        return bezier(cs.DM(self.alpha), self.phase(q))


def rk4(f, x, h):
    """The project's one explicit RK4 step, of ẋ = f(x, j) with j the stage (0–3; the closed
    loop evaluates its feedback about the reference's own stage points). Numeric or symbolic
    x. Returns (x_next, the stage points z_j, the slopes k_j). The gait NLP's implicit stage
    accelerations and the map's tangent recursion are this step's collocation form and its
    derivative."""
    z1 = x
    k1 = f(z1, 0)
    z2 = x + h / 2 * k1
    k2 = f(z2, 1)
    z3 = x + h / 2 * k2
    k3 = f(z3, 2)
    z4 = x + h * k3
    k4 = f(z4, 3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), (z1, z2, z3, z4), (k1, k2, k3, k4)


def rk4_step(f, x, h):
    """x after one RK4 step of ẋ = f(x)."""
    return rk4(lambda xs, _: f(xs), x, h)[0]


def feedforward_rhs(model: RobotModel, stance: str, law: FeedforwardLaw, du=0):
    """ẋ = f_s(x) + g_s(x)(u*(θ) + du), du a constant torque offset (0 by default)."""
    n = model.n
    fd = model.pinned(stance).forward_dynamics

    def f(x):
        return cs.vertcat(x[n:], fd(x[:n], x[n:], law(x[:n]) + du))

    return f


def phase_map(model: RobotModel, stance: str, law: FeedforwardLaw, steps: int) -> cs.Function:
    """(x0, T, du) ↦ x(T) after ``steps`` RK4 steps of h = T/steps with the torques
    u*(θ) + du (du constant, e.g. 0; MX, differentiable)."""
    n2, m = 2 * model.n, len(model.actuators)
    x, h, du = cs.MX.sym("x", n2), cs.MX.sym("h"), cs.MX.sym("du", m)
    step = cs.Function("step", [x, h, du], [rk4_step(feedforward_rhs(model, stance, law, du), x, h)])
    acc = step.mapaccum("acc", steps, [0], [0])
    x0, T, du0 = cs.MX.sym("x0", n2), cs.MX.sym("T"), cs.MX.sym("du", m)
    xs = acc(x0, cs.repmat(T / steps, 1, steps), cs.repmat(du0, 1, steps))
    return cs.Function(f"phase_{stance}", [x0, T, du0], [xs[:, -1], xs], ["x0", "T", "du"], ["xT", "traj"])
