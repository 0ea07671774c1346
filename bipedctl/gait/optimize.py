"""Gait design: a period-one walking orbit (Assumption 1) by multiple shooting with RK4
intervals (single shooting is hopeless: the open-loop stride amplifies errors by ~1e8),
implicit stage accelerations (ID(q, q̇, q̈) = B u*(θ)) and Ipopt; then Newton on the
production grid (``substeps`` RK4 steps per NLP interval), so that the orbit is a fixed
point of the discrete map the Poincaré stage differentiates, to ~1e-13.

Decision variables per step (the right one, and for a free gait the left one; a
symmetric gait's left step is the right one's mirror image): the shooting nodes X_k, the
RK4 stage accelerations, the step duration T and the Bézier coefficients α of u*(θ).
Because u* is a low-degree polynomial in θ, the torques cannot chatter on the mesh,
which is what otherwise lets a |power| objective cheat.
"""
from __future__ import annotations

import dataclasses
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from math import comb

import casadi as cs
import numpy as np
from scipy.sparse import csc_matrix
from scipy.sparse.linalg import spsolve

from bipedctl.config.errors import ConfigError
from bipedctl.config.gait import GaitSpec
from bipedctl.gait.flow import FeedforwardLaw, bezier, phase_map
from bipedctl.gait.orbit import LeftStep, Orbit
from bipedctl.gait.scales import FOOT_ABOVE, THETA_RATE, GaitScale
from bipedctl.model.kinematics import AXIS_INDEX
from bipedctl.model.legs import FRONTAL, SAGITTAL, leg, leg_angle_gradient
from bipedctl.model.mirror import mirror_matrix
from bipedctl.model.robot import OTHER, RobotModel


def default_phasing(model: RobotModel) -> np.ndarray:
    """θ = c·q: the sagittal angle of the right (stance) leg's foot-to-hip line, linearized
    at the zero posture (:func:`bipedctl.model.legs.leg_angle_gradient`); it increases as the
    hip passes over the stance foot. For a torso pitch, hip pitch and knee:
    θ = −(torso pitch + hip pitch) + knee · l_s/(l_t + l_s)."""
    grad = leg_angle_gradient(model.spec, "right")
    return np.array([grad.get(name, 0.0) for name in model.coordinates])


def phasing_vector(model: RobotModel, spec: GaitSpec) -> np.ndarray:
    if spec.phasing is None:
        return default_phasing(model)
    c = np.zeros(model.n)
    for name, v in spec.phasing.items():
        if name not in model.coordinates:
            raise ConfigError("gait", f"phasing.{name}", f"unknown coordinate (the robot has {model.coordinates})")
        c[model.coordinates.index(name)] = v
    return c


@dataclass
class StepSolution:
    """One stance phase of a solved gait on the production RK4 grid."""

    stance: str
    nodes: np.ndarray  # (2n, N+1)
    T: float
    alpha: np.ndarray  # u*(θ) Bézier coefficients
    c: np.ndarray  # θ = c·q in this stance
    theta_range: tuple[float, float]

    @property
    def law(self) -> FeedforwardLaw:
        return FeedforwardLaw(self.alpha, self.c, self.theta_range)


@dataclass
class GaitSolution:
    steps: list[StepSolution]  # [right] (symmetric gait: left = its mirror) or [right, left]
    solver_status: str
    solver_iterations: int
    seconds: float
    constraint_violation: float  # max over shooting defects, dynamics and constraints
    objective: str
    stages: list[dict]
    nlp_values: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)  # the NLP optimum by name
    heading_torque: float = 0.0  # free gait: torque offset that closes the refined orbit's heading [N m]
    fixed_point_residual: float = 0.0  # ‖r‖∞ of the refined orbit's periodicity, impacts and guards


# canonical axes of the initial guess's angles: hip flexion, knee flexion, hip roll
_GUESS_AXES = {"hip_pitch": SAGITTAL, "knee": -SAGITTAL, "hip_roll": FRONTAL}


def _initial_guess(model: RobotModel, spec: GaitSpec, N: int, T: float):
    """A stance leg swept from a/2 ahead to behind, the swing leg the opposite way with its
    knee flexing mid-step, and in 3D the pelvis centred over the stance foot with the feet
    ``step_width`` apart (a = the leg angle of the step length)."""
    n, coords = model.n, model.coordinates
    right, left = leg(model.spec, "right"), leg(model.spec, "left")
    length = right.length
    a = float(np.arcsin(min(0.9, spec.length / 2 / length)))
    s = np.linspace(0, 1, N + 1)
    q = np.zeros((n, N + 1))

    def put(lg, role: str, vals):
        joint = getattr(lg, role)
        if joint is not None:  # the angle about the canonical axis, as the joint's own sign
            q[coords.index(joint.name)] = float(joint.axis @ _GUESS_AXES[role]) * vals

    put(right, "hip_pitch", a * (1 - 2 * s))
    put(right, "knee", 0.1 + 0 * s)
    put(left, "hip_pitch", -a * (1 - 2 * s))
    put(left, "knee", 0.15 + 0.7 * np.sin(np.pi * s) ** 2)
    if right.hip_roll is not None:  # 3D: pelvis centred over the stance foot, feet `width` apart
        hip = abs(float(right.hip[0]))
        width = spec.step_width if spec.step_width is not None else 2 * hip
        put(right, "hip_roll", np.arctan(hip / length) + 0 * s)
        put(left, "hip_roll", np.arctan((width - hip) / length) + 0 * s)
    qd = np.gradient(q, T / N, axis=1)
    return np.vstack([q, qd])


