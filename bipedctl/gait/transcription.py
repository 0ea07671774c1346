"""The gait NLP (Assumption 1's orbit by multiple shooting): one RK4 step per shooting
interval with implicit stage accelerations (ID(q, q̇, q̈) = B u*(θ)), Ipopt as the solver.
Single shooting is hopeless: the open-loop stride amplifies errors by ~1e8.

Decision variables per step (the right one, and for a free gait the left one; a
symmetric gait's left step is the right one's mirror image): the shooting nodes X_k, the
RK4 stage accelerations, the step duration T and the Bézier coefficients α of u*(θ).
Because u* is a low-degree polynomial in θ, the torques cannot chatter on the mesh,
which is what otherwise lets a |power| objective cheat. Parameters: the objective blend,
each step's (length, duration) targets, and a proximal weight and reference for warm
re-solves.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from math import comb

import casadi as cs
import numpy as np

from bipedctl.config.errors import ConfigError
from bipedctl.config.gait import GaitSpec
from bipedctl.gait.flow import bezier
from bipedctl.gait.orbit import StepSolution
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
    tau = np.array([np.array(model.pinned(stance).inverse_dynamics(X[:n, k], X[n:, k], acc[:, k])).ravel()
                    for k in range(N + 1)])[:, model.index(model.actuators)]
    th = c @ X[:n]
    s = (th - th[0]) / (th[-1] - th[0])
    basis = np.column_stack([comb(d, k) * s**k * (1 - s) ** (d - k) for k in range(d + 1)])
    alpha = np.linalg.lstsq(basis, tau, rcond=None)[0].T
    A = np.tile(acc[:, :N], (4, 1))  # (4n, N): the same guess at the four RK4 stages
    return A, alpha


@dataclass(frozen=True)
class _Units:
    """The NLP's unit of length, time and torque, relative to the shipped human biped (exactly
    1 for it, ``RobotScale.exact_ratio``): every variable and constraint is posed in them, so a
    geometrically similar robot gives Ipopt the same numbers and so the same optimum."""

    L: float
    t: float
    torque: float

    @classmethod
    def of(cls, model: RobotModel) -> _Units:
        sc = GaitScale.of(model)
        return cls(*(sc.exact_ratio(u) for u in ("L", "t", "mgL")))

    @property
    def force(self) -> float:
        return self.torque / self.L


@dataclass
class _Var:
    sym: cs.MX  # the NLP's (dimensionless) variable
    expr: cs.MX  # the quantity in SI units: sym × unit
    lo: np.ndarray
    hi: np.ndarray
    guess: np.ndarray
    unit: np.ndarray  # per entry, column-major


def _ones(unit) -> bool:
    return bool(np.all(np.asarray(unit) == 1.0))


class _Transcription:
    """Decision variables (with bounds and initial guesses) and constraints of the gait NLP,
    each posed in the robot's units (``_Units``): a variable is its SI value over its unit, a
    constraint row its SI residual over its unit."""

    def __init__(self, units: _Units) -> None:
        self.units = units
        self.vars: list[_Var] = []
        self.g, self.lbg, self.ubg, self.blocks, self.row_units = [], [], [], [], []

    def var(self, name: str, shape: tuple[int, int], guess, lo=-np.inf, hi=np.inf, unit=1.0) -> cs.MX:
        """A variable in SI units (its NLP entry is value / ``unit``; unit broadcast to shape)."""
        sym = cs.MX.sym(name, *shape)
        size = shape[0] * shape[1]

        def flat(v):
            a = np.asarray(v, dtype=float)
            return np.broadcast_to(a.reshape(shape, order="F") if a.size == size else a, shape).ravel("F")
        u = flat(unit)
        expr = sym if _ones(u) else sym * cs.DM(u.reshape(shape, order="F"))
        self.vars.append(_Var(sym, expr, flat(lo) / u, flat(hi) / u, flat(guess) / u, u))
        return expr

    def warm_start(self, values: dict[str, np.ndarray]) -> None:
        """Replace the guesses of the variables named in ``values`` (SI units)."""
        for v in self.vars:
            if v.sym.name() in values:
                v.guess = np.asarray(values[v.sym.name()], dtype=float).ravel("F") / v.unit

    def values(self, w: np.ndarray) -> dict[str, np.ndarray]:
        return {v.sym.name(): self.value(w, v.expr) for v in self.vars}

    def _find(self, expr: cs.MX) -> tuple[int, _Var]:
        off = 0
        for v in self.vars:
            if v.expr is expr or v.sym is expr:
                return off, v
            off += v.sym.numel()
        raise KeyError(str(expr))

    def offset(self, expr: cs.MX) -> int:
        return self._find(expr)[0]

    def value(self, w: np.ndarray, expr: cs.MX) -> np.ndarray:
        """The variable ``expr`` at the NLP point ``w``, in SI units."""
        off, v = self._find(expr)
        return (w[off: off + v.sym.numel()] * v.unit).reshape(v.sym.shape, order="F")

    @property
    def rows(self) -> int:
        return sum(size for _, size in self.blocks)

    def add(self, expr, lo, hi, unit=1.0) -> None:
        """Constraint lo ≤ expr ≤ hi (SI units), posed as rows divided by ``unit``
        (a scalar, or one per row of vec(expr))."""
        expr = cs.vec(expr)
        rows = expr.shape[0]
        u = np.broadcast_to(np.asarray(unit, dtype=float).ravel("F"), rows)
        self.blocks.append((sys._getframe(1).f_lineno, rows))
        self.g.append(expr if _ones(u) else expr / cs.DM(u))
        self.lbg.append(np.broadcast_to(lo, rows).astype(float) / u)
        self.ubg.append(np.broadcast_to(hi, rows).astype(float) / u)
        self.row_units.append(u)

    def arrays(self):
        cat = np.concatenate
        return (cs.veccat(*[v.sym for v in self.vars]), cat([v.lo for v in self.vars]),
                cat([v.hi for v in self.vars]), cat([v.guess for v in self.vars]),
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
    weight = model.weight
    pinned = model.pinned(stance)

    xk, acc = cs.SX.sym("x", 2 * n), cs.SX.sym("a", n, 4)
    h, al, th = cs.SX.sym("h"), cs.SX.sym("alpha", m, d + 1), cs.SX.sym("th", 2)

    def u_of(q):
        return bezier(al, (cs.dot(cs.DM(c), q) - th[0]) / (th[1] - th[0]))

    q, v = xk[:n], xk[n:]
    stages = [(q, v)]
    for j, frac in ((0, 0.5), (1, 0.5), (2, 1.0)):
        stages.append((q + frac * h * stages[j][1], v + frac * h * acc[:, j]))
    res = cs.vertcat(*[pinned.inverse_dynamics(qs, vs, acc[:, j]) - B @ u_of(qs) for j, (qs, vs) in enumerate(stages)])
    kq = sum(w * s[1] for w, s in zip((1, 2, 2, 1), stages, strict=True))
    kv = acc @ cs.DM([1, 2, 2, 1])
    x_next = xk + h / 6 * cs.vertcat(kq, kv)
    swing_p, swing_v = pinned.swing_foot(q, v)
    interval = cs.Function(f"interval_{stance}", [xk, cs.vec(acc), h, cs.vec(al), th],
                           [x_next, res, u_of(q), pinned.grf(q, v, acc[:, 0]), swing_p, swing_v])
    mapped = interval.map(N, "serial")  # expanded to SX with the NLP

    lim = {j.name: j.limits for j in model.spec.joints if j.limits}
    Xlo, Xhi = -np.inf * np.ones((2 * n, N + 1)), np.inf * np.ones((2 * n, N + 1))
    for i, name in enumerate(model.coordinates):
        if name in lim:
            Xlo[i], Xhi[i] = lim[name]
    heading = model.heading_coordinate()
    if spec.yaw_amplitude is not None and heading is not None:
        Xlo[heading], Xhi[heading] = -spec.yaw_amplitude, spec.yaw_amplitude
    Ag, al_g = _dynamic_guess(model, stance, Xg, T0, c, d)
    th_g = [c @ Xg[:n, 0], c @ Xg[:n, N]]
    sg = (c @ Xg[:n] - th_g[0]) / (th_g[1] - th_g[0])
    ug = np.array([np.array(bezier(cs.DM(al_g), sk)).ravel() for sk in sg[:N]]).T
    pw = ug * Xg[n:, :N][model.index(model.actuators)]

    s, un = stance, tr.units
    state = np.tile(np.r_[np.ones(n), np.full(n, 1 / un.t)][:, None], (1, N + 1))  # rad, rad/s
    power = un.torque / un.t
    X = tr.var(f"X_{s}", (2 * n, N + 1), Xg, Xlo, Xhi, unit=state)
    A = tr.var(f"A_{s}", (4 * n, N), Ag, unit=1 / un.t**2)
    scale = GaitScale.of(model)
    T = tr.var(f"T_{s}", (1, 1), T0, *scale.step_time_bounds, unit=un.t)
    limit = np.tile(_torque_limits(model, spec)[:, None], (1, d + 1))
    alpha = tr.var(f"alpha_{s}", (m, d + 1), al_g, -limit, limit, unit=un.torque)
    Pp = tr.var(f"Pp_{s}", (m, N), np.maximum(pw, 0), 0.0, unit=power)
    Pm = tr.var(f"Pm_{s}", (m, N), np.maximum(-pw, 0), 0.0, unit=power)
    thv = tr.var(f"theta_range_{s}", (2, 1), th_g)  # θ⁺, θ⁻: two dense columns, not 2·2n
    # Per-interval copies of the shared quantities (T, α, θ±), chained by equalities: a
    # variable that enters every interval makes the Lagrangian's Hessian expensive to
    # colour and (expanded) to build; the copies keep it block-banded.
    Tk = tr.var(f"T_k_{s}", (1, N), T0, unit=un.t)
    Alk = tr.var(f"alpha_k_{s}", (m * (d + 1), N), np.tile(al_g.ravel("F")[:, None], (1, N)), unit=un.torque)
    Thk = tr.var(f"theta_k_{s}", (2, N), np.tile(np.array(th_g)[:, None], (1, N)))
    Xn, R, U, Fn, Psw, _ = mapped(X[:, :N], A, Tk / N, Alk, Thk)

    tr.add(Xn - X[:, 1:], 0, 0, unit=state[:, 1:])  # shooting continuity
    tr.add(thv - cs.vertcat(cs.dot(cs.DM(c), X[:n, 0]), cs.dot(cs.DM(c), X[:n, N])), 0, 0)
    chain = cs.vertcat(Tk, Alk, Thk)
    chain_unit = np.r_[un.t, np.full(m * (d + 1), un.torque), 1.0, 1.0]
    tr.add(chain[:, 0] - cs.vertcat(T, cs.vec(alpha), thv), 0, 0, unit=chain_unit)
    tr.add(chain[:, 1:] - chain[:, :-1], 0, 0, unit=np.tile(chain_unit[:, None], (1, N - 1)))
    tr.add(R, 0, 0, unit=un.torque)  # dynamics at every RK4 stage
    tr.add(Psw[2, 1:], FOOT_ABOVE * scale.leg_length, np.inf, unit=un.L)  # swing foot above the ground ...
    if spec.clearance_profile == "parabola":  # ... under a parabola of height `clearance`
        frac = np.arange(1, N) / N
        tr.add(Psw[2, 1:] - cs.DM(4 * spec.clearance * frac * (1 - frac)).T, 0, np.inf, unit=un.L)
    else:  # ... with the clearance at mid-step
        tr.add(Psw[2, N // 2], spec.clearance, np.inf, unit=un.L)
    tr.add(Fn[2, :], spec.min_normal_force * weight, np.inf, unit=un.force)
    tr.add(spec.friction**2 * Fn[2, :] ** 2 - Fn[0, :] ** 2 - Fn[1, :] ** 2, 0, np.inf, unit=un.force**2)
    tr.add(cs.DM(c).T @ X[n:, :], THETA_RATE / scale.time, np.inf, unit=1 / un.t)  # θ strictly increasing
    if spec.landing_acceleration is not None:  # q̈ at the last RK4 stage, t = T
        tr.add(A[3 * n:, N - 1], -spec.landing_acceleration, spec.landing_acceleration, unit=1 / un.t**2)
    if spec.start_acceleration is not None:  # q̈ at the first RK4 stage, t = 0
        tr.add(A[:n, 0], -spec.start_acceleration, spec.start_acceleration, unit=1 / un.t**2)
    qd_act = X[n:, :N][model.index(model.actuators), :]
    tr.add(U * qd_act - (Pp - Pm), 0, 0, unit=power)
    mgl = weight * scale.leg_length
    return _StepVars(stance, c, X, T, alpha, cs.sumsqr(U) / (mgl**2 * N),
                     cs.sum2(Tk / N * cs.sum1(Pp + Pm)),
                     cs.sumsqr(alpha[:, 1:] - alpha[:, :-1]) * d**2 / (mgl**2 * (d + 1)))


def _torque_limits(model: RobotModel, spec: GaitSpec) -> np.ndarray:
    """Per actuator: the joint's own effort limit where the robot spec has one, and never above
    the gait's torque_limit (u*(θ) is a Bézier polynomial: bounded coefficients bound it)."""
    effort = {j.name: j.effort for j in model.spec.joints if j.effort is not None}
    return np.array([min(spec.torque_limit, effort.get(a, np.inf)) for a in model.actuators])


