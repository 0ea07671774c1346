"""Within-step contact margins of the closed loop, and how small a disturbance closes them.

Along stance phase s of the orbit the stance foot carries F(t) = (F_t, F_n) (tangential,
normal). Its margins are the friction margin m_µ = µ F_n − ‖F_t‖ and the normal force F_n.
A perturbation d of the post-impact velocities (the channels of d[k], Problem 2) moves the
state at node k by Φ_k B₀ d (Φ_k = ∂x_k/∂x_0 of the production map's steps, B₀ the channel
columns); read at the same phase θ as node k (P_k, :func:`same_phase`), a margin m moves by
∇m · dF_k P_k Φ_k B₀ d with dF_k = ∂F/∂x + ∂F/∂q̈ ∂q̈/∂x. So, to first order, the smallest
‖d‖ that closes m at node k is

    d_k = m(x_k) / ‖∇m · dF_k P_k Φ_k B₀‖,

and min_k d_k is the size of the worst post-impact velocity error the step survives (the
same with B₀ = I: any post-impact state error, positions too). On the 3D soft-landing
gait's exp design velocity errors of 0.34–0.35 rad/s close the friction cone, and state
errors of 0.037 (right stance) and 0.050 (left), both right at the start of the step. A
state-output H2 design, whose stride map is 6× quieter (H2 67 → 6.5), has 0.021 and, in
the left stance, velocity errors of 0.14 rad/s at 0.156 s: its rigid walk under d[k] of
1e-2 rad/s left the cone 0.154 s into a left step. These are first-order figures.

Under white d[k] the section state settles at a covariance Σ (Σ − AΣAᵀ = BBᵀ), and every
margin then spreads with it: :func:`disturbance_tolerance` is the d[k] std at which the
worst margin's spread equals the margin (first order: on the 3D walk-scale designs their
rigid walks under d[k] begin to fall near it, yet a design with twice the figure fell alike).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import casadi as cs
import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from bipedctl.bmi.linear import Linearization, spectral_radius
from bipedctl.poincare.stride import PoincarePlant


@dataclass
class StepMargins:
    """Per stance phase: the orbit's smallest margins and the smallest post-impact errors that
    close them, to first order: d in the velocity channels of d[k] [rad/s], or any error
    of the post-impact state on the section (positions and velocities mixed, as the chart's
    norm), with the time into the phase where it happens."""

    stance: str
    friction_margin: float  # min over the phase of µ F_n − ‖F_t‖ on the orbit [N]
    normal_force: float  # min over the phase of F_n on the orbit [N]
    friction_closing: float
    friction_closing_time: float
    normal_closing: float
    normal_closing_time: float
    friction_closing_state: float
    friction_closing_state_time: float
    normal_closing_state: float
    normal_closing_state_time: float

    def as_dict(self) -> dict:
        return asdict(self)


def _force_jacobians(plant: PoincarePlant, stance: str) -> cs.Function:
    """x, q̈ ↦ F, ∂F/∂x, ∂F/∂q̈ of the stance foot's ground reaction."""
    n = plant.model.n
    x, a = cs.MX.sym("x", 2 * n), cs.MX.sym("a", n)
    F = plant.model.pinned(stance).grf(x[:n], x[n:], a)
    return cs.Function("grf_jacobians", [x, a], [F, cs.jacobian(F, x), cs.jacobian(F, a)])


def same_phase(f: np.ndarray, c: np.ndarray) -> np.ndarray:
    """P = I − f cᵀ/(c·f): a state offset read at the same phase θ = c·x rather than at the
    same time (the law is θ-based; at a fixed time, a walk that is merely 1% faster is
    already past the orbit's end of step, and the fixed-time margins mostly measure that:
    on the 3D soft-landing design they were 5× smaller)."""
    return np.eye(f.size) - np.outer(f, c) / (c @ f)


