"""Gait design: a symmetric period-one walking orbit by multiple shooting with the
production RK4 grid itself, so the optimum is a fixed point of the discrete map by
construction (single shooting is hopeless: the open-loop stride amplifies errors by
~1e8, so no re-integration can reproduce the orbit to 1e-7), with implicit stage
accelerations (ID(q, q̇, q̈) = B u*(θ)), Ipopt, and one
shooting interval per production step.

Decision variables (right stance; the left step is its mirror image): the shooting
nodes X_k, the RK4 stage accelerations, the step duration T and the Bézier coefficients
α of u*(θ). Because u* is a low-degree polynomial in θ, the torques cannot chatter on
the mesh, which is what otherwise lets a |power| objective cheat.
"""

from __future__ import annotations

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
from bipedctl.gait.orbit import Orbit
from bipedctl.model.mirror import mirror_matrix
from bipedctl.model.robot import RobotModel


def default_phasing(model: RobotModel) -> np.ndarray:
    """θ = −(torso pitch + hip pitch) + knee · l_s/(l_t + l_s): the sagittal angle of the
    right (stance) leg's hip-to-foot line, linearized in the joint angles; increases
    as the hip passes over the stance foot."""
    spec = model.spec
    links = {lk.name: lk for lk in spec.links}
    shank = links[spec.feet["right"].link]
    l_thigh = float(np.linalg.norm(shank.origin))
    l_shank = float(np.linalg.norm(spec.feet["right"].point))
    c = np.zeros(model.n)
    names = model.coordinates
    c[names.index("torso_pitch")] = -1.0
    c[names.index("right_hip_pitch")] = -1.0
    c[names.index("right_knee")] = l_shank / (l_thigh + l_shank)
    return c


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
class GaitSolution:
    nodes: np.ndarray  # (2n, N+1) right-stance states on the production RK4 grid
    T: float
    alpha: np.ndarray
    c: np.ndarray
    theta_range: tuple[float, float]
    solver_status: str
    solver_iterations: int
    seconds: float
    constraint_violation: float  # max over shooting defects, dynamics and constraints
    objective: str
    stages: list[dict]


def _initial_guess(model: RobotModel, spec: GaitSpec, N: int, T: float):
    names, n = model.coordinates, model.n
    leg = 0.9275
    a = float(np.arcsin(min(0.9, spec.length / 2 / leg)))
    s = np.linspace(0, 1, N + 1)
    q = np.zeros((n, N + 1))

    def put(name, vals):
        if name in names:
            q[names.index(name)] = vals

    put("right_hip_pitch", a * (1 - 2 * s))
    put("right_knee", 0.1 + 0 * s)
    put("left_hip_pitch", -a * (1 - 2 * s))
    put("left_knee", 0.15 + 0.7 * np.sin(np.pi * s) ** 2)
    if "right_hip_roll" in names:  # 3D: pelvis centred over the stance foot, feet `width` apart
        hip = abs(next(lk.origin[0] for lk in model.spec.links if lk.name == model.spec.feet["right"].link
                       or any(j.name == "right_hip_roll" for j in lk.joints)))
        width = spec.step_width if spec.step_width is not None else 2 * hip
        put("right_hip_roll", np.arctan(hip / leg) + 0 * s)
        put("left_hip_roll", np.arctan((width - hip) / leg) + 0 * s)
    qd = np.gradient(q, T / N, axis=1)
    return np.vstack([q, qd])


def _dynamic_guess(model: RobotModel, X: np.ndarray, T: float, c: np.ndarray, d: int):
    """Stage accelerations by differencing the guessed velocities, and the Bézier u*(θ) that
    best matches the inverse-dynamics torques of the actuated joints (least squares)."""
    n, N = model.n, X.shape[1] - 1
    acc = np.gradient(X[n:], T / N, axis=1)
    tau = np.array([np.array(model["inverse_dynamics_R"](X[:n, k], X[n:, k], acc[:, k])).ravel()
                    for k in range(N + 1)])[:, model.index(model.actuators)]
    th = c @ X[:n]
    s = (th - th[0]) / (th[-1] - th[0])
    basis = np.column_stack([comb(d, k) * s**k * (1 - s) ** (d - k) for k in range(d + 1)])
    alpha = np.linalg.lstsq(basis, tau, rcond=None)[0].T
    A = np.tile(acc[:, :N], (4, 1))  # (4n, N): the same guess at the four RK4 stages
    return A, alpha


