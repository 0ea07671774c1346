"""The nonlinear θ-based decentralized law both simulators apply (not the Poincaré stage's
first-order expansion): (17)-(18) or (16) with cubic-spline references."""

from __future__ import annotations

import casadi as cs
import numpy as np
from scipy.interpolate import CubicSpline

from bipedctl.control.layout import ControllerLayout
from bipedctl.gait.flow import bezier
from bipedctl.gait.orbit import Orbit
from bipedctl.model.robot import RobotModel


class PhaseLaw:
    """u(x) of one stance phase as one CasADi function: q_d(θ), ψ_d(θ) (and, for state
    feedback, q̇_d(θ), ψ̇_d(θ)) are cubic B-splines through the orbit's nodes (casadi
    ``interpolant``), differentiated in θ by AD.

    ``signals`` is the law on independent symbols (q, q̇, θ, θ̇, ψ, ψ̇) before θ = c·q and
    ψ = ψ(q) are substituted: subsystem i's rows depend only on its own signals."""

    def __init__(self, model: RobotModel, orbit: Orbit, layout: ControllerLayout, stance: str, xi):
        ph = orbit.phase(stance)
        n, ng = model.n, len(model.global_variable_names)
        theta = ph.theta()
        q, v = cs.MX.sym("q", n), cs.MX.sym("v", n)
        psi_q = model["global_variables"](q)
        psi_v_q = cs.jtimes(psi_q, q, v) if ng else psi_q
        measured = cs.Function("psi", [q, v], [psi_q, psi_v_q])
        psi_nodes = np.array([np.concatenate([np.array(a).ravel() for a in measured(xk[:n], xk[n:])])
                              for xk in ph.nodes.T])
        # columns: q_d, ψ_d (and q̇_d, ψ̇_d for state feedback) at the nodes
        desired = np.hstack([ph.nodes[:n].T, psi_nodes[:, :ng]])
        if layout.family == "state_feedback":
            desired = np.hstack([desired, ph.nodes[n:].T, psi_nodes[:, ng:]])
        # casadi's B-spline does not extrapolate smoothly, and perturbed steps leave the
        # orbit's θ range: extend the data by the cubic spline's own extrapolation
        span, pad = theta[-1] - theta[0], 40
        ext = np.concatenate([theta[0] - span * np.arange(pad, 0, -1) / ph.steps, theta,
                              theta[-1] + span * np.arange(1, pad + 1) / ph.steps])
        data = CubicSpline(theta, desired)(ext)
        spline = cs.interpolant(f"desired_{stance}", "bspline", [ext], data.ravel(order="C"))
        th, th_d = cs.MX.sym("theta"), cs.MX.sym("theta_dot")
        psi, psi_v = cs.MX.sym("psi", ng), cs.MX.sym("psi_dot", ng)
        ref = spline(th)
        pos_ref, vel_ref = ref[: n + ng], ref[n + ng:]
        e = cs.vertcat(q, psi) - pos_ref
        if layout.family == "output_pd":
            ed = cs.vertcat(v, psi_v) - cs.jacobian(pos_ref, th) * th_d
        else:
            ed = cs.vertcat(v, psi_v) - vel_ref
        Kq, Kv = (cs.sparsify(cs.DM(K)) for K in layout.gains(xi, stance))  # keeps the block structure
        u_ff = bezier(cs.DM(ph.law.alpha), (th - ph.law.theta_range[0])
                      / (ph.law.theta_range[1] - ph.law.theta_range[0]))
        u = u_ff - Kq @ e - Kv @ ed
        self.signals = cs.Function(f"law_signals_{stance}", [q, v, th, th_d, psi, psi_v], [u],
                                   ["q", "v", "theta", "theta_dot", "psi", "psi_dot"], ["u"])
        c = cs.DM(ph.law.c)
        u_x = self.signals(q, v, cs.dot(c, q), cs.dot(c, v), psi_q, psi_v_q)
        self.fn = cs.Function(f"law_{stance}", [cs.vertcat(q, v)], [u_x])


def posture_law(model: RobotModel, q_ref: np.ndarray, kp: float, kd: float) -> cs.Function:
    """u = −kp (q_a − q_ref,a) − kd q̇_a on the actuated joints: holds a posture and injects
    no energy (a passive law: a spring to q_ref and a damper)."""
    n = model.n
    x = cs.MX.sym("x", 2 * n)
    Bt = cs.DM(model.input_matrix.T)
    return cs.Function("posture", [x], [-kp * (Bt @ (x[:n] - cs.DM(q_ref))) - kd * (Bt @ x[n:])])