def static_torque_problems(model: RobotModel, spec: GaitSpec) -> list[tuple[str, str]]:
    """(key, message) per actuator whose torque limit (the gait's ``torque_limit`` or the
    joint's ``effort``) is below the gravity torque G(q) it must hold in the initial guess's
    mid-step posture: a gait the optimizer could only fail on, caught before the solve."""
    spec = GaitScale.of(model).resolved(spec)
    T = spec.step_duration or spec.length / spec.speed
    q = _initial_guess(model, spec, 2, T)[: model.n, 1]
    gravity = np.abs(np.array(model.pinned("R").bias(q, np.zeros(model.n))).ravel()[model.index(model.actuators)])
    return [("torque_limit", f"{a} must hold {g:.3g} N m against gravity at mid-step, above its limit "
             f"{lim:.3g} N m (the gait's torque_limit or the joint's effort)")
            for a, g, lim in zip(model.actuators, gravity, _torque_limits(model, spec), strict=True) if lim < g]


def _impact(tr: _Transcription, model: RobotModel, spec: GaitSpec, stance: str, x_minus, guess):
    """The impact ending ``stance``, implicit in extended coordinates: M_e(q̇_e⁺ − q̇_e⁻) = J_newᵀ Λ,
    J_new q̇_e⁺ = 0; the trailing foot must lift off, the impulse push. Returns q̇⁺."""
    n, nt, ne = model.n, model.n_translation, model.n_ext
    rows = [AXIS_INDEX[a] for a in model.spec.base.translation]
    qN, vN = x_minus[:n], x_minus[n:]
    qd_plus_g, imp_g, _ = model.pinned(stance).impact(guess[:n], guess[n:])
    _, qde_plus_g = model.pinned(OTHER[stance]).base(guess[:n], qd_plus_g)
    un = tr.units
    rates = np.r_[np.full(nt, un.L / un.t), np.full(n, 1 / un.t)]  # m/s for the base, rad/s
    momentum = np.r_[np.full(nt, un.force * un.t), np.full(n, un.torque * un.t)]  # N s, N m s
    qde_p = tr.var(f"qde_plus_{stance}", (ne, 1), np.array(qde_plus_g).ravel(), unit=rates)
    lam = tr.var(f"impulse_{stance}", (nt, 1), np.array(imp_g).ravel()[rows], unit=un.force * un.t)
    qe_m, qde_m = model.pinned(stance).base(qN, vN)
    JR, JL = model.floating.foot_jacobians(qe_m)  # one call: the NLP's expression graph as shipped
    J_new, J_old = (JL, JR) if stance == "R" else (JR, JL)
    J_new = J_new[rows, :]
    tr.add(model.floating.mass_matrix(qe_m) @ (qde_p - qde_m) - J_new.T @ lam, 0, 0, unit=momentum)
    tr.add(J_new @ qde_p, 0, 0, unit=un.L / un.t)
    impulse = cs.MX.zeros(3)
    for i, r in enumerate(rows):
        impulse[r] = lam[i]
    # the trailing foot leaves the ground
    tr.add((J_old @ qde_p)[2], spec.liftoff_velocity, np.inf, unit=un.L / un.t)
    tr.add(impulse[2], 0, np.inf, unit=un.force * un.t)
    tr.add(spec.friction**2 * impulse[2] ** 2 - impulse[0] ** 2 - impulse[1] ** 2, 0, np.inf,
           unit=(un.force * un.t) ** 2)
    return qde_p[nt:]