def _dynamic_guess(model: RobotModel, stance: str, X: np.ndarray, T: float, c: np.ndarray, d: int):
    """Stage accelerations by differencing the guessed velocities, and the Bézier u*(θ) that
    best matches the inverse-dynamics torques of the actuated joints (least squares)."""
    n, N = model.n, X.shape[1] - 1
    acc = np.gradient(X[n:], T / N, axis=1)
    tau = np.array([np.array(model[f"inverse_dynamics_{stance}"](X[:n, k], X[n:, k], acc[:, k])).ravel()
                    for k in range(N + 1)])[:, model.index(model.actuators)]
    th = c @ X[:n]
    s = (th - th[0]) / (th[-1] - th[0])
    basis = np.column_stack([comb(d, k) * s**k * (1 - s) ** (d - k) for k in range(d + 1)])
    alpha = np.linalg.lstsq(basis, tau, rcond=None)[0].T
    A = np.tile(acc[:, :N], (4, 1))  # (4n, N): the same guess at the four RK4 stages
    return A, alpha


class _Transcription:
    """Decision variables (with bounds and initial guesses) and constraints of the gait NLP."""

    def __init__(self) -> None:
        self.vars: list[tuple[cs.MX, np.ndarray, np.ndarray, np.ndarray]] = []
        self.g, self.lbg, self.ubg, self.blocks = [], [], [], []

    def var(self, name: str, shape: tuple[int, int], guess, lo=-np.inf, hi=np.inf) -> cs.MX:
        sym = cs.MX.sym(name, *shape)
        size = shape[0] * shape[1]

        def flat(v):
            a = np.asarray(v, dtype=float)
            return np.broadcast_to(a.reshape(shape, order="F") if a.size == size else a, shape).ravel("F")
        self.vars.append((sym, flat(lo), flat(hi), flat(guess)))
        return sym

    def warm_start(self, values: dict[str, np.ndarray]) -> None:
        """Replace the guesses of the variables named in ``values``."""
        self.vars = [(sym, lo, hi, np.asarray(values[sym.name()], dtype=float).ravel("F"))
                     if sym.name() in values else (sym, lo, hi, x0) for sym, lo, hi, x0 in self.vars]

    def values(self, w: np.ndarray) -> dict[str, np.ndarray]:
        return {sym.name(): self.value(w, sym) for sym, *_ in self.vars}

    def offset(self, sym: cs.MX) -> int:
        off = 0
        for s, *_ in self.vars:
            if s is sym:
                return off
            off += s.numel()
        raise KeyError(sym.name())

    def value(self, w: np.ndarray, sym: cs.MX) -> np.ndarray:
        off = self.offset(sym)
        return w[off: off + sym.numel()].reshape(sym.shape, order="F")

    @property
    def rows(self) -> int:
        return sum(size for _, size in self.blocks)

    def add(self, expr, lo, hi) -> None:
        expr = cs.vec(expr)
        self.blocks.append((sys._getframe(1).f_lineno, expr.shape[0]))
        self.g.append(expr)
        self.lbg.append(np.broadcast_to(lo, expr.shape[0]).astype(float))
        self.ubg.append(np.broadcast_to(hi, expr.shape[0]).astype(float))

    def arrays(self):
        cat = np.concatenate
        return (cs.veccat(*[v[0] for v in self.vars]), cat([v[1] for v in self.vars]),
                cat([v[2] for v in self.vars]), cat([v[3] for v in self.vars]),
                cs.vertcat(*self.g), cat(self.lbg), cat(self.ubg))


@dataclass
class _StepVars:
    stance: str
    c: np.ndarray
    X: cs.MX
    T: cs.MX
    alpha: cs.MX
    effort: cs.MX  # Σ‖u‖² / (m g l)² over the nodes
    work: cs.MX  # ∫ Σ|u_j q̇_j| dt (exact through the power slacks)
    rate: cs.MX  # torque rate in θ


