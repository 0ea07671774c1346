"""The contact guard: torques kept consistent with the stance foot's contact (beyond the paper).

The hybrid model assumes the stance foot neither lifts nor slips: its ground reaction F stays
in the friction cone, F_z > 0 and |F_t| ≤ µ F_z. The paper's law (17)-(18) does not see F. Off
the orbit it can break that assumption: after a late impact the output rates jump, the PD
torque kd·ė spikes, and on the default 3D gait a 0.01 rad/s start perturbation turns the
post-impact normal force from +750 N to −360 N (the robot then falls in the first step).

In the pinned stance model q̈ = M⁻¹(Bu − h), and F is affine in q̈, so F(u) = F₀ + G u with
F₀ = F(q, q̇, −M⁻¹h) and G = (∂F/∂q̈) M⁻¹B. Where F(u) leaves

    F_z ≥ f_min,   |F_t| ≤ µ_g F_z,

the guard raises F_z to f_min, shrinks F_t radially onto the cone, and changes u by the least
torque (in norm) that gives that force. Where both hold it returns u itself, so along the
orbit, where F keeps a margin, the law, the orbit and the Poincaré map's Jacobians A(ξ), B(ξ)
are the paper's: the BMI design is unchanged and the guard only acts on walks away from it.

Unlike the decentralized law it reads the whole state (F₀ and G come from the full model): it
is a robot-level supervisor, not something a prosthesis could run on its own measurements.
"""

from __future__ import annotations

import casadi as cs
import numpy as np

from bipedctl.model.robot import PinnedModel


def ground_force_affine(pinned: PinnedModel, B: np.ndarray, q: cs.MX, v: cs.MX) -> tuple[cs.MX, cs.MX]:
    """(F₀, G) with F(u) = F₀ + G u the stance foot's ground reaction under torques u."""
    M = pinned.mass_matrix(q)
    a0 = cs.solve(M, -pinned.bias(q, v))
    n = q.shape[0]
    qs, vs, a = cs.MX.sym("q", n), cs.MX.sym("v", n), cs.MX.sym("a", n)
    dF = cs.Function("dF_dqdd", [qs, vs, a], [cs.jacobian(pinned.grf(qs, vs, a), a)])
    return pinned.grf(q, v, a0), dF(q, v, cs.DM.zeros(n)) @ cs.solve(M, cs.DM(B))


def contact_slack(F: cs.MX, normal_min: float, friction: float) -> cs.MX:
    """(F_z − f_min, µ_g F_z − |F_t|): both ≥ 0 where the guard leaves the torques alone."""
    return cs.vertcat(F[2] - normal_min, friction * F[2] - cs.norm_2(F[:2]))


def guarded(u: cs.MX, F0: cs.MX, G: cs.MX, normal_min: float, friction: float) -> cs.MX:
    """u changed by the least torque that takes F(u) to F̄: F_z raised to f_min, then F_t
    shrunk radially onto the cone |F_t| ≤ µ_g F_z (δu = Gᵀ(GGᵀ)⁻¹(F̄ − F), G of full row
    rank; a planar robot's zero lateral row stays zero). u itself, bit for bit, where both
    conditions hold."""
    F = F0 + G @ u
    Fz = cs.fmax(F[2], normal_min)
    t = cs.norm_2(F[:2])
    shrink = cs.fmin(1, friction * Fz / cs.fmax(t, 1e-12 * normal_min))
    target = cs.vertcat(shrink * F[:2], Fz)
    GG = G @ G.T
    ridge = 1e-12 * cs.trace(GG) * cs.DM.eye(3)  # the planar robot's lateral row of G is zero
    return u + G.T @ cs.solve(GG + ridge, target - F)


def orbit_slack(model, orbit, normal_force: float, friction: float) -> tuple[float, str, float]:
    """The guard's least slack along the orbit, min over nodes of contact_slack(F(u*)) / m g,
    with the phase and the fraction of its θ range where it occurs: > 0 means the guard is
    inactive on the orbit (and near it), so the design's A(ξ), B(ξ) are the paper's."""
    weight = model.weight
    n = model.n
    worst = (np.inf, "R", 0.0)
    for s in ("R", "L"):
        ph = orbit.phase(s)
        x = cs.MX.sym("x", 2 * n)
        F0, G = ground_force_affine(model.pinned(s), model.input_matrix, x[:n], x[n:])
        slack = cs.Function("slack", [x], [contact_slack(F0 + G @ ph.law(x[:n]), normal_force * weight,
                                                         friction) / weight])
        values = np.array(slack.map(ph.nodes.shape[1])(ph.nodes)).min(axis=0)
        k = int(np.argmin(values))
        if values[k] < worst[0]:
            worst = (float(values[k]), s, k / (len(values) - 1))
    return worst
