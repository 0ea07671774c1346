"""The nonlinear θ-based decentralized law both simulators apply (not the Poincaré stage's
first-order expansion): (17)-(18) or (16) with cubic-spline references."""

from __future__ import annotations

import casadi as cs
import numpy as np
from scipy.interpolate import BPoly

from bipedctl.control.correction import correction_span, offsets
from bipedctl.control.guard import ground_force_affine, guarded
from bipedctl.control.layout import ControllerLayout
from bipedctl.control.schedule import rate_gain
from bipedctl.control.stride import ramp, start_signals
from bipedctl.gait.flow import bezier
from bipedctl.gait.orbit import Orbit
from bipedctl.model.robot import RobotModel


def _reference_data(model: RobotModel, ph, velocities: bool, refine: int = 16, pad: int = 40):
    """Samples of the references on a grid ``refine`` times finer than the orbit's nodes.

    At every node the orbit gives not only P = (q, ψ) but, through the dynamics, dP/dθ =
    Ṗ/θ̇ and d²P/dθ² = (P̈θ̇ − Ṗθ̈)/θ̇³, so a quintic Hermite interpolant matches the
    orbit to second order at the nodes. A cubic spline through the nodes alone is poor at
    the phase ends, where the post-impact transient is fast (its dq_d/dθ was 4e-4 off at
    θ⁺ on the planar gait, 1% in the law's Jacobian). Beyond the orbit's θ range (perturbed
    steps) the references continue as second-order Taylor polynomials (a controller's
    ``reference_extension: linear`` then replaces them by tangents, :func:`_tangent_beyond`)."""
    n = model.n
    q, v, a = cs.MX.sym("q", n), cs.MX.sym("v", n), cs.MX.sym("a", n)
    psi = model.global_variables(q)
    Jp = cs.jacobian(psi, q)
    psi_d = Jp @ v
    psi_dd = Jp @ a + cs.jacobian(psi_d, q) @ v
    c = cs.DM(ph.law.c)
    u = ph.law(q)
    acc = model.pinned(ph.stance).forward_dynamics(q, v, u)
    f = cs.Function("signals", [q, v], [cs.vertcat(q, psi), cs.vertcat(v, cs.substitute(psi_d, a, acc)),
                                        cs.vertcat(acc, cs.substitute(psi_dd, a, acc)),
                                        cs.dot(c, v), cs.dot(c, acc)])
    rows = [[np.array(o, dtype=float).ravel() for o in f(x[:n], x[n:])] for x in ph.nodes.T]
    P, Pd, Pdd = (np.array([r[i] for r in rows]) for i in range(3))
    thd, thdd = (np.array([r[i][0] for r in rows])[:, None] for i in (3, 4))
    theta = ph.theta()
    splines = [BPoly.from_derivatives(theta, np.stack([P, Pd / thd, (Pdd * thd - Pd * thdd) / thd**3], axis=1))]
    if velocities:  # q̇_d(θ), ψ̇_d(θ): the velocities on the orbit (cubic Hermite, d/dθ = P̈/θ̇)
        splines.append(BPoly.from_derivatives(theta, np.stack([Pd, Pdd / thd], axis=1)))
    fine = np.concatenate([np.linspace(theta[k], theta[k + 1], refine, endpoint=False)
                           for k in range(len(theta) - 1)] + [theta[-1:]])
    # the pad reaches 40 node spacings (17% of the range) beyond each end: casadi's B-spline
    # does not extrapolate, and perturbed steps overshoot the orbit's θ range
    step = (theta[-1] - theta[0]) / (len(theta) - 1)
    grid = np.concatenate([theta[0] - step * np.arange(pad, 0, -1), fine, theta[-1] + step * np.arange(1, pad + 1)])
    return grid, np.hstack([_taylor_extended(sp, grid, theta[0], theta[-1]) for sp in splines])