def _step(tr: _Transcription, model: RobotModel, spec: GaitSpec, stance: str, c: np.ndarray,
          Xg: np.ndarray, T0: float) -> _StepVars:
    """One stance phase: multiple shooting with one RK4 step per interval and implicit stage
    accelerations (ID(q, q̇, q̈) = B u*(θ)), feet, forces, θ monotonic, joint and torque limits."""
    n, m = model.n, len(model.actuators)
    N, d = spec.intervals, spec.bezier_degree
    B = cs.DM(model.input_matrix)
    weight = model.total_mass * model.spec.gravity
    idf, grf, feet = model[f"inverse_dynamics_{stance}"], model[f"grf_{stance}"], model[f"feet_{stance}"]
    swing = 1 if stance == "R" else 0

    xk, acc = cs.SX.sym("x", 2 * n), cs.SX.sym("a", n, 4)
    h, al, th = cs.SX.sym("h"), cs.SX.sym("alpha", m, d + 1), cs.SX.sym("th", 2)

    def u_of(q):
        return bezier(al, (cs.dot(cs.DM(c), q) - th[0]) / (th[1] - th[0]))

    q, v = xk[:n], xk[n:]
    stages = [(q, v)]
    for j, frac in ((0, 0.5), (1, 0.5), (2, 1.0)):
        stages.append((q + frac * h * stages[j][1], v + frac * h * acc[:, j]))
    res = cs.vertcat(*[idf(qs, vs, acc[:, j]) - B @ u_of(qs) for j, (qs, vs) in enumerate(stages)])
    kq = sum(w * s[1] for w, s in zip((1, 2, 2, 1), stages, strict=True))
    kv = acc @ cs.DM([1, 2, 2, 1])
    x_next = xk + h / 6 * cs.vertcat(kq, kv)
    feet_k = feet(q, v)
    interval = cs.Function(f"interval_{stance}", [xk, cs.vec(acc), h, cs.vec(al), th],
                           [x_next, res, u_of(q), grf(q, v, acc[:, 0]), feet_k[swing], feet_k[2 + swing]])
    mapped = interval.map(N, "serial")  # expanded to SX with the NLP

    lim = {j.name: j.limits for j in model.spec.joints if j.limits}
    Xlo, Xhi = -np.inf * np.ones((2 * n, N + 1)), np.inf * np.ones((2 * n, N + 1))
    for i, name in enumerate(model.coordinates):
        if name in lim:
            Xlo[i], Xhi[i] = lim[name]
    Ag, al_g = _dynamic_guess(model, stance, Xg, T0, c, d)
    th_g = [c @ Xg[:n, 0], c @ Xg[:n, N]]
    sg = (c @ Xg[:n] - th_g[0]) / (th_g[1] - th_g[0])
    ug = np.array([np.array(bezier(cs.DM(al_g), sk)).ravel() for sk in sg[:N]]).T
    pw = ug * Xg[n:, :N][model.index(model.actuators)]

    s = stance
    X = tr.var(f"X_{s}", (2 * n, N + 1), Xg, Xlo, Xhi)
    A = tr.var(f"A_{s}", (4 * n, N), Ag)
    scale = GaitScale.of(model)
    T = tr.var(f"T_{s}", (1, 1), T0, *scale.step_time_bounds)
    limit = np.tile(_torque_limits(model, spec)[:, None], (1, d + 1))
    alpha = tr.var(f"alpha_{s}", (m, d + 1), al_g, -limit, limit)
    Pp = tr.var(f"Pp_{s}", (m, N), np.maximum(pw, 0), 0.0)
    Pm = tr.var(f"Pm_{s}", (m, N), np.maximum(-pw, 0), 0.0)
    thv = tr.var(f"theta_range_{s}", (2, 1), th_g)  # θ⁺, θ⁻: two dense columns, not 2·2n
    # Per-interval copies of the shared quantities (T, α, θ±), chained by equalities: a
    # variable that enters every interval makes the Lagrangian's Hessian expensive to
    # colour and (expanded) to build; the copies keep it block-banded.
    Tk = tr.var(f"T_k_{s}", (1, N), T0)
    Alk = tr.var(f"alpha_k_{s}", (m * (d + 1), N), np.tile(al_g.ravel("F")[:, None], (1, N)))
    Thk = tr.var(f"theta_k_{s}", (2, N), np.tile(np.array(th_g)[:, None], (1, N)))
    Xn, R, U, Fn, Psw, _ = mapped(X[:, :N], A, Tk / N, Alk, Thk)

    tr.add(Xn - X[:, 1:], 0, 0)  # shooting continuity
    tr.add(thv - cs.vertcat(cs.dot(cs.DM(c), X[:n, 0]), cs.dot(cs.DM(c), X[:n, N])), 0, 0)
    chain = cs.vertcat(Tk, Alk, Thk)
    tr.add(chain[:, 0] - cs.vertcat(T, cs.vec(alpha), thv), 0, 0)
    tr.add(chain[:, 1:] - chain[:, :-1], 0, 0)
    tr.add(R, 0, 0)  # dynamics at every RK4 stage
    tr.add(Psw[2, 1:], FOOT_ABOVE * scale.leg_length, np.inf)  # swing foot above the ground ...
    if spec.clearance_profile == "parabola":  # ... under a parabola of height `clearance`
        frac = np.arange(1, N) / N
        tr.add(Psw[2, 1:] - cs.DM(4 * spec.clearance * frac * (1 - frac)).T, 0, np.inf)
    else:  # ... with the clearance at mid-step
        tr.add(Psw[2, N // 2], spec.clearance, np.inf)
    tr.add(Fn[2, :], spec.min_normal_force * weight, np.inf)
    tr.add(spec.friction**2 * Fn[2, :] ** 2 - Fn[0, :] ** 2 - Fn[1, :] ** 2, 0, np.inf)
    tr.add(cs.DM(c).T @ X[n:, :], THETA_RATE / scale.time, np.inf)  # θ strictly increasing
    if spec.landing_acceleration is not None:  # q̈ at the last RK4 stage, t = T
        tr.add(A[3 * n:, N - 1], -spec.landing_acceleration, spec.landing_acceleration)
    qd_act = X[n:, :N][model.index(model.actuators), :]
    tr.add(U * qd_act - (Pp - Pm), 0, 0)
    mgl = weight * scale.leg_length
    return _StepVars(stance, c, X, T, alpha, cs.sumsqr(U) / (mgl**2 * N),
                     cs.sum2(Tk / N * cs.sum1(Pp + Pm)),
                     cs.sumsqr(alpha[:, 1:] - alpha[:, :-1]) * d**2 / (mgl**2 * (d + 1)))


def _torque_limits(model: RobotModel, spec: GaitSpec) -> np.ndarray:
    """Per actuator: the joint's own effort limit where the robot spec has one, and never above
    the gait's torque_limit (u*(θ) is a Bézier polynomial: bounded coefficients bound it)."""
    effort = {j.name: j.effort for j in model.spec.joints if j.effort is not None}
    return np.array([min(spec.torque_limit, effort.get(a, np.inf)) for a in model.actuators])


def _impact(tr: _Transcription, model: RobotModel, spec: GaitSpec, stance: str, x_minus, guess):
    """The impact ending ``stance``, implicit in extended coordinates: M_e(q̇_e⁺ − q̇_e⁻) = J_newᵀ Λ,
    J_new q̇_e⁺ = 0; the trailing foot must lift off, the impulse push. Returns q̇⁺."""
    n, nt, ne = model.n, model.n_translation, model.n_ext
    rows = [AXIS_INDEX[a] for a in model.spec.base.translation]
    qN, vN = x_minus[:n], x_minus[n:]
    qd_plus_g, imp_g, _ = model[f"impact_{stance}{OTHER[stance]}"](guess[:n], guess[n:])
    _, qde_plus_g = model[f"base_{OTHER[stance]}"](guess[:n], qd_plus_g)
    qde_p = tr.var(f"qde_plus_{stance}", (ne, 1), np.array(qde_plus_g).ravel())
    lam = tr.var(f"impulse_{stance}", (nt, 1), np.array(imp_g).ravel()[rows])
    qe_m, qde_m = model[f"base_{stance}"](qN, vN)
    JR, JL = model["foot_jacobians_ext"](qe_m)
    J_new, J_old = (JL, JR) if stance == "R" else (JR, JL)
    J_new = J_new[rows, :]
    tr.add(model["mass_matrix_ext"](qe_m) @ (qde_p - qde_m) - J_new.T @ lam, 0, 0)
    tr.add(J_new @ qde_p, 0, 0)
    impulse = cs.MX.zeros(3)
    for i, r in enumerate(rows):
        impulse[r] = lam[i]
    tr.add((J_old @ qde_p)[2], spec.liftoff_velocity, np.inf)  # the trailing foot leaves the ground
    tr.add(impulse[2], 0, np.inf)
    tr.add(spec.friction**2 * impulse[2] ** 2 - impulse[0] ** 2 - impulse[1] ** 2, 0, np.inf)
    return qde_p[nt:]


def _landing(tr: _Transcription, model: RobotModel, spec: GaitSpec, stance: str, x_minus, targets) -> int:
    """Guard S at the end of ``stance`` (swing foot on the ground, descending), the step's
    length target and its width (3D); returns the row of the length constraint."""
    n = model.n
    pR, pL, vR, vL = model[f"feet_{stance}"](x_minus[:n], x_minus[n:])
    p, v, side = (pL, vL, -1.0) if stance == "R" else (pR, vR, 1.0)
    tr.add(p[2], 0, 0)
    tr.add(v[2], -np.inf, -spec.landing_velocity)
    if spec.landing_tangential_velocity is not None:
        tr.add(v[0] ** 2 + v[1] ** 2, 0, spec.landing_tangential_velocity**2)
    row = tr.rows
    tr.add(p[1] - targets[0], 0, 0)
    if model.n_translation == 3 and spec.step_width is not None:
        tr.add(p[0] - side * spec.step_width, 0, 0)
    return row


def _heading_closure(model: RobotModel) -> tuple[int, int] | None:
    """(heading coordinate, actuator) for :func:`refine_orbit`'s heading unknown: the first
    base rotation if it is about the vertical, and the left step's swing hip (pitch)."""
    heading, hip = model.heading_coordinate(), leg(model.spec, "right").hip_pitch
    if heading is None or hip is None or hip.name not in model.actuators:
        return None
    return heading, model.actuators.index(hip.name)


def _steps_of(tr: _Transcription, steps: list[_StepVars], w: np.ndarray, n: int, N: int) -> list[StepSolution]:
    """The NLP point ``w`` as one StepSolution per step (on the NLP's coarse grid)."""
    out = []
    for st in steps:
        X = tr.value(w, st.X)
        out.append(StepSolution(st.stance, X, float(tr.value(w, st.T)[0, 0]), tr.value(w, st.alpha),
                                st.c, (float(st.c @ X[:n, 0]), float(st.c @ X[:n, N]))))
    return out


def _secant_step(offset: np.ndarray, targets: np.ndarray, got: np.ndarray, last) -> np.ndarray:
    """Target change for the next damped re-solve: a re-solve moves ``got`` by a fraction g
    of the target change (g from the last pair, per target); dividing by g turns the linear
    ×(1−g) convergence into a secant step. Without a usable g, the plain offset."""
    if last is None:
        return offset.copy()
    dt, dg = targets - last[0], got - last[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        gain = np.where(np.abs(dt) > 0, dg / dt, 1.0)
    return np.where((gain > 0.2) & (gain < 2.0), offset / gain, offset)


def _mirrored(model: RobotModel, values: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """A symmetric gait's NLP optimum as a free gait's: the left step's variables are the
    mirror images of the right step's (states, stage accelerations, torques, power slacks,
    and the impact's extended velocities and impulse, whose x components flip sign)."""
    S = mirror_matrix(model.spec)
    act = model.index(model.actuators)
    Su = S[np.ix_(act, act)]
    flip = np.diag([-1.0 if a == "x" else 1.0 for a in model.spec.base.translation])
    d1 = values["alpha_R"].shape[1]
    maps = {"X": np.kron(np.eye(2), S), "A": np.kron(np.eye(4), S), "T": 1.0, "alpha": Su,
            "Pp": np.abs(Su), "Pm": np.abs(Su), "theta_range": 1.0, "T_k": 1.0,
            "alpha_k": np.kron(np.eye(d1), Su), "theta_k": 1.0,
            "qde_plus": np.block([[flip, np.zeros((len(flip), model.n))],
                                  [np.zeros((model.n, len(flip))), S]]), "impulse": flip}
    out = dict(values)
    for name, M in maps.items():
        out[f"{name}_L"] = M * values[f"{name}_R"] if np.isscalar(M) else M @ values[f"{name}_R"]
    return out


def solve_gait(model: RobotModel, spec: GaitSpec, *, log: Callable[[str], None] | None = None,
               print_level: int = 0, warm: dict[str, np.ndarray] | None = None) -> GaitSolution:
    """Design the orbit; raises nothing on failure, the status says what happened.

    Symmetric gait: the right step, periodic through the R→L impact and the mirror S.
    Free gait: a right and a left step, periodic through both impacts, warm-started from
    the symmetric optimum mirrored; see :func:`refine_orbit` for its heading."""
    spec = GaitScale.of(model).resolved(spec)  # the defaults in the robot's own units
    t_start = time.perf_counter()
    if not spec.symmetric and warm is None:  # a cold free 3D NLP crawls; its symmetric twin does not
        if log:
            log("free gait: the symmetric optimum first, mirrored as the initial guess")
        twin = solve_gait(model, spec.model_copy(update={"symmetric": True, "substeps": 1}), log=log,
                          print_level=print_level)
        if twin.solver_status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            warm = _mirrored(model, twin.nlp_values)
    n, N = model.n, spec.intervals
    S = mirror_matrix(model.spec)
    S2 = np.kron(np.eye(2), S)
    c = phasing_vector(model, spec)
    weight = model.total_mass * model.spec.gravity
    T0 = spec.step_duration or spec.length / spec.speed
    Xg = _initial_guess(model, spec, N, T0)
    stances = ("R",) if spec.symmetric else ("R", "L")
    heading = None if spec.symmetric else _heading_closure(model)
    tr = _Transcription()
    # parameters: objective blend, then per step (length, duration)
    targets = cs.MX.sym("targets", 2 * len(stances))
    steps, target_rows = [], []
    for s in stances:  # the left step's guess and phasing are the right step's mirror images
        steps.append(_step(tr, model, spec, s, c if s == "R" else c @ S, Xg if s == "R" else S2 @ Xg, T0))
    for i, st in enumerate(steps):
        nxt = steps[(i + 1) % len(steps)]
        x_minus = st.X[:, N]
        guess = Xg[:, N] if st.stance == "R" else S2 @ Xg[:, N]
        qd_plus = _impact(tr, model, spec, st.stance, x_minus, guess)
        target_rows.append(_landing(tr, model, spec, st.stance, x_minus, targets[2 * i:]))
        target_rows.append(tr.rows)
        tr.add(st.T - targets[2 * i + 1], 0, 0)
        if spec.symmetric:  # periodic through the impact and the mirror
            tr.add(nxt.X[:n, 0] - cs.DM(S) @ x_minus[:n], 0, 0)
            tr.add(nxt.X[n:, 0] - cs.DM(S) @ qd_plus, 0, 0)
        else:
            tr.add(nxt.X[:n, 0] - x_minus[:n], 0, 0)
            tr.add(nxt.X[n:, 0] - qd_plus, 0, 0)
    if spec.symmetric and model.n_translation == 3:
        tr.add(steps[0].X[0, 0] + steps[0].X[0, N], 0, 0)  # yaw: mirror-symmetric about the walking direction

    length = spec.length * len(steps)
    cmt = sum(st.work for st in steps) / (weight * length)
    effort = sum(st.effort for st in steps) / len(steps)
    rate = sum(st.rate for st in steps) / len(steps)
    # torque rate in θ: a steep u*(θ) is a strong positive state feedback through θ(q)
    # that makes the feedforward flow violently unstable
    p_obj = cs.MX.sym("p_obj")  # 0: effort only; 1: CMT + effort regularization
    f = ((1 - p_obj) * 10 * effort + p_obj * (cmt + spec.effort_weight * effort)
         + spec.rate_weight * rate)
    if warm:
        tr.warm_start(warm)
    w, lbw, ubw, wg, g, lbg_, ubg_ = tr.arrays()
    # proximal term for warm re-solves: keeps a flat NLP (the free gait's asymmetric modes)
    # near its last optimum, so that the optimum moves smoothly with the targets
    prox, w_ref = cs.MX.sym("prox"), cs.MX.sym("w_ref", w.shape[0])
    f = f + prox * cs.sumsqr(w - w_ref)
    nlp = {"x": w, "p": cs.vertcat(p_obj, targets, prox, w_ref), "f": f, "g": g}
    opts = {"ipopt.print_level": print_level, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": spec.max_iter, "ipopt.tol": 1e-7, "ipopt.constr_viol_tol": 1e-10,
            "ipopt.acceptable_tol": 1e-5, "ipopt.acceptable_iter": 5,
            "ipopt.acceptable_constr_viol_tol": 1e-10,
            **({"ipopt.max_wall_time": float(spec.time_limit)} if spec.time_limit else {}),
            "expand": spec.expand}
    if warm:  # start at the given point: no push into the interior, a small barrier
        opts |= {"ipopt.bound_push": 1e-8, "ipopt.bound_frac": 1e-8, "ipopt.mu_init": 1e-4}
    solver = cs.nlpsol("gait", "ipopt", nlp, opts)
    if os.environ.get("BIPEDCTL_DEBUG_GAIT"):
        gv = np.array(cs.Function("g", [w, targets], [g])(wg, goal_of(spec, len(steps)))).ravel()
        i0 = 0
        for line, size in tr.blocks:
            sl = slice(i0, i0 + size)
            v = np.maximum(lbg_[sl] - gv[sl], 0) + np.maximum(gv[sl] - ubg_[sl], 0)
            print(f"initial guess: constraint at line {line}: max violation {v.max():.3g}")
            i0 += size
    stages_log = []
    goal = goal_of(spec, len(steps))
    tol = np.array([spec.timing_tol * spec.length, spec.timing_tol * T0] * len(steps))

    def params(p: float, tgt: np.ndarray, weight: float = 0.0, ref: np.ndarray | None = None) -> np.ndarray:
        return np.concatenate([[p], tgt, [weight], wg if ref is None else ref])

    def run(p: float, name: str, x0: np.ndarray, tgt: np.ndarray, weight: float = 0.0):
        t0 = time.perf_counter()
        sol = solver(x0=x0, p=params(p, tgt, weight, x0), lbx=lbw, ubx=ubw, lbg=lbg_, ubg=ubg_)
        st = solver.stats()
        stages_log.append({"objective": name, "status": st["return_status"],
                           "iterations": st["iter_count"], "seconds": time.perf_counter() - t0})
        if log:
            log(f"gait NLP ({name}): {st['return_status']} in {st['iter_count']} iterations, "
                f"{stages_log[-1]['seconds']:.1f} s")
        return sol, bool(st["success"])

    # the CMT optimum straight from the cold guess; effort first only if that fails
    p_final = 0.0 if spec.objective == "effort" else 1.0
    sol, ok = run(p_final, spec.objective, wg, goal)
    if not ok and p_final == 1.0:
        sol, ok = run(0.0, "effort", wg, goal)
        if ok:
            sol, ok = run(1.0, "cmt", np.array(sol["x"]).ravel(), goal)
    gval = np.array(sol["g"]).ravel()
    viol = float(np.max(np.maximum(lbg_ - gval, 0) + np.maximum(gval - ubg_, 0)))
    targets_now, predictor, fine, last, heading_torque = goal.copy(), None, None, None, 0.0
    resolve = False  # symmetric gait whose predictor failed: warm re-solves, as a free gait
    # corrections: the predictor's chord converges in 1–2, the free gait's proximal re-solves
    # (with a secant step) in a few
    corrections = 0 if spec.substeps == 1 else 4 if spec.symmetric else 8
    for correction in range(corrections + 1):
        wk = np.array(sol["x"]).ravel() if predictor is None else predictor(targets_now)
        result = _steps_of(tr, steps, wk, n, N)
        resid = 0.0
        if spec.substeps == 1 or not ok:
            break
        t0 = time.perf_counter()
        if fine is not None:  # the last refined orbit is the closer start for Newton
            result = [dataclasses.replace(r, nodes=f.nodes[:, :: spec.substeps], T=f.T)
                      for r, f in zip(result, fine, strict=True)]
        fine, heading_torque, resid = refine_orbit(model, result, spec.substeps, S if spec.symmetric else None,
                                                   heading)
        got = np.array([x for f in fine for x in (_step_length(model, f), f.T)])
        if log:
            log(f"orbit refined to {fine[0].nodes.shape[1] - 1} RK4 steps per phase: fixed-point residual "
                f"{resid:.1e}, steps " + ", ".join(f"{got[2 * i]:.5f} m in {got[2 * i + 1]:.5f} s"
                                                   for i in range(len(fine)))
                + (f", heading torque {heading_torque:.1e} N m" if heading else "")
                + f" ({time.perf_counter() - t0:.1f} s)")
        result = fine
        offset = goal - got
        if np.all(np.abs(offset) <= tol) or correction == corrections:
            break
        # the coarse grid's RK4 error shifts length and duration a little: aim the NLP past
        # the goal by that offset. Symmetric gait: move its optimum by first-order sensitivity
        # (no re-solve). Free gait: its NLP is too flat in the asymmetric directions for that
        # (the predicted torques diverged), so re-solve it warm.
        step = offset.copy() if spec.symmetric else _secant_step(offset, targets_now, got, last)
        last = (targets_now.copy(), got.copy())
        targets_now = targets_now + step
        if spec.symmetric and predictor is None and not resolve:
            try:
                predictor = OptimumPredictor(solver, sol, params(p_final, targets_now - step),
                                             lbg_, ubg_, np.array(target_rows))
            except RuntimeError as err:  # a singular KKT matrix (seen with objective: effort)
                resolve = True
                if log:
                    log(f"first-order optimum predictor unavailable ({err}): re-solving warm instead")
        if not spec.symmetric or resolve:
            sol, ok = run(p_final, f"{spec.objective}, corrected targets", np.array(sol["x"]).ravel(), targets_now,
                          spec.proximal_weight)
    return GaitSolution(result, stages_log[-1]["status"], sum(s["iterations"] for s in stages_log),
                        time.perf_counter() - t_start, max(viol, resid), spec.objective, stages_log,
                        tr.values(np.array(sol["x"]).ravel()), heading_torque, resid)


def goal_of(spec: GaitSpec, n_steps: int) -> np.ndarray:
    """The NLP's target parameters: (length, duration) per step."""
    T0 = spec.step_duration or spec.length / spec.speed
    return np.array([spec.length, T0] * n_steps)


def _step_length(model: RobotModel, step: StepSolution) -> float:
    """Forward distance from the stance foot to the landing swing foot at the end of the step."""
    n, x = model.n, step.nodes[:, -1]
    feet = model[f"feet_{step.stance}"](x[:n], x[n:])
    return float(feet[1 if step.stance == "R" else 0][1])


class OptimumPredictor:
    """First-order change of an Ipopt optimum with the right-hand sides of some equality
    constraints (NLP parametric sensitivity): the KKT system at the optimum with the active
    set frozen, [[∇²L, J_aᵀ], [J_a, −εI]] [Δw; Δλ] = [0; Δb], bound-active variables held.

    Active rows: equalities and inequalities within ``slack_tol`` of a bound (an interior
    point leaves every multiplier slightly positive, so multipliers would mark too many).
    Held variables: bound multipliers above ``bound_tol`` (the power slacks at zero have
    multipliers ~2e-4 and a flat Hessian; held, they leave the KKT matrix regular).
    ``rows[k]`` is the constraint row whose right-hand side is parameter k + 1 of ``p``."""

    def __init__(self, solver: cs.Function, sol: dict, p: np.ndarray, lbg, ubg, rows: np.ndarray,
                 slack_tol: float = 1e-6, bound_tol: float = 1e-5) -> None:
        from scipy.sparse import bmat, identity, triu
        from scipy.sparse.linalg import splu

        w, g = np.array(sol["x"]).ravel(), np.array(sol["g"]).ravel()
        lam_g, lam_x = np.array(sol["lam_g"]).ravel(), np.array(sol["lam_x"]).ravel()
        H = triu(csc_matrix(solver.get_function("nlp_hess_l")(w, p, 1.0, lam_g).sparse()))
        H = H + triu(H, 1).T
        Jg = csc_matrix(solver.get_function("nlp_jac_g")(w, p)[1].sparse())
        active = np.flatnonzero((lbg == ubg) | (np.minimum(np.abs(g - lbg), np.abs(ubg - g)) < slack_tol))
        self.free = np.abs(lam_x) <= bound_tol
        free = np.flatnonzero(self.free)
        Ja = Jg[active][:, free]
        K = bmat([[H[free][:, free], Ja.T], [Ja, -1e-12 * identity(len(active))]], format="csc")
        self.lu = splu(K)
        self.w, self.p_targets = w, p[1: 1 + len(rows)]
        self.rows_in_active = np.searchsorted(active, rows)
        self.nf = len(free)

    def __call__(self, targets: np.ndarray) -> np.ndarray:
        rhs = np.zeros(self.lu.shape[0])
        rhs[self.nf + self.rows_in_active] = targets - self.p_targets
        dw = np.zeros_like(self.w)
        dw[self.free] = self.lu.solve(rhs)[: self.nf]
        return self.w + dw


def refine_orbit(model: RobotModel, steps: list[StepSolution], substeps: int, mirror: np.ndarray | None = None,
                 heading: tuple[int, int] | None = None,
                 iters: int = 15) -> tuple[list[StepSolution], float, float]:
    """The same orbit on a grid ``substeps`` times finer: Newton on the multiple-shooting
    equations (segments = the given nodes, each ``substeps`` RK4 steps, u*(θ) fixed), the
    impacts, periodicity (through the ``mirror`` for a symmetric gait) and the guards;
    unknowns the nodes and each step's T.

    ``heading = (yaw, actuator)``, for a free gait of a robot with a heading coordinate:
    the stride map is invariant under a uniform heading change, so the initial heading is
    held, and the finer grid's small turn per stride is cancelled by one more unknown, a
    constant torque offset δ on ``actuator`` during the left step (added to its Bézier
    coefficients, so the orbit stays one of u*(θ)). Returns the fine steps, δ (0 without
    ``heading``) and the residual ‖r‖∞. The fine grid is what makes the discrete map
    agree with the continuous closed loop."""
    n, m = model.n, len(model.actuators)
    delta = cs.MX.sym("delta", 1 if heading else 0)
    zs, res, trajs, parts = [], [], [], []
    for st in steps:
        N = st.nodes.shape[1] - 1
        Z = cs.MX.sym(f"Z_{st.stance}", 2 * n * (N + 1) + 1)
        Xz, Tz = cs.reshape(Z[:-1], 2 * n, N + 1), Z[-1]
        du = cs.MX.zeros(m)
        if heading and st.stance == "L":
            du[heading[1]] = delta
        ends, traj = phase_map(model, st.stance, st.law, substeps).map(N)(
            Xz[:, :N], cs.repmat(Tz / N, 1, N), cs.repmat(du, 1, N))
        res.append(cs.vec(ends - Xz[:, 1:]))
        zs.append(Z)
        trajs.append(traj)
        parts.append((st.stance, Xz, N))
    M = cs.DM(mirror) if mirror is not None else cs.DM.eye(n)  # periodic through the mirror or directly
    for i, (s, Xz, N) in enumerate(parts):
        qN, vN = Xz[:n, N], Xz[n:, N]
        qd_plus = model[f"impact_{s}{OTHER[s]}"](qN, vN)[0]
        nxt = parts[(i + 1) % len(parts)][1]
        res += [M @ qN - nxt[:n, 0], M @ qd_plus - nxt[n:, 0]]
        res.append(model[f"feet_{s}"](qN, vN)[1 if s == "R" else 0][2])
    if heading:
        res.append(parts[0][1][heading[0], 0] - float(steps[0].nodes[heading[0], 0]))  # hold the heading
    z0 = np.concatenate([np.concatenate([st.nodes.ravel("F"), [st.T]]) for st in steps] + [np.zeros(delta.numel())])
    Zall = cs.vertcat(*zs, delta)
    r = cs.vertcat(*res)
    residual = cs.Function("residual", [Zall], [r, *trajs])
    jac = cs.Function("jacobian", [Zall], [cs.jacobian(r, Zall)])  # 10x the cost of the residual
    z, err = z0, np.inf
    for _ in range(iters):
        out = residual(z)
        rv = np.array(out[0]).ravel()
        err = float(np.abs(rv).max())
        if err < 1e-12:
            break
        z = z - spsolve(csc_matrix(jac(z).sparse()), rv)
    d = float(z[-1]) if heading else 0.0
    fine, off = [], 0
    for st, traj in zip(steps, out[1:], strict=True):
        size = st.nodes.size
        X0 = z[off: off + size].reshape(st.nodes.shape, order="F")
        T = float(z[off + size])
        off += size + 1
        alpha = st.alpha.copy()
        if heading and st.stance == "L":
            alpha[heading[1]] += d  # Bézier basis sums to 1: a constant offset on every coefficient
        fine.append(dataclasses.replace(st, nodes=np.hstack([X0[:, :1], np.array(traj)]), T=T, alpha=alpha))
    return fine, d, err


def to_orbit(model: RobotModel, sol: GaitSolution, hashes: dict[str, str] | None = None) -> Orbit:
    """The orbit artifact of a solved gait, with its figures of merit."""
    S = mirror_matrix(model.spec)
    act = model.index(model.actuators)
    right = sol.steps[0]
    left = None
    if len(sol.steps) == 2:
        lf = sol.steps[1]
        left = LeftStep(lf.nodes, lf.T, lf.alpha, lf.c, lf.theta_range)
    orbit = Orbit(model.spec.name, right.nodes, right.T, right.alpha, right.c, right.theta_range, S,
                  S[np.ix_(act, act)], hashes or {}, {}, left)
    orbit.metrics = gait_metrics(model, orbit) | {
        "solver_status": sol.solver_status, "solver_iterations": sol.solver_iterations,
        "seconds": sol.seconds, "constraint_violation": sol.constraint_violation,
        "heading_torque": sol.heading_torque, "fixed_point_residual": sol.fixed_point_residual,
        "objective": sol.objective, "stages": sol.stages}
    return orbit


def node_signals(model: RobotModel, orbit: Orbit, stance: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u (nodes, actuators), q̈ (nodes, n) and the ground reaction force (nodes, 3) at the
    nodes of one stance phase of the orbit."""
    ph, n = orbit.phase(stance), model.n
    X = ph.nodes
    u = np.array([np.array(ph.law(X[:n, k])).ravel() for k in range(ph.steps + 1)])
    qdd = np.array([np.array(model[f"forward_dynamics_{stance}"](X[:n, k], X[n:, k], u[k])).ravel()
                    for k in range(ph.steps + 1)])
    F = np.array([np.array(model[f"grf_{stance}"](X[:n, k], X[n:, k], qdd[k])).ravel()
                  for k in range(ph.steps + 1)])
    return u, qdd, F


def gait_metrics(model: RobotModel, orbit: Orbit) -> dict:
    """Step length, period, speed, CMT, peak torque, normal force and friction ratio at
    the nodes of both steps (per step as well for a free gait)."""
    weight = model.total_mass * model.spec.gravity
    n, act = model.n, model.index(model.actuators)
    per = {}
    for s in ("R", "L"):
        ph = orbit.phase(s)
        X = ph.nodes
        u, _, F = node_signals(model, orbit, s)
        power = np.abs(u * X[n:][act].T).sum(axis=1)
        feet = model[f"feet_{s}"](X[:n, -1], X[n:, -1])
        per[s] = {"step_length": float(np.array(feet[1 if s == "R" else 0])[1, 0]), "step_duration": ph.T,
                  "work": float(np.trapezoid(power, dx=ph.h)), "peak_torque": float(np.abs(u).max()),
                  "min_normal_force": float(F[:, 2].min()),
                  "max_friction_ratio": float((np.hypot(F[:, 0], F[:, 1]) / F[:, 2]).max())}
    R, L = per["R"], per["L"]
    length, period = R["step_length"] + L["step_length"], R["step_duration"] + L["step_duration"]
    out = {"step_length": length / 2, "period": period, "step_duration": period / 2,
           "speed": length / period, "cmt": (R["work"] + L["work"]) / (weight * length),
           "peak_torque": max(R["peak_torque"], L["peak_torque"]),
           "min_normal_force": min(R["min_normal_force"], L["min_normal_force"]),
           "max_friction_ratio": max(R["max_friction_ratio"], L["max_friction_ratio"]),
           "symmetric": orbit.symmetric}
    if not orbit.symmetric:
        out["steps"] = per
    return out