def _landing(tr: _Transcription, model: RobotModel, spec: GaitSpec, stance: str, x_minus, targets) -> int:
    """Guard S at the end of ``stance`` (swing foot on the ground, descending), the step's
    length target and its width (3D); returns the row of the length constraint."""
    n = model.n
    p, v = model.pinned(stance).swing_foot(x_minus[:n], x_minus[n:])
    side, un = (-1.0 if stance == "R" else 1.0), tr.units
    tr.add(p[2], 0, 0, unit=un.L)
    tr.add(v[2], -np.inf, -spec.landing_velocity, unit=un.L / un.t)
    if spec.landing_tangential_velocity is not None:
        tr.add(v[0] ** 2 + v[1] ** 2, 0, spec.landing_tangential_velocity**2, unit=(un.L / un.t) ** 2)
    row = tr.rows
    tr.add(p[1] - targets[0], 0, 0, unit=un.L)
    if model.n_translation == 3 and spec.step_width is not None:
        tr.add(p[0] - side * spec.step_width, 0, 0, unit=un.L)
    return row


def _steps_of(tr: _Transcription, steps: list[_StepVars], w: np.ndarray, n: int, N: int) -> list[StepSolution]:
    """The NLP point ``w`` as one StepSolution per step (on the NLP's coarse grid)."""
    out = []
    for st in steps:
        X = tr.value(w, st.X)
        out.append(StepSolution(st.stance, X, float(tr.value(w, st.T)[0, 0]), tr.value(w, st.alpha),
                                st.c, (float(st.c @ X[:n, 0]), float(st.c @ X[:n, N]))))
    return out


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