def margin_gradients(F: np.ndarray, friction: float) -> tuple[float, np.ndarray, float, np.ndarray]:
    """(m_µ, ∇m_µ, F_n, ∇F_n) at the force F = (F_t..., F_n)."""
    ft, fn = F[:-1], F[-1]
    t = np.linalg.norm(ft)
    g_mu = np.concatenate([-ft / t if t > 0 else np.zeros_like(ft), [friction]])
    g_n = np.zeros_like(F)
    g_n[-1] = 1.0
    return friction * fn - t, g_mu, fn, g_n


def _margin_rows(plant: PoincarePlant, stance: str, xi: np.ndarray, friction: float, every: int):
    """Per node k of the phase: (t_k, m_µ, ∂m_µ/∂x⁺, F_n, ∂F_n/∂x⁺), x⁺ the phase's start
    state, the margins read at the same phase θ."""
    n, ph = plant.model.n, plant.phases[stance]
    grf = _force_jacobians(plant, stance)
    c = np.concatenate([np.asarray(ph.phase.law.c, dtype=float), np.zeros(n)])  # θ = c·x
    for k, Phi, J, Jc in ph.transitions(xi, every):
        x = ph.phase.nodes[:, k]
        f = ph.ff(x)
        F, Fx, Fa = (np.array(v) for v in grf(x, f[n:]))
        # at the start the walk's own state counts: a start ahead in θ never passes θ_0, and
        # reading it there extrapolates across the impact (2.5× smaller figures on the 3D gait)
        dF = (Fx + Fa @ J[n:]) @ (same_phase(f, c) if k else np.eye(2 * n)) @ Phi + Fa @ Jc[n:]
        m_mu, g_mu, fn, g_n = margin_gradients(F.ravel(), friction)
        yield k * ph.phase.h, m_mu, g_mu @ dF, fn, g_n @ dF


def within_step_margins(plant: PoincarePlant, xi: np.ndarray, friction: float, every: int = 2) -> list[StepMargins]:
    """The margins of both stance phases at ξ, on every ``every``-th node (the sensitivity
    varies slowly along the step)."""
    n, out = plant.model.n, []
    for stance in plant.phases:
        inputs = {"": np.eye(2 * n)[:, plant.channels],  # velocity errors (the channels of d)
                  "_state": np.eye(2 * n)}  # any post-impact error
        rows = []
        for t, m_mu, r_mu, fn, r_n in _margin_rows(plant, stance, xi, friction, every):
            row = {"t": t, "friction_margin": m_mu, "normal_force": fn}
            for tag, B in inputs.items():
                row["friction_closing" + tag] = m_mu / max(np.linalg.norm(r_mu @ B), 1e-300)
                row["normal_closing" + tag] = fn / max(np.linalg.norm(r_n @ B), 1e-300)
            rows.append(row)
        fields = {"friction_margin": min(r["friction_margin"] for r in rows),
                  "normal_force": min(r["normal_force"] for r in rows)}
        for key in ("friction_closing", "normal_closing", "friction_closing_state", "normal_closing_state"):
            worst = min(rows, key=lambda r, key=key: r[key])
            fields[key], fields[key + "_time"] = float(worst[key]), float(worst["t"])
        out.append(StepMargins(stance, **{k: float(v) for k, v in fields.items()}))
    return out


@dataclass
class StartPhaseSensitivity:
    """Per stance phase, just after the impact: how the stance foot's normal force moves with
    a post-impact state error, and the part of it along the phase θ = c·q. The law reads every
    reference at θ, and its velocity reference q_d'(θ)θ̇ turns a phase error δθ into the rate
    error q_d''(θ)θ̇ δθ, which kd multiplies: where the orbit's post-impact transient is fast
    (large q_d''), ∂F_n/∂θ is large and a small phase error unloads the foot (the 3D default
    gait: 33,000 N/rad, 90% of it that kd term; the gait option ``start_acceleration``)."""

    stance: str
    normal_force: float  # F_n at the phase's start on the orbit [N]
    position_gradient: float  # ‖∂F_n/∂q‖ [N/rad]
    rate_gradient: float  # ‖∂F_n/∂q̇‖ [N s/rad]
    phase_gradient: float  # ∂F_n/∂θ along δq = c δθ/‖c‖² [N/rad]
    phase_alignment: float  # cos(∂F_n/∂q, c): 1 where the phase direction is all of it
    unloading_phase_error: float  # F_n / |∂F_n/∂θ|: the phase error that unloads the foot [rad]

    def as_dict(self) -> dict:
        return asdict(self)


