"""The solved gait onto the production grid: Newton on the fine multiple-shooting
equations (``substeps`` RK4 steps per NLP interval), so that the orbit is a fixed point of
the discrete map the Poincaré stage differentiates, to ~1e-13; and the timing correction
that moves the NLP's targets until the refined orbit's step length and duration are the
spec's (first-order optimum sensitivity, or warm re-solves for a free gait)."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import casadi as cs
import numpy as np
from scipy.sparse import csc_matrix
from scipy.sparse.linalg import spsolve

from bipedctl.config.gait import GaitSpec
from bipedctl.gait.flow import phase_map
from bipedctl.gait.orbit import StepSolution
from bipedctl.gait.transcription import GaitNLP
from bipedctl.model.legs import leg
from bipedctl.model.mirror import mirror_matrix
from bipedctl.model.robot import RobotModel


def heading_closure(model: RobotModel) -> tuple[int, int] | None:
    """(heading coordinate, actuator) for :func:`refine_orbit`'s heading unknown: the first
    base rotation if it is about the vertical, and the left step's swing hip (pitch)."""
    heading, hip = model.heading_coordinate(), leg(model.spec, "right").hip_pitch
    if heading is None or hip is None or hip.name not in model.actuators:
        return None
    return heading, model.actuators.index(hip.name)


def step_length(model: RobotModel, step: StepSolution) -> float:
    """Forward distance from the stance foot to the landing swing foot at the end of the step."""
    n, x = model.n, step.nodes[:, -1]
    return float(model.pinned(step.stance).swing_foot(x[:n], x[n:])[0][1])


def secant_step(offset: np.ndarray, targets: np.ndarray, got: np.ndarray, last) -> np.ndarray:
    """Target change for the next damped re-solve: a re-solve moves ``got`` by a fraction g
    of the target change (g from the last pair, per target); dividing by g turns the linear
    ×(1−g) convergence into a secant step. Without a usable g, the plain offset."""
    if last is None:
        return offset.copy()
    dt, dg = targets - last[0], got - last[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        gain = np.where(np.abs(dt) > 0, dg / dt, 1.0)
    return np.where((gain > 0.2) & (gain < 2.0), offset / gain, offset)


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
                 slack_tol: float = 1e-6, bound_tol: float = 1e-5, units: np.ndarray | None = None) -> None:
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
        self.units = np.ones(len(rows)) if units is None else units  # the rows' units (the NLP's scaling)

    def __call__(self, targets: np.ndarray) -> np.ndarray:
        rhs = np.zeros(self.lu.shape[0])
        rhs[self.nf + self.rows_in_active] = (targets - self.p_targets) / self.units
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
        qd_plus = model.pinned(s).impact(qN, vN)[0]
        nxt = parts[(i + 1) % len(parts)][1]
        res += [M @ qN - nxt[:n, 0], M @ qd_plus - nxt[n:, 0]]
        res.append(model.pinned(s).swing_foot(qN, vN)[0][2])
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


def correct_timing(model: RobotModel, spec: GaitSpec, nlp: GaitNLP, sol: dict, ok: bool, p_final: float,
                   goal: np.ndarray, log: Callable[[str], None] | None = None):
    """Refine the NLP optimum ``sol`` onto the production grid and correct the targets until
    the refined steps meet ``goal`` (within ``timing_tol``). Returns (the fine steps, the
    last NLP solution, the free gait's heading torque, the fixed-point residual)."""
    S = mirror_matrix(model.spec)
    heading = None if spec.symmetric else heading_closure(model)
    T0 = spec.step_duration or spec.length / spec.speed
    tol = np.array([spec.timing_tol * spec.length, spec.timing_tol * T0] * len(nlp.steps))
    targets_now, predictor, fine, last, heading_torque = goal.copy(), None, None, None, 0.0
    resolve = False  # symmetric gait whose predictor failed: warm re-solves, as a free gait
    # corrections: the predictor's chord converges in 1–2, the free gait's proximal re-solves
    # (with a secant step) in a few
    corrections = 0 if spec.substeps == 1 else 4 if spec.symmetric else 8
    for correction in range(corrections + 1):
        wk = np.array(sol["x"]).ravel() if predictor is None else predictor(targets_now)
        result = nlp.steps_at(wk, model, spec)
        resid = 0.0
        if spec.substeps == 1 or not ok:
            break
        t0 = time.perf_counter()
        if fine is not None:  # the last refined orbit is the closer start for Newton
            result = [dataclasses.replace(r, nodes=f.nodes[:, :: spec.substeps], T=f.T)
                      for r, f in zip(result, fine, strict=True)]
        fine, heading_torque, resid = refine_orbit(model, result, spec.substeps, S if spec.symmetric else None,
                                                   heading)
        got = np.array([x for f in fine for x in (step_length(model, f), f.T)])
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
        step = offset.copy() if spec.symmetric else secant_step(offset, targets_now, got, last)
        last = (targets_now.copy(), got.copy())
        targets_now = targets_now + step
        if spec.symmetric and predictor is None and not resolve:
            try:
                predictor = OptimumPredictor(nlp.solver, sol, nlp.params(p_final, targets_now - step),
                                             *nlp.bounds[2:], nlp.target_rows, units=nlp.target_units)
            except RuntimeError as err:  # a singular KKT matrix (seen with objective: effort)
                resolve = True
                if log:
                    log(f"first-order optimum predictor unavailable ({err}): re-solving warm instead")
        if not spec.symmetric or resolve:
            sol, ok = nlp.solve(p_final, f"{spec.objective}, corrected targets", np.array(sol["x"]).ravel(),
                                targets_now, spec.proximal_weight)
    return result, sol, heading_torque, resid