def goal_of(spec: GaitSpec, n_steps: int) -> np.ndarray:
    """The NLP's target parameters: (length, duration) per step."""
    T0 = spec.step_duration or spec.length / spec.speed
    return np.array([spec.length, T0] * n_steps)


@dataclass
class GaitNLP:
    """The transcribed gait NLP with its Ipopt solver, and the log of its solves."""

    solver: cs.Function
    tr: _Transcription
    steps: list[_StepVars]
    target_rows: np.ndarray  # the constraint rows whose right-hand sides are the targets
    bounds: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # lbw, ubw, lbg, ubg
    guess: np.ndarray
    log: Callable[[str], None] | None = None
    stages: list[dict] = field(default_factory=list)

    @property
    def target_units(self) -> np.ndarray:
        """The units the target rows are posed in (their right-hand sides move by Δtarget / unit)."""
        return np.concatenate(self.tr.row_units)[self.target_rows]

    @classmethod
    def build(cls, model: RobotModel, spec: GaitSpec, warm: dict[str, np.ndarray] | None = None,
              print_level: int = 0, log: Callable[[str], None] | None = None) -> GaitNLP:
        """Transcribe ``spec`` (resolved to the robot's units); ``warm``: NLP values by name."""
        n, N = model.n, spec.intervals
        S = mirror_matrix(model.spec)
        S2 = np.kron(np.eye(2), S)
        c = phasing_vector(model, spec)
        weight = model.weight
        T0 = spec.step_duration or spec.length / spec.speed
        Xg = _initial_guess(model, spec, N, T0)
        stances = ("R",) if spec.symmetric else ("R", "L")
        tr = _Transcription(_Units.of(model))
        un = tr.units
        state = np.r_[np.ones(n), np.full(n, 1 / un.t)]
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
            tr.add(st.T - targets[2 * i + 1], 0, 0, unit=un.t)
            if spec.symmetric:  # periodic through the impact and the mirror
                tr.add(nxt.X[:n, 0] - cs.DM(S) @ x_minus[:n], 0, 0)
                tr.add(nxt.X[n:, 0] - cs.DM(S) @ qd_plus, 0, 0, unit=state[n:])
            else:
                tr.add(nxt.X[:n, 0] - x_minus[:n], 0, 0)
                tr.add(nxt.X[n:, 0] - qd_plus, 0, 0, unit=state[n:])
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
        return cls(solver, tr, steps, np.array(target_rows), (lbw, ubw, lbg_, ubg_), wg, log)

    def params(self, p: float, tgt: np.ndarray, weight: float = 0.0, ref: np.ndarray | None = None) -> np.ndarray:
        return np.concatenate([[p], tgt, [weight], self.guess if ref is None else ref])

    def solve(self, p: float, name: str, x0: np.ndarray, tgt: np.ndarray, weight: float = 0.0):
        """One Ipopt solve from ``x0`` at objective blend ``p`` and targets ``tgt``, logged
        in ``stages``; returns (solution, success)."""
        lbw, ubw, lbg, ubg = self.bounds
        t0 = time.perf_counter()
        sol = self.solver(x0=x0, p=self.params(p, tgt, weight, x0), lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg)
        st = self.solver.stats()
        self.stages.append({"objective": name, "status": st["return_status"],
                            "iterations": st["iter_count"], "seconds": time.perf_counter() - t0})
        if self.log:
            self.log(f"gait NLP ({name}): {st['return_status']} in {st['iter_count']} iterations, "
                     f"{self.stages[-1]['seconds']:.1f} s")
        return sol, bool(st["success"])

    def violation(self, sol: dict) -> float:
        """The largest constraint violation of a solution."""
        _, _, lbg, ubg = self.bounds
        g = np.array(sol["g"]).ravel()
        return float(np.max(np.maximum(lbg - g, 0) + np.maximum(g - ubg, 0)))

    def steps_at(self, w: np.ndarray, model: RobotModel, spec: GaitSpec) -> list[StepSolution]:
        return _steps_of(self.tr, self.steps, w, model.n, spec.intervals)