def start_phase_sensitivity(plant: PoincarePlant, xi: np.ndarray) -> list[StartPhaseSensitivity]:
    """The closed loop's ∂F_n/∂x⁺ at the start of both stance phases (first order, as the
    within-step margins), split into positions, rates and the phase direction c."""
    n, out = plant.model.n, []
    for stance in plant.phases:
        c = np.asarray(plant.phases[stance].phase.law.c, dtype=float)
        # the phase's first row only (friction enters the cone's row, not F_n's)
        _, _, _, fn, r_n = next(_margin_rows(plant, stance, xi, 1.0, plant.phases[stance].phase.steps))
        rq = r_n[:n]
        dtheta = float(rq @ c / (c @ c))
        out.append(StartPhaseSensitivity(stance, float(fn), float(np.linalg.norm(rq)), float(np.linalg.norm(r_n[n:])),
                                         dtheta, float(rq @ c / (np.linalg.norm(rq) * np.linalg.norm(c))),
                                         float(fn / abs(dtheta)) if dtheta else np.inf))
    return out


def _direct_inputs(plant: PoincarePlant, J_RL: np.ndarray, DL: np.ndarray, J_LR: np.ndarray) -> dict:
    """Per stance, ∂x⁺/∂d: how the stride's own d[k] moves the phase's start state, by the
    plant's disturbances (as PoincarePlant.stride adds them): the velocity channels after the
    L→R impact; both impacts' states, d = (d_L, d_R); the two touchdown heights, δ_start
    shifting x along the flow before Δ_RL and δ_mid the left stance's end before Δ_LR."""
    nx = 2 * plant.model.n
    if plant.disturbances == "impact_states":
        eye, zero = np.eye(nx), np.zeros((nx, nx))
        return {"L": np.hstack([eye, zero]), "R": np.hstack([J_LR @ DL, eye])}
    if plant.disturbances == "ground_height":
        w_start, w_mid = J_RL @ plant.phases["R"].touchdown_shift, J_LR @ plant.phases["L"].touchdown_shift
        return {"L": np.column_stack([w_start, np.zeros(nx)]), "R": np.column_stack([J_LR @ DL @ w_start, w_mid])}
    B0 = np.eye(nx)[:, plant.channels]
    return {"L": np.zeros_like(B0), "R": B0}


def _stride_rows(plant: PoincarePlant, xi: np.ndarray, friction: float, every: int):
    """Per margin node of the stride after the section state x (left stance from Δ_RL(x),
    right stance from Δ_LR(φ_L(Δ_RL(x))), to first order): (stance, "friction" or "normal
    force", t, the row of δm/m in x (2n), the row of δm/m in the stride's own d[k]
    (:func:`_direct_inputs`; for the velocity channels zero in the left stance))."""
    _, J_RL = plant.impact("R", plant.x_star)
    DL, _ = plant.phases["L"].jacobian(xi, plant.free[:0])  # the transition only: no sensitivities
    _, J_LR = plant.impact("L", plant.phases["L"].end)
    into = {"L": J_RL, "R": J_LR @ DL @ J_RL}
    direct = _direct_inputs(plant, J_RL, DL, J_LR)
    for stance in ("L", "R"):
        for t, m_mu, r_mu, fn, r_n in _margin_rows(plant, stance, xi, friction, every):
            for name, m, r in (("friction", m_mu, r_mu), ("normal force", fn, r_n)):
                yield stance, name, t, r @ into[stance] / m, r @ direct[stance] / m