def solve_gait(model: RobotModel, spec: GaitSpec, *, log: Callable[[str], None] | None = None,
               print_level: int = 0) -> GaitSolution:
    """Design the orbit; raises nothing on failure, the status says what happened."""
    t_start = time.perf_counter()
    n, m = model.n, len(model.actuators)
    N, d = spec.intervals, spec.bezier_degree
    S = mirror_matrix(model.spec)
    c = phasing_vector(model, spec)
    B = cs.DM(model.input_matrix)
    weight = model.total_mass * model.spec.gravity
    leg = 0.9275
    idR, grf, feet = model["inverse_dynamics_R"], model["grf_R"], model["feet_R"]

    # -- one shooting interval as a function, mapped over the mesh -------------------
    xk, acc = cs.SX.sym("x", 2 * n), cs.SX.sym("a", n, 4)
    h, al, th = cs.SX.sym("h"), cs.SX.sym("alpha", m, d + 1), cs.SX.sym("th", 2)

    def u_of(q):
        return bezier(al, (cs.dot(cs.DM(c), q) - th[0]) / (th[1] - th[0]))

    q, v = xk[:n], xk[n:]
    stages = [(q, v)]
    for j, frac in ((0, 0.5), (1, 0.5), (2, 1.0)):
        stages.append((q + frac * h * stages[j][1], v + frac * h * acc[:, j]))
    res = cs.vertcat(*[idR(qs, vs, acc[:, j]) - B @ u_of(qs) for j, (qs, vs) in enumerate(stages)])
    kq = sum(w * s[1] for w, s in zip((1, 2, 2, 1), stages, strict=True))
    kv = acc @ cs.DM([1, 2, 2, 1])
    x_next = xk + h / 6 * cs.vertcat(kq, kv)
    u0 = u_of(q)
    F = grf(q, v, acc[:, 0])
    _, p_sw, _, v_sw = feet(q, v)
    interval = cs.Function("interval", [xk, cs.vec(acc), h, cs.vec(al), th],
                           [x_next, res, u0, F, p_sw, v_sw])
    mapped = interval.map(N, "serial")  # expanded to SX with the NLP

    X = cs.MX.sym("X", 2 * n, N + 1)
    A = cs.MX.sym("A", 4 * n, N)
    T = cs.MX.sym("T")
    alpha = cs.MX.sym("alpha", m, d + 1)
    thv = cs.MX.sym("theta_range", 2)  # θ⁺, θ⁻ as variables: two dense columns, not 2·2n
    # Per-interval copies of the shared quantities (T, α, θ±), chained by equalities: a
    # variable that enters every interval makes the Lagrangian's Hessian expensive to
    # colour and (expanded) to build; the copies keep it block-banded.
    Tk = cs.MX.sym("T_k", 1, N)
    Alk = cs.MX.sym("alpha_k", m * (d + 1), N)
    Thk = cs.MX.sym("theta_k", 2, N)
    Xn, R, U, Fn, Psw, Vsw = mapped(X[:, :N], A, Tk / N, Alk, Thk)
    g, lbg, ubg, blocks = [], [], [], []

    def add(expr, lo, hi):
        expr = cs.vec(expr)
        blocks.append((sys._getframe(1).f_lineno, expr.shape[0]))
        g.append(expr)
        lbg.append(np.broadcast_to(lo, expr.shape[0]).astype(float))
        ubg.append(np.broadcast_to(hi, expr.shape[0]).astype(float))

    add(Xn - X[:, 1:], 0, 0)  # shooting continuity
    add(thv - cs.vertcat(cs.dot(cs.DM(c), X[:n, 0]), cs.dot(cs.DM(c), X[:n, N])), 0, 0)
    chain = cs.vertcat(Tk, Alk, Thk)
    first = cs.vertcat(T, cs.vec(alpha), thv)
    add(chain[:, 0] - first, 0, 0)
    add(chain[:, 1:] - chain[:, :-1], 0, 0)
    add(R, 0, 0)  # dynamics at every RK4 stage
    qN, vN = X[:n, N], X[n:, N]
    # the R→L impact, implicit in extended coordinates: M_e(q̇_e⁺ − q̇_e⁻) = J_Lᵀ Λ, J_L q̇_e⁺ = 0
    nt, ne = model.n_translation, model.n_ext
    qde_p, lam = cs.MX.sym("qde_plus", ne), cs.MX.sym("impulse", nt)
    qe_m, qde_m = model["base_R"](qN, vN)
    rows = [{"x": 0, "y": 1, "z": 2}[a] for a in model.spec.base.translation]
    JR, JL = model["foot_jacobians_ext"](qe_m)
    JL = JL[rows, :]
    add(model["mass_matrix_ext"](qe_m) @ (qde_p - qde_m) - JL.T @ lam, 0, 0)
    add(JL @ qde_p, 0, 0)
    qd_plus = qde_p[nt:]
    impulse = cs.MX.zeros(3)
    for i, r in enumerate(rows):
        impulse[r] = lam[i]
    v_lift = JR @ qde_p
    add(X[:n, 0] - cs.DM(S) @ qN, 0, 0)  # periodic through the impact and the mirror
    add(X[n:, 0] - cs.DM(S) @ qd_plus, 0, 0)
    _, pL, _, vL = feet(qN, vN)
    add(pL[2], 0, 0)  # guard: left foot on the ground ...
    add(vL[2], -np.inf, -0.02)  # ... and descending
    # step length and duration targets as parameters: the refined orbit's RK4 error shifts
    # both slightly, and a warm re-solve with corrected targets removes that offset
    targets = cs.MX.sym("targets", 2)
    target_rows = sum(size for _, size in blocks) + np.arange(2)
    add(pL[1] - targets[0], 0, 0)
    add(T - targets[1], 0, 0)
    if model.n_translation == 3 and spec.step_width is not None:
        add(pL[0] + spec.step_width, 0, 0)
    add(v_lift[2], 0.02, np.inf)  # the trailing foot leaves the ground
    add(impulse[2], 0, np.inf)
    add(spec.friction**2 * impulse[2] ** 2 - impulse[0] ** 2 - impulse[1] ** 2, 0, np.inf)
    add(Psw[2, 1:], 0.002, np.inf)  # swing foot above the ground ...
    add(Psw[2, N // 2], spec.clearance, np.inf)  # ... with the clearance at mid-step
    add(Fn[2, :], spec.min_normal_force * weight, np.inf)
    add(spec.friction**2 * Fn[2, :] ** 2 - Fn[0, :] ** 2 - Fn[1, :] ** 2, 0, np.inf)
    add(cs.DM(c).T @ X[n:, :], 0.05, np.inf)  # θ strictly increasing
    if model.n_translation == 3:
        add(X[0, 0] + X[0, N], 0, 0)  # yaw: mirror-symmetric about the walking direction

    mgl = weight * leg
    effort = cs.sumsqr(U) / (mgl**2 * N)  # (1/T) ∫‖u‖² dt / (m g l)²
    Pp, Pm = cs.MX.sym("Pp", m, N), cs.MX.sym("Pm", m, N)
    qd_act = X[n:, :N][model.index(model.actuators), :]
    add(U * qd_act - (Pp - Pm), 0, 0)
    cmt = cs.sum2(Tk / N * cs.sum1(Pp + Pm)) / (weight * spec.length)

    w = cs.veccat(X, A, T, alpha, Pp, Pm, qde_p, lam, thv, Tk, Alk, Thk)
    nx = w.shape[0]
    lbw, ubw = -np.inf * np.ones(nx), np.inf * np.ones(nx)
    # bounds: joint limits on nodes, T, torques through the Bézier convex hull, slacks ≥ 0
    lim = {j.name: j.limits for j in model.spec.joints if j.limits}
    Xlo, Xhi = -np.inf * np.ones((2 * n, N + 1)), np.inf * np.ones((2 * n, N + 1))
    for i, name in enumerate(model.coordinates):
        if name in lim:
            Xlo[i], Xhi[i] = lim[name]
    off = 0
    lbw[: X.numel()], ubw[: X.numel()] = Xlo.ravel("F"), Xhi.ravel("F")
    off = X.numel() + A.numel()
    lbw[off], ubw[off] = 0.2, 2.0
    off += 1
    lbw[off: off + alpha.numel()] = -spec.torque_limit
    ubw[off: off + alpha.numel()] = spec.torque_limit
    off += alpha.numel()
    lbw[off: off + 2 * m * N] = 0.0

    T0 = spec.step_duration or spec.length / spec.speed
    Xg = _initial_guess(model, spec, N, T0)
    Ag, al_g = _dynamic_guess(model, Xg, T0, c, d)
    # consistent guesses for the power slacks and the impact (velocities, impulse)
    th_g = c @ Xg[:n]
    sg = (th_g - th_g[0]) / (th_g[-1] - th_g[0])
    ug = np.array([np.array(bezier(cs.DM(al_g), sk)).ravel() for sk in sg[:N]]).T
    pw = ug * Xg[n:, :N][model.index(model.actuators)]
    qd_plus_g, imp_g, _ = model["impact_RL"](Xg[:n, N], Xg[n:, N])
    _, qde_plus_g = model["base_L"](Xg[:n, N], qd_plus_g)
    wg = np.concatenate([Xg.ravel("F"), Ag.ravel("F"), [T0], al_g.ravel("F"),
                         np.maximum(pw, 0).ravel("F"), np.maximum(-pw, 0).ravel("F"),
                         np.array(qde_plus_g).ravel(), np.array(imp_g).ravel()[rows],
                         [c @ Xg[:n, 0], c @ Xg[:n, N]],
                         np.full(N, T0), np.tile(al_g.ravel("F"), N),
                         np.tile([c @ Xg[:n, 0], c @ Xg[:n, N]], N)])
    # torque rate in θ: a steep u*(θ) is a strong positive state feedback through θ(q)
    # that makes the feedforward flow violently unstable
    rate = cs.sumsqr(alpha[:, 1:] - alpha[:, :-1]) * d**2 / (mgl**2 * (d + 1))
    p_obj = cs.MX.sym("p_obj")  # 0: effort only; 1: CMT + effort regularization
    f = ((1 - p_obj) * 10 * effort + p_obj * (cmt + spec.effort_weight * effort)
         + spec.rate_weight * rate)
    nlp = {"x": w, "p": cs.vertcat(p_obj, targets), "f": f, "g": cs.vertcat(*g)}
    opts = {"ipopt.print_level": print_level, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": spec.max_iter, "ipopt.tol": 1e-7, "ipopt.constr_viol_tol": 1e-10,
            "ipopt.acceptable_tol": 1e-5, "ipopt.acceptable_iter": 5,
            "ipopt.acceptable_constr_viol_tol": 1e-10,
            "expand": spec.expand}
    solver = cs.nlpsol("gait", "ipopt", nlp, opts)
    lbg_, ubg_ = np.concatenate(lbg), np.concatenate(ubg)
    if os.environ.get("BIPEDCTL_DEBUG_GAIT"):
        gf = cs.Function("g", [w], [cs.vertcat(*g)])
        gv, i0 = np.array(gf(wg)).ravel(), 0
        for line, size in blocks:
            sl = slice(i0, i0 + size)
            v = np.maximum(lbg_[sl] - gv[sl], 0) + np.maximum(gv[sl] - ubg_[sl], 0)
            print(f"initial guess: constraint at line {line}: max violation {v.max():.3g}")
            i0 += size
    stages_log = []
    goal = np.array([spec.length, T0])  # what the refined orbit must have
    wg_cold = wg

    def run(p: float, name: str, x0: np.ndarray, tgt: np.ndarray):
        t0 = time.perf_counter()
        sol = solver(x0=x0, p=np.concatenate([[p], tgt]), lbx=lbw, ubx=ubw, lbg=lbg_, ubg=ubg_)
        st = solver.stats()
        stages_log.append({"objective": name, "status": st["return_status"],
                           "iterations": st["iter_count"], "seconds": time.perf_counter() - t0})
        if log:
            log(f"gait NLP ({name}): {st['return_status']} in {st['iter_count']} iterations, "
                f"{stages_log[-1]['seconds']:.1f} s")
        return sol, bool(st["success"])

    # the CMT optimum straight from the cold guess; effort first only if that fails
    p_final = 0.0 if spec.objective == "effort" else 1.0
    sol, ok = run(p_final, spec.objective, wg_cold, goal)
    if not ok and p_final == 1.0:
        sol, ok = run(0.0, "effort", wg_cold, goal)
        if ok:
            sol, ok = run(1.0, "cmt", np.array(sol["x"]).ravel(), goal)
    targets_now = goal.copy()
    predictor = None
    for correction in range(4 if spec.substeps > 1 else 1):
        wg = np.array(sol["x"]).ravel() if predictor is None else predictor(targets_now)
        Xs = wg[: X.numel()].reshape((2 * n, N + 1), order="F")
        Ts = float(wg[X.numel() + A.numel()])
        al_s = wg[X.numel() + A.numel() + 1: X.numel() + A.numel() + 1 + alpha.numel()].reshape(
            (m, d + 1), order="F")
        theta_range = (float(c @ Xs[:n, 0]), float(c @ Xs[:n, N]))
        if predictor is None:
            gval = np.array(sol["g"]).ravel()
            viol = float(np.max(np.maximum(lbg_ - gval, 0) + np.maximum(gval - ubg_, 0)))
        resid = 0.0
        if spec.substeps == 1 or not ok:
            break
        t0 = time.perf_counter()
        law = FeedforwardLaw(al_s, c, theta_range)
        Xs, Ts, resid = refine_orbit(model, law, S, Xs, Ts, spec.substeps)
        got = np.array([float(feet(Xs[:n, -1], Xs[n:, -1])[1][1]), Ts])
        if log:
            log(f"orbit refined to {Xs.shape[1] - 1} RK4 steps: fixed-point residual {resid:.1e}, "
                f"step {got[0]:.5f} m in {got[1]:.5f} s ({time.perf_counter() - t0:.1f} s)")
        offset = goal - got
        if np.all(np.abs(offset) <= spec.timing_tol * goal) or correction == 3:
            break
        # the coarse grid's RK4 error shifts length and duration a little: aim the NLP past
        # the goal by that offset, moving its optimum by first-order sensitivity (no re-solve)
        if predictor is None:
            predictor = OptimumPredictor(solver, sol, np.concatenate([[p_final], targets_now]),
                                         lbg_, ubg_, target_rows)
        targets_now = targets_now + offset
    return GaitSolution(Xs, Ts, al_s, c, theta_range, stages_log[-1]["status"],
                        sum(s["iterations"] for s in stages_log), time.perf_counter() - t_start,
                        max(viol, resid), spec.objective, stages_log)


class OptimumPredictor:
    """First-order change of an Ipopt optimum with the right-hand sides of some equality
    constraints (NLP parametric sensitivity): the KKT system at the optimum with the active
    set frozen, [[∇²L, J_aᵀ], [J_a, −εI]] [Δw; Δλ] = [0; Δb], bound-active variables held.

    Active rows: equalities and inequalities within ``slack_tol`` of a bound (an interior
    point leaves every multiplier slightly positive, so multipliers would mark too many).
    Held variables: bound multipliers above ``bound_tol`` (the power slacks at zero have
    multipliers ~2e-4 and a flat Hessian; held, they leave the KKT matrix regular)."""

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
        self.w, self.p_targets = w, p[1:]
        self.rows_in_active = np.searchsorted(active, rows)
        self.nf = len(free)

    def __call__(self, targets: np.ndarray) -> np.ndarray:
        rhs = np.zeros(self.lu.shape[0])
        rhs[self.nf + self.rows_in_active] = targets - self.p_targets
        dw = np.zeros_like(self.w)
        dw[self.free] = self.lu.solve(rhs)[: self.nf]
        return self.w + dw


def refine_orbit(model: RobotModel, law: FeedforwardLaw, S: np.ndarray, X: np.ndarray, T: float,
                 substeps: int, iters: int = 15) -> tuple[np.ndarray, float, float]:
    """The same orbit on a grid ``substeps`` times finer: Newton on the multiple-shooting
    equations (segments = the NLP's intervals, each ``substeps`` RK4 steps, u*(θ) fixed),
    periodicity through the impact and the guard, unknowns the nodes and T. Returns the
    fine nodes, T and the residual ‖r‖∞. The fine grid is what makes the discrete map
    agree with the continuous closed loop (a 60-step RK4 stride is off by ~1e-3)."""
    n, N = model.n, X.shape[1] - 1
    seg = phase_map(model, "R", law, substeps)
    Z = cs.MX.sym("Z", 2 * n * (N + 1) + 1)
    Xz, Tz = cs.reshape(Z[:-1], 2 * n, N + 1), Z[-1]
    ends, trajs = seg.map(N)(Xz[:, :N], cs.repmat(Tz / N, 1, N))
    qN, vN = Xz[:n, N], Xz[n:, N]
    qd_plus = model["impact_RL"](qN, vN)[0]
    r = cs.vertcat(cs.vec(ends - Xz[:, 1:]), cs.DM(S) @ qN - Xz[:n, 0], cs.DM(S) @ qd_plus - Xz[n:, 0],
                   model["feet_R"](qN, vN)[1][2])
    F = cs.Function("refine", [Z], [r, cs.jacobian(r, Z), trajs])
    z = np.concatenate([X.ravel("F"), [T]])
    err = np.inf
    for _ in range(iters):
        rv, J, _ = F(z)
        rv = np.array(rv).ravel()
        err = float(np.abs(rv).max())
        if err < 1e-12:
            break
        z = z - spsolve(csc_matrix(J.sparse() if hasattr(J, "sparse") else J), rv)
    traj = np.array(F(z)[2])  # (2n, N·substeps)
    X0 = z[:-1].reshape((2 * n, N + 1), order="F")
    fine = np.hstack([X0[:, :1], traj])
    return fine, float(z[-1]), err


def to_orbit(model: RobotModel, sol: GaitSolution, hashes: dict[str, str] | None = None) -> Orbit:
    """The orbit artifact of a solved gait, with its figures of merit."""
    S = mirror_matrix(model.spec)
    act = model.index(model.actuators)
    orbit = Orbit(model.spec.name, sol.nodes, sol.T, sol.alpha, sol.c, sol.theta_range, S,
                  S[np.ix_(act, act)], hashes or {}, {})
    orbit.metrics = gait_metrics(model, orbit) | {
        "solver_status": sol.solver_status, "solver_iterations": sol.solver_iterations,
        "seconds": sol.seconds, "constraint_violation": sol.constraint_violation,
        "objective": sol.objective, "stages": sol.stages}
    return orbit


def gait_metrics(model: RobotModel, orbit: Orbit) -> dict:
    """Step length, period, speed, CMT, peak torque, normal force and friction ratio at
    the nodes of the right step."""
    ph = orbit.phase("R")
    n, X = model.n, ph.nodes
    u = np.array([np.array(ph.law(X[:n, k])).ravel() for k in range(ph.steps + 1)])
    qdd = [np.array(model["forward_dynamics_R"](X[:n, k], X[n:, k], u[k])).ravel()
           for k in range(ph.steps + 1)]
    F = np.array([np.array(model["grf_R"](X[:n, k], X[n:, k], qdd[k])).ravel()
                  for k in range(ph.steps + 1)])
    power = np.abs(u * X[n:][model.index(model.actuators)].T).sum(axis=1)
    length = float(np.array(model["feet_R"](X[:n, -1], X[n:, -1])[1])[1, 0])
    weight = model.total_mass * model.spec.gravity
    work = float(np.trapezoid(power, dx=ph.h))
    return {"step_length": length, "period": 2 * ph.T, "step_duration": ph.T,
            "speed": length / ph.T, "cmt": work / (weight * length),
            "peak_torque": float(np.abs(u).max()), "min_normal_force": float(F[:, 2].min()),
            "max_friction_ratio": float((np.hypot(F[:, 0], F[:, 1]) / F[:, 2]).max())}