def _taylor_extended(sp, grid: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """sp on [lo, hi]; outside, its second-order Taylor polynomial at the nearer end (C² at
    the junction; a quintic piece extrapolated far from its interval runs away)."""
    out = sp(np.clip(grid, lo, hi))
    for end, mask in ((lo, grid < lo), (hi, grid > hi)):
        d = (grid[mask] - end)[:, None]
        out[mask] = sp(end) + sp(end, 1) * d + 0.5 * sp(end, 2) * d**2
    return out


def _tangent_beyond(spline: cs.Function, th: cs.MX, lo: float, hi: float) -> cs.MX:
    """spline(θ) on [lo, hi]; beyond, its tangent line at the nearer end (a controller's
    ``reference_extension: linear``). The spline itself is left as the quadratic extension
    shaped it, so inside the range the two laws are the same function."""
    t = cs.MX.sym("t")
    ends = cs.Function("ends", [t], [spline(t), cs.jacobian(spline(t), t)])
    (s_lo, d_lo), (s_hi, d_hi) = ends(lo), ends(hi)
    return cs.if_else(th > hi, s_hi + d_hi * (th - hi), cs.if_else(th < lo, s_lo + d_lo * (th - lo), spline(th)))


def _clip(v, lo, hi):
    """np.clip for CasADi expressions (the blends of the correction and the stride feedback)."""
    return cs.fmin(cs.fmax(v, lo), hi)


class PhaseLaw:
    """u(x) of one stance phase as one CasADi function: q_d(θ), ψ_d(θ) (and, for state
    feedback, q̇_d(θ), ψ̇_d(θ)) are cubic B-splines (casadi ``interpolant``, differentiated
    in θ by AD) through samples of the orbit's Hermite interpolant (see _reference_data).

    ``signals`` is the law on independent symbols (q, q̇, θ, θ̇, ψ, ψ̇) before θ = c·q and
    ψ = ψ(q) are substituted: subsystem i's rows depend only on its own signals.
    ``torque_limit`` (per actuator, or one number) saturates u as the motors would; a
    controller's ``contact_guard`` (bipedctl.control.guard) acts before the saturation."""

    def __init__(self, model: RobotModel, orbit: Orbit, layout: ControllerLayout, stance: str, xi,
                 torque_limit: float | np.ndarray | None = None):
        ph = orbit.phase(stance)
        n, ng = model.n, len(model.global_variable_names)
        q, v = cs.MX.sym("q", n), cs.MX.sym("v", n)
        ext, data = _reference_data(model, ph, layout.family == "state_feedback")
        spline = cs.interpolant(f"desired_{stance}", "bspline", [ext], data.ravel(order="C"))
        th, th_d = cs.MX.sym("theta"), cs.MX.sym("theta_dot")
        psi, psi_v = cs.MX.sym("psi", ng), cs.MX.sym("psi_dot", ng)
        if layout.spec.reference_extension == "linear":
            theta = ph.theta()
            ref = _tangent_beyond(spline, th, float(theta[0]), float(theta[-1]))
        else:
            ref = spline(th)
        pos_ref, vel_ref = ref[: n + ng], ref[n + ng:]
        e = cs.vertcat(q, psi) - pos_ref
        if layout.family == "output_pd":
            ed = cs.vertcat(v, psi_v) - cs.jacobian(pos_ref, th) * th_d
        else:
            ed = cs.vertcat(v, psi_v) - vel_ref
        Kq, Kv = (cs.sparsify(cs.DM(K)) for K in layout.gains(xi, stance))  # keeps the block structure
        lo, hi = ph.law.theta_range
        sigma = (th - lo) / (hi - lo)  # the phase's progress, for u*(θ) and the rate-gain schedule
        u_ff = bezier(cs.DM(ph.law.alpha), sigma)
        # the post-impact correction's offsets of e and ė (bipedctl.control.correction)
        e_c, ed_c = cs.MX.sym("e_c", n + ng), cs.MX.sym("ed_c", n + ng)
        g = rate_gain(sigma, layout.spec.rate_gain_schedule, clip=_clip)
        u = u_ff - Kq @ (e - e_c) - g * (Kv @ (ed - ed_c))
        guard = layout.spec.contact_guard
        if guard is not None:  # the whole state's ground reaction (bipedctl.control.guard)
            F0, G = ground_force_affine(model.pinned(stance), model.input_matrix, q, v)
            weight = model.weight
            u = guarded(u, F0, G, guard.normal_force * weight, guard.friction)
        if torque_limit is not None:
            lim = cs.DM(np.broadcast_to(np.asarray(torque_limit, dtype=float), (len(model.actuators),)))
            u = cs.fmin(cs.fmax(u, -lim), lim)
        names = ["q", "v", "theta", "theta_dot", "psi", "psi_dot"]
        errors = cs.Function("errors", [q, v, th, th_d, psi, psi_v], [e, ed])
        law_c = cs.Function("law_corrected", [q, v, th, th_d, psi, psi_v, e_c, ed_c], [u])
        zero = cs.DM.zeros(n + ng)
        self.signals = cs.Function(f"law_signals_{stance}", [q, v, th, th_d, psi, psi_v],
                                   [law_c(q, v, th, th_d, psi, psi_v, zero, zero)], names, ["u"])
        c = cs.DM(ph.law.c)
        x, x0 = cs.vertcat(q, v), cs.MX.sym("x0", 2 * n)

        psi_q = model.global_variables(q)
        glob = cs.Function("globals", [q, v], [psi_q, cs.jtimes(psi_q, q, v) if ng else psi_q])

        def measured(xs):  # (q, q̇, θ, θ̇, ψ, ψ̇) of a state
            qs, vs = xs[:n], xs[n:]
            return (qs, vs, cs.dot(c, qs), cs.dot(c, vs), *glob(qs, vs))
        sig = measured(x)
        frac = layout.spec.impact_correction
        if frac is None:
            ec, edc = zero, zero
        else:
            sig0 = measured(x0)
            ec, edc = offsets(*errors(*sig0), sig[2] - sig0[2], sig[3], sig0[3],
                              correction_span(frac, ph.law.theta_range),
                              clip=_clip)
        M = layout.stride.get(stance)
        if M is not None and np.any(M):  # the stride feedback's offsets (bipedctl.control.stride)
            sig0 = measured(x0)
            z, start = start_signals(model), ph.nodes[:, 0]
            dz = z(x0[:n], x0[n:]) - z(cs.DM(start[:n]), cs.DM(start[n:]))
            span = ph.law.theta_range[1] - ph.law.theta_range[0]
            s, ds = ramp((sig[2] - sig0[2]) / span, clip=_clip)
            shift = cs.DM(M) @ dz
            ec, edc = ec + s * shift, edc + ds * sig[3] / span * shift
        # u(x, x₀): x₀ the state the phase started in (any state of the orbit's phase start
        # when the correction is off or the phase began before the walk did)
        self.fn = cs.Function(f"law_{stance}", [x, x0], [law_c(*sig, ec, edc)], ["x", "x0"], ["u"])
        self.start = ph.nodes[:, 0].copy()


def posture_law(model: RobotModel, q_ref: np.ndarray, kp: float, kd: float) -> cs.Function:
    """u = −kp (q_a − q_ref,a) − kd q̇_a on the actuated joints: holds a posture and injects
    no energy (a passive law: a spring to q_ref and a damper)."""
    n = model.n
    x = cs.MX.sym("x", 2 * n)
    Bt = cs.DM(model.input_matrix.T)
    return with_start(cs.Function("posture", [x], [-kp * (Bt @ (x[:n] - cs.DM(q_ref))) - kd * (Bt @ x[n:])]))


def stance_laws(model: RobotModel, orbit: Orbit, layout: ControllerLayout, xi, torque_limit=None,
                laws: dict[str, cs.Function] | None = None,
                law_model: RobotModel | None = None) -> tuple[dict[str, cs.Function], dict[str, np.ndarray]]:
    """The soft-contact simulators' laws u(x, x₀) per stance (``laws`` replacing the designed
    ones, e.g. for a drop test) and the start state x₀ each phase has before a first switch
    (the orbit's own: no correction). ``law_model`` is the robot the law is built on where it
    is not the simulated one (model mismatch: the contact guard's model is the design's)."""
    fns = ({s: with_start(f) for s, f in laws.items()} if laws else
           {s: PhaseLaw(law_model or model, orbit, layout, s, xi, torque_limit).fn for s in ("R", "L")})
    return fns, {s: orbit.phase(s).nodes[:, 0].copy() for s in ("R", "L")}


def switch_starts(model: RobotModel) -> dict[str, cs.Function]:
    """Per ending stance s, x ↦ x₀: the start state of the phase a soft stance switch begins,
    the rigid impact (45) of the touchdown state x⁻ (sim.switching.TouchdownWatch), q̇⁺ =
    Δ_s(q, q̇): an M-orthogonal projection that stops the new foot, the old foot taken at rest.
    The post-impact correction blends out, and stride feedback latches, the errors the phase
    *starts* with; the soft simulators switch about 1 ms into the touchdown, with half the
    weight on the new foot, so the switch state itself would extrapolate a rate error the
    contact is about to remove."""
    n = model.n
    x = cs.MX.sym("x", 2 * n)
    return {s: cs.Function(f"switch_start_{s}", [x], [cs.vertcat(x[:n], model.pinned(s).impact(x[:n], x[n:])[0])])
            for s in ("R", "L")}


def phase_start(impact: cs.Function, pre: np.ndarray, d: np.ndarray | None = None) -> np.ndarray:
    """x₀ of a soft stance switch: the rigid impact of x⁻ (a :func:`switch_starts` function),
    with the switch's impact-velocity disturbance d[k] on its rates as the rigid simulator
    adds it to the post-impact state."""
    x0 = np.array(impact(pre)[0], dtype=float).ravel()
    if d is not None:
        x0[x0.size // 2:] += d
    return x0


def with_start(f: cs.Function) -> cs.Function:
    """A law u(x) as the simulators call every law, u(x, x₀) (x₀ the phase's start state,
    which only the post-impact correction reads); a law u(x, x₀) unchanged."""
    if f.n_in() == 2:
        return f
    x = cs.MX.sym("x", f.size1_in(0))
    return cs.Function(f.name(), [x, cs.MX.sym("x0", f.size1_in(0))], [f(x)], ["x", "x0"], ["u"])