def margin_output(plant: PoincarePlant, xi: np.ndarray, friction: float, every: int = 8) -> np.ndarray:
    """C (rows × 2n) of the H2 output "contact_margins": every margin's relative change
    δm/m at every ``every``-th node of both phases of the stride after the section state x
    (:func:`_stride_rows`), to first order. With it ‖T_dc‖²_H2 is the summed variance of the
    margins' relative use under white d[k].

    The right stance also sees d[k] directly (a feedthrough D = ∂m/∂x⁺ B₀, constant up to
    how the rows move with ξ), which is left out. The rows are taken at ξ and kept: across
    the 3D soft-landing designs the closing errors they give differ by up to 2× (0.021–0.050)."""
    return np.array([row for *_, row, _ in _stride_rows(plant, xi, friction, every)])


@dataclass
class DisturbanceTolerance:
    """The disturbance d[k] the walk tolerates, to first order, in the study's channels:
    the post-impact velocities [rad/s], every component of both impacts' states (rad and
    rad/s alike), or the two touchdown heights [m].

    Under white d[k] ~ N(0, σ² I) (Problem 2's channels, once
    per stride), the section state settles at covariance σ² Σ, Σ − AΣAᵀ = BBᵀ, and each
    within-step margin m moves by δm/m = c x + D d (:func:`_stride_rows`), with variance
    σ² (c Σ cᵀ + ‖D‖²). ``sigma`` is the σ at which the worst margin's standard deviation
    equals the margin itself. A walk of N strides leaves the margin at about σ/2.5 for N = 100
    (the largest of 100 normal draws is about 2.5 standard deviations). On the 3D
    soft-landing walk-scale exp design: 3.4e-3 rad/s, the right stance's friction cone right
    after impact; its rigid walks fall at 2e-3 in 1 of 10 and at 3e-3 in 8 of 10. A first-order
    figure: a design with 6.2e-3 fell alike (its walks spread beyond the map's linear range)."""

    sigma: float  # the std of d[k] at which the worst margin's std equals the margin (channel units)
    stance: str
    margin: str  # "friction" (µ F_n − ‖F_t‖) or "normal force"
    time: float  # into the phase [s]
    propagated: float  # std of δm/m per unit σ through the section state, √(c Σ cᵀ)
    direct: float  # the part of d entering the phase directly, ‖D‖
    disturbances: str  # the channels of d[k] (PoincarePlant.disturbances)

    def as_dict(self) -> dict:
        return asdict(self)


def disturbance_tolerance(plant: PoincarePlant, xi: np.ndarray, friction: float, every: int = 2,
                          lin: Linearization | None = None) -> DisturbanceTolerance | None:
    """:class:`DisturbanceTolerance` at ξ (``lin``: plant(ξ), if already evaluated); None when
    A(ξ) is not Schur stable (no stationary covariance)."""
    lin = plant(xi) if lin is None else lin
    if not np.all(np.isfinite(lin.A)) or spectral_radius(lin.A) >= 1:
        return None
    U, d, _ = plant.balanced_chart()
    to_state = U * d[None, :]  # x − x* = U D s
    B = lin.B[:, :plant.disturbance_inputs]  # d[k] alone, without the start error's columns
    sigma_x = to_state @ solve_discrete_lyapunov(lin.A, B @ B.T) @ to_state.T
    worst = max(((float(np.sqrt(c @ sigma_x @ c)), float(np.linalg.norm(D)), stance, name, t)
                 for stance, name, t, c, D in _stride_rows(plant, xi, friction, every)),
                key=lambda w: w[0] ** 2 + w[1] ** 2)
    propagated, direct, stance, name, t = worst
    return DisturbanceTolerance(float(1.0 / np.hypot(propagated, direct)), stance, name, float(t), propagated, direct,
                                plant.disturbances)
