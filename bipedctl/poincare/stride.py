"""Return map of the closed loop on the production RK4 grid.

The controller of the production map is the first-order expansion of the θ-based law
((17)-(18) or (16)) about the reference carried on the same RK4 grid: at stage point z of
the orbit, u = u*(θ(q)) − (K_q E(z) + K_v Ė(z)) (x − z), where E, Ė are the Jacobians of
the raw errors (q − q_d(θ), ψ − ψ_d(θ)) and their rates at z, and K_q(ξ), K_v(ξ) are the
layout's block-structured gains (kp Y, kd Y with Y = blockdiag[H_i, Ĥ_i] for output_pd).
It vanishes at every stage point of the orbit, so O is invariant for every ξ exactly
(Assumption 4), and its linearization is that of the θ-based law. The simulators use
the nonlinear θ-based law instead and stay an independent check.

Sensitivities: along the orbit nothing depends on ξ, so each stage Jacobian is
J(ξ) = F0 + G U(ξ), affine in ξ with rank-one ∂J/∂ξ_k = −G[:, a] (wq E[b] + wv Ė[b]);
differentiating the RK4 tangent recursion gives ∂Φ/∂ξ_k exactly for the discrete map, summed
as Σ_k Λ_k ∂T_k/∂ξ Φ_k over the steps (StancePhase._sandwich_sensitivities). The
guard adds the projection P = I − v h_xᵀ/(h_x v) (v = ∂x_end/∂τ of the last, variable
step), which does not depend on ξ on the orbit, so ∂(PΦ)/∂ξ = P ∂Φ/∂ξ.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass

import casadi as cs
import numpy as np
from scipy.linalg import matrix_balance, null_space
from scipy.optimize import brentq

from bipedctl.bmi.linear import Linearization
from bipedctl.codegen import cache_dir
from bipedctl.control.correction import correction_span, offsets
from bipedctl.control.layout import ControllerLayout
from bipedctl.control.schedule import rate_gain
from bipedctl.control.stride import ramp, start_signal_jacobian
from bipedctl.gait.flow import rk4
from bipedctl.gait.orbit import Orbit, PhaseOrbit
from bipedctl.model.robot import RobotModel


class FlowDiverged(ValueError):
    """The production map's integration left the orbit's neighbourhood (non-finite state, or
    the guard never reached): the message says which phase and why."""


def rk4_amplification(z: np.ndarray) -> np.ndarray:
    """|R(z)| of RK4, R(z) = 1 + z + z²/2 + z³/6 + z⁴/24: a mode with eigenvalue λ of the
    stage Jacobian grows by |R(hλ)| per step of the discrete map, which is a faithful copy
    of the continuous closed loop only where |R(hλ)| ≤ 1 for its stable modes."""
    return np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


def _np(x) -> np.ndarray:
    return np.array(x, dtype=float)


def _stage_functions(model: RobotModel, phase: PhaseOrbit, rate: str) -> tuple[cs.Function, cs.Function]:
    """ff(x) → (f, F0, G, E, Ė) at a stage point, and fcl(x, z, U) → ẋ of the production law.
    Ė is the Jacobian of the rate error: de/dt (``rate="output"``) or, for state feedback,
    (q̇ − q̇_d(θ), ψ̇ − ψ̇_d(θ)) (``rate="state"``)."""
    n, s, law = model.n, phase.stance, phase.law
    c = cs.DM(law.c)
    q, v = cs.MX.sym("q", n), cs.MX.sym("v", n)
    x = cs.vertcat(q, v)
    u = cs.MX.sym("u", len(model.actuators))
    fd = model.pinned(s).forward_dynamics
    f_u = cs.Function("f_u", [x, u], [cs.vertcat(v, fd(q, v, u))])
    f = f_u(x, law(q))
    F0 = cs.jacobian(f, x)
    G = cs.jacobian(f_u(x, u), u)
    G = cs.substitute(G, u, law(q))
    a = f[n:]
    th_d, th_dd = cs.dot(c, v), cs.dot(c, a)
    psi = model.global_variables(q)
    Jp = cs.jacobian(psi, q)
    Jpv_q = cs.jacobian(Jp @ v, q)
    psi_d, psi_dd = Jp @ v, Jp @ a + Jpv_q @ v
    rows_q = (cs.MX.eye(n) - (v / th_d) @ c.T, (a * th_d - v * th_dd) / th_d**2 @ c.T)
    rows_p = (Jp - (psi_d / th_d) @ c.T, Jpv_q - (psi_dd * th_d - psi_d * th_dd) / th_d**2 @ c.T)
    zero_q, zero_p = cs.MX.zeros(n, n), cs.MX.zeros(psi.shape[0], n)
    E = cs.vertcat(cs.horzcat(rows_q[0], zero_q), cs.horzcat(rows_p[0], zero_p))
    # ∂/∂q of ė = q̇ − q_d'(θ)θ̇ is −q_d''(θ) θ̇ cᵀ = −(q̈θ̇ − q̇θ̈)/θ̇² cᵀ (likewise for ψ)
    if rate == "output":
        Ed = cs.vertcat(cs.horzcat(-rows_q[1], rows_q[0]), cs.horzcat(rows_p[1], rows_p[0]))
    else:  # ∂/∂q of q̇ − q̇_d(θ) is −q̇_d'(θ) cᵀ = −(q̈/θ̇) cᵀ on the orbit (likewise for ψ̇)
        Ed = cs.vertcat(cs.horzcat(-(a / th_d) @ c.T, cs.MX.eye(n)),
                        cs.horzcat(Jpv_q - (psi_dd / th_d) @ c.T, Jp))
    ff = cs.Function("stage_data", [x], [f, F0, G, E, Ed])
    z = cs.MX.sym("z", 2 * n)
    U = cs.MX.sym("U", len(model.actuators), 2 * n)
    xs = cs.MX.sym("x", 2 * n)
    w = cs.MX.sym("w", len(model.actuators))  # the post-impact correction's torque Uc (x₀ − z₀)
    fcl = cs.Function("f_cl", [xs, z, U, w], [f_u(xs, law(xs[:n]) + U @ (xs - z) + w)])
    return ff, fcl


STAGE_DATA = ("z", "F0", "G", "E", "Ed")
STAGE_VERSION = 1  # bump when _stage_functions or the RK4 stages change


def _stage_key(model: RobotModel, phase: PhaseOrbit, rate: str) -> str:
    """The stage data's cache key: everything it is a function of (robot, phase nodes, law, rate)."""
    h = hashlib.sha256(f"{STAGE_VERSION}|{rate}|{phase.stance}|{phase.h!r}|".encode())
    h.update(model.spec.model_dump_json().encode())
    for a in (phase.nodes, phase.law.alpha, phase.law.c, phase.law.theta_range):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()[:20]


def _save_atomic(path, arrays: dict[str, np.ndarray]) -> None:
    """np.savez to ``path`` through a temporary file: a concurrent run sees all or nothing. A
    cache that cannot be written (read-only home, full disk) only costs the next run the build."""
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".npz", delete=False) as tmp:
            np.savez(tmp, **arrays)
        os.replace(tmp.name, path)
    except OSError:
        if tmp is not None and os.path.exists(tmp.name):
            os.unlink(tmp.name)  # no half-written file left beside the cache


def _input_stages(J: np.ndarray, Gc: np.ndarray, h: float) -> tuple[np.ndarray, ...]:
    """The stage derivatives' parts L_i driven by a constant input δx₀ entering each stage as
    Gc_i δx₀ (the post-impact correction): K_i = K_i^hom Φ + L_i, so one step maps
    Φ ↦ T Φ + h/6 (L1 + 2 L2 + 2 L3 + L4)."""
    L1 = Gc[0]
    L2 = J[1] @ (h / 2 * L1) + Gc[1]
    L3 = J[2] @ (h / 2 * L2) + Gc[2]
    L4 = J[3] @ (h * L3) + Gc[3]
    return L1, L2, L3, L4


def _tangent_stages(J: np.ndarray, h: float, I: np.ndarray) -> tuple[np.ndarray, ...]:
    """RK4's stage derivatives K_i = ∂k_i/∂x of one step, from the stage Jacobians J (4, nx, nx)."""
    K1 = J[0]
    K2 = J[1] @ (I + h / 2 * K1)
    K3 = J[2] @ (I + h / 2 * K2)
    K4 = J[3] @ (I + h * K3)
    return K1, K2, K3, K4


class StancePhase:
    """Stage data of one stance phase of the orbit (independent of ξ; built once)."""

    def __init__(self, model: RobotModel, phase: PhaseOrbit, layout: ControllerLayout) -> None:
        self.model, self.phase, self.layout = model, phase, layout
        self.stance, n, N, h = phase.stance, model.n, phase.steps, phase.h
        rate = "output" if layout.family == "output_pd" else "state"
        self._ff, self._fcl = _stage_functions(model, phase, rate)
        self.ff = lambda x: _np(self._ff(x)[0]).ravel()
        cached = cache_dir() / "stages" / f"{_stage_key(model, phase, rate)}.npz"
        if cached.is_file():
            with np.load(cached) as f:
                self.z, self.F0, self.G, self.E, self.Ed = (f[k] for k in STAGE_DATA)
        else:
            self._build_stages(N, h)
            _save_atomic(cached, {k: getattr(self, k) for k in STAGE_DATA})
        self.Ec, self.Edc = self._with_stride(*self._correction_rows(layout.spec.impact_correction))
        # the rate-gain schedule g(θ) scales K_v, i.e. every rate row the law multiplies by K_v
        # (the raw rates' and the offsets'; on the orbit ė = 0, so ∂g/∂x drops out)
        self.rate_gain = self._rate_gain()
        if layout.spec.rate_gain_schedule is not None:
            self.Ed = self.Ed * self.rate_gain[..., None, None]
            self.Edc = self.Edc * self.rate_gain[: len(self.Edc), :, None, None]
        xs = cs.MX.sym("x", 2 * n)
        height = model.pinned(self.stance).swing_foot(xs[:n], xs[n:])[0][2]
        self.guard = cs.Function("guard", [xs], [height, cs.gradient(height, xs)])
        self.end = phase.nodes[:, -1]
        self.v_end = self._end_velocity()
        self.h_x = _np(self.guard(self.end)[1]).ravel()
        self.projection = np.eye(2 * n) - np.outer(self.v_end, self.h_x) / (self.h_x @ self.v_end)
        # ∂x⁻/∂δ: the phase's end state when the ground at touchdown is δ higher than the
        # stance foot (the guard h(x) = δ is met earlier, by δ/ḣ, along the end velocity)
        self.touchdown_shift = self.v_end / (self.h_x @ self.v_end)

    def _build_stages(self, N: int, h: float) -> None:
        """RK4 from every node of the orbit, keeping each stage's point z and linearization."""
        z = np.zeros((N, 4, self.phase.nodes.shape[0]))
        data = {k: [] for k in STAGE_DATA[1:]}

        def stage(x, _):  # the feedforward slope, keeping the stage's linearization data
            out = self._ff(x)
            for key, val in zip(STAGE_DATA[1:], out[1:], strict=True):
                data[key].append(_np(val))
            return _np(out[0]).ravel()
        for k in range(N):
            z[k] = np.array(rk4(stage, self.phase.nodes[:, k], h)[1])
        self.z = z
        self.F0, self.G, self.E, self.Ed = (np.array(data[k]).reshape((N, 4) + data[k][0].shape)
                                            for k in STAGE_DATA[1:])

    def _correction_rows(self, fraction: float | None) -> tuple[np.ndarray, np.ndarray]:
        """∂e_c/∂x₀ and ∂ė_c/∂x₀ at the stages of the steps the post-impact correction acts
        in ((W, 4, n + n_ψ, 2n), W steps; W = 0 without it). On the orbit e₀ = ė₀ = 0, so
        (bipedctl.control.correction) δe_c = b(σ)(E₀ + (θ − θ₀)Ė₀/θ̇₀) δx₀ and
        δė_c = θ̇ [b(σ) Ė₀/θ̇₀ + b'(σ)/span (E₀ + (θ − θ₀)Ė₀/θ̇₀)] δx₀, E₀, Ė₀ the error
        Jacobians at the phase's start."""
        ne, nx = self.E.shape[2], self.E.shape[3]
        if fraction is None:
            return np.zeros((0, 4, ne, nx)), np.zeros((0, 4, ne, nx))
        n, c = self.model.n, np.asarray(self.phase.law.c, dtype=float)
        span = correction_span(fraction, self.phase.law.theta_range)
        x0 = self.phase.nodes[:, 0]
        th0, thd0 = c @ x0[:n], c @ x0[n:]
        dth, thd = self.z[..., :n] @ c - th0, self.z[..., n:] @ c  # (N, 4)
        done = dth[:, 0] / span >= 1  # from this step's start on, b = b' = 0
        steps = int(np.argmax(done)) if done.any() else len(dth) - 1
        # the offsets are linear in (e₀, ė₀): with their Jacobians E₀, Ė₀ in place of the errors
        # they are the rows themselves
        grid = (dth[:steps, :, None, None], thd[:steps, :, None, None])
        return offsets(self.E[0, 0], self.Ed[0, 0], grid[0], grid[1], thd0, span)

    def _rate_gain(self) -> np.ndarray:
        """g(σ) of the rate-gain schedule at every stage point (N, 4); ones without one."""
        c = np.asarray(self.phase.law.c, dtype=float)
        lo, hi = self.phase.law.theta_range
        sigma = (self.z[..., : self.model.n] @ c - lo) / (hi - lo)
        return np.broadcast_to(rate_gain(sigma, self.layout.spec.rate_gain_schedule), sigma.shape).copy()

    def _stride_ramp(self) -> tuple[np.ndarray, np.ndarray]:
        """(s, ṡ) of the stride feedback's ramp at every stage point (N, 4): s(σ) and
        s'(σ) θ̇ / span, σ = (θ − θ₀)/span (bipedctl.control.stride)."""
        n, c = self.model.n, np.asarray(self.phase.law.c, dtype=float)
        lo, hi = self.phase.law.theta_range
        th0 = c @ self.phase.nodes[:n, 0]
        s, ds = ramp((self.z[..., :n] @ c - th0) / (hi - lo))
        return s, ds * (self.z[..., n:] @ c) / (hi - lo)

    def stride_signals(self) -> np.ndarray:
        """S₀ = ∂z/∂x₀ at the orbit's phase start: the start signals' first-order change."""
        return start_signal_jacobian(self.model, self.phase.nodes[:, 0])

    def _with_stride(self, Ec: np.ndarray, Edc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The correction rows plus the stride feedback's: δe_c = s M S₀ δx₀, δė_c = ṡ M S₀ δx₀
        at every stage (to first order the ramp's own dependence on θ₀ and θ drops out, since
        δz is already first order). Without stride feedback the rows are unchanged."""
        M = self.layout.stride.get(self.stance)
        if M is None or not np.any(M):
            return Ec, Edc
        s, sd = self._stride_ramp()
        MS = M @ self.stride_signals()  # (ne, nx)
        rows = (s[..., None, None] * MS, sd[..., None, None] * MS)
        pad = self.phase.steps - len(Ec)
        Ec, Edc = (np.concatenate([a, np.zeros((pad,) + a.shape[1:])]) for a in (Ec, Edc))
        return Ec + rows[0], Edc + rows[1]

    def stride_basis(self, xi: np.ndarray) -> np.ndarray:
        """V (2n × (n + nψ)) with D(M) = D(M₀) + V (M − M₀) S₀ (D = PΦ(T) of :meth:`jacobian`):
        the phase map is affine in the stride matrix M, since M only scales an input that
        enters each stage as G (K_q s + K_v ṡ) M S₀ δx₀, with K_q, K_v = K(ξ)."""
        nx, h = 2 * self.model.n, self.phase.h
        J = self.F0 + self.G @ self.feedback(xi)
        Kq, Kv = self.layout.gains(xi, self.stance)
        s, sd = self._stride_ramp()
        sd = sd * self.rate_gain  # K_v's share along the phase (the rate-gain schedule)
        g = self.G @ (Kq * s[..., None, None] + Kv * sd[..., None, None])  # (N, 4, nx, ne)
        I, V = np.eye(nx), np.zeros((nx, Kq.shape[1]))
        for k in range(self.phase.steps):
            K1, K2, K3, K4 = _tangent_stages(J[k], h, I)
            V = (I + h / 6 * (K1 + 2 * K2 + 2 * K3 + K4)) @ V + h / 6 * sum(
                w * L for w, L in zip((1, 2, 2, 1), _input_stages(J[k], g[k], h), strict=True))
        return self.projection @ V

    # -- closed-loop feedback matrices -------------------------------------------------
    def correction(self, xi: np.ndarray) -> np.ndarray:
        """Uc(ξ) = K_q ∂e_c/∂x₀ + K_v ∂ė_c/∂x₀ at the correction's stages: (W, 4, m, 2n)."""
        Kq, Kv = self.layout.gains(xi, self.stance)
        return Kq @ self.Ec + Kv @ self.Edc

    def correction_inputs(self, xi: np.ndarray) -> np.ndarray:
        """G Uc(ξ): ∂ẋ/∂x₀ at the correction's stages, (W, 4, 2n, 2n)."""
        return self.G[: len(self.Ec)] @ self.correction(xi)

    def feedback(self, xi: np.ndarray, every: int = 1) -> np.ndarray:
        """U(ξ) at the stages of every ``every``-th node: (N / every, 4, m, 2n)."""
        Kq, Kv = self.layout.gains(xi, self.stance)
        E, Ed = self.E[::every], self.Ed[::every]
        return -(Kq @ E + Kv @ Ed)

    def grid_check(self, xi: np.ndarray, every: int = 1) -> tuple[float, float]:
        """(max |R(hλ)| over the stable modes of every ``every``-th node's stage Jacobians
        F0 + G U(ξ), max |hλ|): beyond 1 the RK4 grid cannot follow the closed loop's
        fastest mode (high gains on a small inertia), and the map's A is that of the
        integrator, not of the robot."""
        U = self.feedback(xi, every)
        J = self.F0[::every] + self.G[::every] @ U
        lam = np.linalg.eigvals(J.reshape(-1, *J.shape[2:])).ravel() * self.phase.h
        stable = lam[lam.real < 0]
        if not stable.size:
            return 0.0, 0.0
        return float(rk4_amplification(stable).max()), float(np.abs(stable).max())

    def _end_velocity(self) -> np.ndarray:
        """v = ∂x_end/∂τ of the last RK4 step at τ = h, feedforward (exact for the map)."""
        h, F = self.phase.h, self.F0[-1]
        _, _, (k1, k2, k3, k4) = rk4(lambda xs, _: self.ff(xs), self.phase.nodes[:, -2], h)
        dk2 = F[1] @ (k1 / 2)
        dk3 = F[2] @ (k2 / 2 + h / 2 * dk2)
        dk4 = F[3] @ (k3 + h * dk3)
        return (k1 + 2 * k2 + 2 * k3 + k4) / 6 + h / 6 * (2 * dk2 + 2 * dk3 + dk4)

    # -- linearization ---------------------------------------------------------------
    def jacobian(self, xi: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """D = PΦ(T) and ∂D/∂ξ_k for the layout entries ``params`` (all of this phase)."""
        U = self.feedback(xi)
        J = self.F0 + self.G @ U
        entries = [self.layout.entry(int(k)) for k in params]
        acts = np.array([e.row for e in entries], dtype=int)
        cols = np.array([e.col for e in entries], dtype=int)
        wq = np.array([e.wq for e in entries])
        wv = np.array([e.wv for e in entries])
        Gc = self.correction_inputs(xi)
        if len(Gc):
            Phi, Psi = self._forward_sensitivities(J, Gc, acts, cols, wq, wv)
        else:
            Phi, Psi = self._sandwich_sensitivities(J, acts, cols, wq, wv)
        return self.projection @ Phi, self.projection @ Psi

    def _sandwich_sensitivities(self, J: np.ndarray, acts, cols, wq, wv) -> tuple[np.ndarray, np.ndarray]:
        """Φ(T) and ∂Φ(T)/∂ξ_k as the exact sum over the RK4 steps k and stages r,
        ∂Φ(T)/∂ξ = Σ_k Λ_k ∂T_k/∂ξ Φ_k (Φ_k = T_{k−1}⋯T_0, Λ_k = T_{N−1}⋯T_{k+1}). Each stage
        Jacobian's ∂J_r/∂ξ = g_r wᵣᵀ is rank one, so ∂T_k/∂ξ = h/6 Σ_r (Q_r g_r)(M_rᵀ w_r)ᵀ with
        M_r the stage's (I + c K_{r−1}) and Q_r = β_r I + Q_{r+1} c_{r+1} J_{r+1} (β = 1, 2, 2, 1;
        c = h/2, h/2, h): the sum is one (nx × 4N) by (4N × nx) product per parameter instead
        of a (P, nx, nx) recursion per step. Same numbers as the recursion to rounding."""
        nx, h, N = J.shape[-1], self.phase.h, self.phase.steps
        I = np.eye(nx)
        J1, J2, J3, J4 = (J[:, r] for r in range(4))
        K1 = J1
        K2 = J2 @ (I + h / 2 * K1)
        K3 = J3 @ (I + h / 2 * K2)
        K4 = J4 @ (I + h * K3)
        T = I + h / 6 * (K1 + 2 * K2 + 2 * K3 + K4)  # (N, nx, nx)
        M = np.stack([np.broadcast_to(I, K1.shape), I + h / 2 * K1, I + h / 2 * K2, I + h * K3], axis=1)
        Q4 = np.broadcast_to(I, K1.shape)
        Q3 = 2 * I + h * Q4 @ J4
        Q2 = 2 * I + h / 2 * Q3 @ J3
        Q1 = I + h / 2 * Q2 @ J2
        Q = np.stack([Q1, Q2, Q3, Q4], axis=1)  # (N, 4, nx, nx)
        Phi = np.empty((N + 1, nx, nx))
        Lam = np.empty((N, nx, nx))
        Phi[0], Lam[N - 1] = I, I
        for k in range(N):
            Phi[k + 1] = T[k] @ Phi[k]
        for k in range(N - 1, 0, -1):
            Lam[k - 1] = Lam[k] @ T[k]
        left = Lam[:, None] @ Q @ self.G  # (N, 4, nx, m): Λ_k Q_r g_r for every actuator
        # (E_r M_r Φ_k)ᵀ: the right factors for every error column
        right_q = np.swapaxes(self.E @ M @ Phi[:N, None], -1, -2)  # (N, 4, nx, ne)
        right_v = np.swapaxes(self.Ed @ M @ Phi[:N, None], -1, -2)
        L = left.reshape(4 * N, nx, -1)[:, :, acts].transpose(2, 1, 0)  # (P, nx, 4N)
        R = -(wq[:, None, None] * right_q.reshape(4 * N, nx, -1)[:, :, cols].transpose(2, 0, 1)
              + wv[:, None, None] * right_v.reshape(4 * N, nx, -1)[:, :, cols].transpose(2, 0, 1))  # (P, 4N, nx)
        return Phi[N], h / 6 * (L @ R)

    def _forward_sensitivities(self, J, Gc, acts, cols, wq, wv) -> tuple[np.ndarray, np.ndarray]:
        """Φ(T) and ∂Φ(T)/∂ξ_k by differentiating the RK4 tangent recursion step by step (with
        the post-impact correction's constant input δx₀ at its stages)."""
        nx, h, N = J.shape[-1], self.phase.h, self.phase.steps
        wq, wv = wq[:, None], wv[:, None]
        I = np.eye(nx)
        Phi = np.eye(nx)
        Psi = np.zeros((len(acts), nx, nx))
        for k in range(N):
            J1, J2, J3, J4 = J[k]
            g = self.G[k][:, :, acts].transpose(0, 2, 1)  # (4, P, nx)
            w = -(wq * self.E[k][:, cols] + wv * self.Ed[k][:, cols])  # (4, P, nx)
            dJ = g[:, :, :, None] * w[:, :, None, :]  # (4, P, nx, nx)
            K1, K2, K3, K4 = _tangent_stages(J[k], h, I)
            dK1 = dJ[0]
            dK2 = dJ[1] @ (I + h / 2 * K1) + J2 @ (h / 2 * dK1)
            dK3 = dJ[2] @ (I + h / 2 * K2) + J3 @ (h / 2 * dK2)
            dK4 = dJ[3] @ (I + h * K3) + J4 @ (h * dK3)
            Tk = I + h / 6 * (K1 + 2 * K2 + 2 * K3 + K4)
            dT = h / 6 * (dK1 + 2 * dK2 + 2 * dK3 + dK4)
            Psi_next = Tk @ Psi + dT @ Phi
            Phi_next = Tk @ Phi
            if k < len(Gc):  # the correction's input δx₀ = δx(0) (rank-one in ξ like dJ)
                L1, L2, L3, L4 = _input_stages(J[k], Gc[k], h)
                wc = wq * self.Ec[k][:, cols] + wv * self.Edc[k][:, cols]
                dG = g[:, :, :, None] * wc[:, :, None, :]
                dL1 = dG[0]
                dL2 = dJ[1] @ (h / 2 * L1) + J2 @ (h / 2 * dL1) + dG[1]
                dL3 = dJ[2] @ (h / 2 * L2) + J3 @ (h / 2 * dL2) + dG[2]
                dL4 = dJ[3] @ (h * L3) + J4 @ (h * dL3) + dG[3]
                Phi_next = Phi_next + h / 6 * (L1 + 2 * L2 + 2 * L3 + L4)
                Psi_next = Psi_next + h / 6 * (dL1 + 2 * dL2 + 2 * dL3 + dL4)
            Phi, Psi = Phi_next, Psi_next
        return Phi, Psi

    def transitions(self, xi: np.ndarray, every: int = 1) -> Iterator[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
        """(k, Φ_k, J_k, Jc_k) at the nodes k = 0, every, 2·every, … of the phase: Φ_k =
        ∂x_k/∂x_0 of the production map's RK4 steps, J_k = ∂ẋ/∂x of the closed loop at node k
        and Jc_k = ∂ẋ/∂x₀ there (the post-impact correction's direct effect; 0 without it).
        Lazy: a caller that stops early does not propagate Φ over the rest of the phase."""
        nx, h = 2 * self.model.n, self.phase.h
        J = self.F0 + self.G @ self.feedback(xi)
        Gc = self.correction_inputs(xi)
        I, none = np.eye(nx), np.zeros((nx, nx))
        Phi = np.eye(nx)
        for k in range(self.phase.steps):
            if k % every == 0:
                yield k, Phi, J[k][0], Gc[k][0] if k < len(Gc) else none
            K1, K2, K3, K4 = _tangent_stages(J[k], h, I)
            step = (I + h / 6 * (K1 + 2 * K2 + 2 * K3 + K4)) @ Phi
            if k < len(Gc):
                L1, L2, L3, L4 = _input_stages(J[k], Gc[k], h)
                step = step + h / 6 * (L1 + 2 * L2 + 2 * L3 + L4)
            Phi = step

    # -- nonlinear production map --------------------------------------------------------
    def flow(self, x0: np.ndarray, xi: np.ndarray, ground: float = 0.0) -> tuple[np.ndarray, float]:
        """Integrate the closed loop from x0 to the guard, the swing foot at height ``ground``
        above the stance foot's level; returns (x⁻, impact time)."""
        h, N = self.phase.h, self.phase.steps
        U = self.feedback(xi)
        x = np.array(x0, dtype=float)
        w = np.einsum("nsmx,x->nsm", self.correction(xi), x - self.phase.nodes[:, 0])
        none = np.zeros((4, U.shape[2]))
        for k in range(N - 1):
            x = self._step(x, h, self.z[k], U[k], w[k] if k < len(w) else none)
        if not np.all(np.isfinite(x)):
            raise FlowDiverged(f"the {self.stance}-stance flow diverged (non-finite state before the guard)")
        xr = self.phase.nodes[:, N - 1]

        w_last = w[N - 1] if N - 1 < len(w) else none  # the stride feedback acts to the guard

        def last(tau):  # the reference's stage points of a step of length tau
            zr = np.array(rk4(lambda xs, _: self.ff(xs), xr, tau)[1])
            return self._step(x, tau, zr, U[N - 1], w_last)

        height = lambda tau: float(self.guard(last(tau))[0]) - ground  # noqa: E731
        lo, hi = 0.2 * h, 1.5 * h
        while height(hi) > 0 and hi < 3 * h:  # one RK4 step of more than ~2h is meaningless
            hi += 0.5 * h
        ends = (height(lo), height(hi))
        if not np.all(np.isfinite(ends)) or ends[0] * ends[1] > 0:
            raise FlowDiverged(f"the {self.stance}-stance flow does not reach the guard in its last step "
                               f"(swing-foot heights {ends[0]:.3g}, {ends[1]:.3g} m)")
        tau = brentq(height, lo, hi, xtol=1e-15, rtol=1e-15)
        return last(tau), (N - 1) * h + tau

    def _step(self, x, h, z, U, w):
        return rk4(lambda xs, j: _np(self._fcl(xs, z[j], U[j], w[j])).ravel(), x, h)[0]


DISTURBANCES = ("velocities", "impact_states", "ground_height")


@dataclass
class PoincarePlant:
    """ξ ↦ Linearization(A, B, C, ∂A/∂ξ, ∂B/∂ξ) of P(x, ξ, d) = φ_R(Δ_LR(φ_L(Δ_RL(x))) + d)
    on S_{R→L}, in the chart x = x* + U s of the section (U: orthonormal basis of the
    guard's tangent space at x*, so A is (2n−1)×(2n−1); (2n−2)×(2n−2) on the quotient by
    the heading when the controller does not read it, see ``_invariant_heading``). d enters the post-impact
    velocities (``channels``), c = C x is the COM velocity at the section (``output``
    "com_velocity") or the whole state x − x* ("state")."""

    model: RobotModel
    orbit: Orbit
    layout: ControllerLayout
    channels: np.ndarray | None = None
    output: str = "com_velocity"  # c = C x: "com_velocity" (the paper's) or "state" (C = I)
    # d[k]: "velocities" (the paper's: the post-impact velocities of the L→R impact, the
    # ``channels``), "impact_states" (every state component after both impacts: d = (d_L,
    # d_R), 4n columns, d_L entering the left stance's start, d_R the right stance's) or
    # "ground_height" (the ground's height at the two touchdowns against the stance foot's:
    # d = (δ_start, δ_mid) [m], the R→L touchdown that starts the stride and the L→R one)
    disturbances: str = "velocities"
    # (β, a) of the persistent part of d[k] (bmi.linear.Linearization; β = 0: white d alone)
    persistent: tuple[float, float] = (0.0, 0.0)
    # w > 0: B gets n more columns w E, E = (0, I) the section state's velocities. They are
    # not inputs of the stride but the directions of the error a walk starts from: with
    # H2² = Σ_{k≥0} ‖C A^k B‖² their part is w² Σ_k ‖C A^k E‖², the response c_k to
    # x₀ = x* + E δq̇ from its first stride on (k = 0: C E, the stride after x₀ itself)
    start_weight: float = 0.0

    def __post_init__(self) -> None:
        m = self.model
        self.phases = {s: StancePhase(m, self.orbit.phase(s), self.layout) for s in ("R", "L")}
        self.free = self.layout.free
        n = m.n
        self.channels = np.arange(n, 2 * n) if self.channels is None else self.channels
        if self.disturbances not in DISTURBANCES:
            raise ValueError(f"unknown disturbances {self.disturbances!r}")
        self.impact_jac = {}
        for s in ("R", "L"):
            x = cs.MX.sym("x", 2 * n)
            xp = cs.vertcat(x[:n], m.pinned(s).impact(x[:n], x[n:])[0])
            self.impact_jac[s] = cs.Function("Dimpact", [x], [xp, cs.jacobian(xp, x)])
        self.x_star = self.orbit.x_star
        self.heading = self._invariant_heading()
        normals = [self.phases["R"].h_x]
        if self.heading is not None:  # the quotient by the heading: its offset is not a state
            normals.append(np.eye(2 * n)[self.heading])
        self.chart = null_space(np.array(normals))  # (2n, 2n−1), or (2n, 2n−2) without the heading
        if self.output == "state":
            self.C_full = np.eye(2 * n)
        elif self.output == "com_velocity":
            x = cs.MX.sym("x", 2 * n)
            vcom = m.pinned("R").com(x[:n], x[n:])[1]
            self.C_full = _np(cs.Function("C", [x], [cs.jacobian(vcom, x)])(self.x_star))
        else:
            raise ValueError(f"unknown output {self.output!r}")

    @property
    def disturbance_inputs(self) -> int:
        """The columns of B that are d[k]: the channels, both impacts' full states, or the
        two touchdowns. They come first in B."""
        return {"impact_states": 4 * self.model.n, "ground_height": 2}.get(self.disturbances,
                                                                           len(self.channels))

    @property
    def disturbance_count(self) -> int:
        """All columns of B: d[k]'s, then the start error's n directions when
        ``start_weight`` > 0."""
        return self.disturbance_inputs + (self.model.n if self.start_weight else 0)

    def start_directions(self) -> np.ndarray:
        """E (2n × n): the section state's velocity components, the directions of a start
        error x₀ − x* (positions unchanged, so x₀ stays on S)."""
        n = self.model.n
        return np.vstack([np.zeros((n, n)), np.eye(n)])

    def use_output(self, C_full: np.ndarray, name: str) -> None:
        """c = C x with another C (2n columns) built from this plant, e.g. the within-step
        contact margins of bipedctl.poincare.margins."""
        self.C_full, self.output = np.asarray(C_full, dtype=float), name

    def grid_check(self, xi: np.ndarray, every: int = 1) -> dict:
        """The RK4 grid against the closed loop at ξ (see :meth:`StancePhase.grid_check`):
        {"amplification": max |R(hλ)|, "fastest": max |hλ|, "ok": amplification ≤ 1}."""
        amp, fast = zip(*(ph.grid_check(xi, every) for ph in self.phases.values()), strict=True)
        return {"amplification": max(amp), "fastest": max(fast), "ok": max(amp) <= 1 + 1e-9}

    def _invariant_heading(self) -> int | None:
        """The heading's index in q when the closed loop cannot see it, else None.

        When no subsystem measures the heading (nor an absolute yaw) and θ does not contain it,
        rotating a state about the vertical rotates its whole future: DP e_k = e_k, an
        eigenvalue 1 that no ξ moves. The map is then designed on the quotient (the chart's
        complement of e_k): the walk may end on any heading, and every other direction must
        converge. Stabilizing the heading itself, with point feet that exert no yaw moment,
        takes large gains on a weakly controllable mode."""
        m, k = self.model, self.model.heading_coordinate()
        if k is None:
            return None
        seen = self.layout.measured()
        if m.coordinates[k] in seen or seen & set(m.heading_dependent_globals()):
            return None
        if any(abs(self.orbit.phase(s).law.c[k]) > 0 for s in ("R", "L")):
            return None
        return k

    def impact(self, stance: str, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xp, J = self.impact_jac[stance](x)
        return _np(xp).ravel(), _np(J)

    def stride(self, x: np.ndarray, xi: np.ndarray, d: np.ndarray | None = None) -> np.ndarray:
        """The nonlinear return map P(x, ξ, d) (x in full coordinates, on or near S)."""
        nx = 2 * self.model.n
        both = d is not None and self.disturbances == "impact_states"
        ground = d is not None and self.disturbances == "ground_height"
        if ground:  # the touchdown δ_start higher: x moved along the flow to the raised guard
            x = x + d[0] * self.phases["R"].touchdown_shift
        xL0, _ = self.impact("R", x)
        if both:
            xL0 = xL0 + d[:nx]
        xL, _ = self.phases["L"].flow(xL0, xi, ground=d[1] if ground else 0.0)
        xR0, _ = self.impact("L", xL)
        if both:
            xR0 = xR0 + d[nx:]
        elif d is not None and not ground:
            xR0 = xR0.copy()
            xR0[self.channels] += d
        return self.phases["R"].flow(xR0, xi)[0]

    def full_jacobians(self, xi: np.ndarray):
        """DP, B, ∂DP/∂ξ_k, ∂B/∂ξ_k in full coordinates, k over the free entries."""
        free = self.free
        ph_of = np.array([self.layout.entry(int(k)).phase for k in free])
        DR, dDR = self.phases["R"].jacobian(xi, free[ph_of == "R"])
        DL, dDL = self.phases["L"].jacobian(xi, free[ph_of == "L"])
        _, J_RL = self.impact("R", self.x_star)
        _, J_LR = self.impact("L", self.phases["L"].end)
        inner = J_LR @ DL @ J_RL
        DP = DR @ inner
        nx = DP.shape[0]
        dDP = np.zeros((len(free), nx, nx))
        dDP[ph_of == "R"] = dDR @ inner
        dDP[ph_of == "L"] = DR @ J_LR @ dDL @ J_RL
        if self.disturbances == "impact_states":  # columns: after R→L (into L stance), after L→R
            B = np.hstack([DR @ J_LR @ DL, DR])
            dB = np.zeros((len(free), nx, B.shape[1]))
            dB[ph_of == "R"] = np.concatenate([dDR @ J_LR @ DL, dDR], axis=2)
            dB[ph_of == "L", :, :nx] = DR @ J_LR @ dDL
            return DP, B, dDP, dB
        if self.disturbances == "ground_height":  # columns δ_start, δ_mid (see touchdown_shift)
            w_start, w_mid = self.phases["R"].touchdown_shift, self.phases["L"].touchdown_shift
            B = np.column_stack([DP @ w_start, DR @ J_LR @ w_mid])
            dB = np.zeros((len(free), nx, B.shape[1]))
            dB[:, :, 0] = dDP @ w_start
            dB[ph_of == "R", :, 1] = dDR @ (J_LR @ w_mid)
            return DP, B, dDP, dB
        B = DR[:, self.channels]
        dB = np.zeros((len(free), nx, len(self.channels)))
        dB[ph_of == "R"] = dDR[:, :, self.channels]
        return DP, B, dDP, dB

    def balanced_chart(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(U, d, P): the chart x = x* + U diag(d) s of :meth:`__call__`'s matrices and the
        projection P = I − v h_xᵀ/(h_x v) along the orbit's end velocity onto S, with which
        a state near S is read in the chart (s = D⁻¹Uᵀ P (x − x*)); d is fixed by the first call."""
        if not hasattr(self, "_balance"):
            self(self.layout.xi0)
        return self.chart, self._balance, self.phases["R"].projection

    def chart_coordinates(self, dx: np.ndarray) -> np.ndarray:
        """s = D⁻¹Uᵀ P dx: a state offset dx (from a point near x*) in the balanced chart."""
        U, d, P = self.balanced_chart()
        return (U.T @ (P @ dx)) / d

    def state_chart(self, time_scale: float) -> np.ndarray:
        """T with T A T⁻¹ the matrix A of :meth:`__call__` in an orthonormal basis of S for
        the norm ‖(δq, time_scale·δq̇)‖: every coordinate in radians (or metres), velocities
        over the robot's own time √(L/g), so that "how big an error of A" means one thing
        for positions and rates (the R of M = QR, M = diag(1, time_scale) U D)."""
        U, d, _ = self.balanced_chart()
        weights = self._state_weights(time_scale)
        return np.linalg.qr((weights[:, None] * U) * d[None, :], mode="r")

    def physical_directions(self, time_scale: float) -> np.ndarray:
        """V (2n, dim S): a basis of the section, orthonormal for ‖(δq, time_scale·δq̇)‖ and
        fixed by the orbit alone (not by ξ, unlike the balanced chart's d): the axes along
        which an error of a given physical size is a step of that size."""
        weights = self._state_weights(time_scale)
        Q = np.linalg.qr(weights[:, None] * self.chart)[0]
        return Q / weights[:, None]

    def _state_weights(self, time_scale: float) -> np.ndarray:
        """The diagonal of ‖(δq, time_scale·δq̇)‖: 1 on positions, time_scale on rates."""
        n = self.model.n
        return np.concatenate([np.ones(n), np.full(n, time_scale)])

    def in_section_chart(self, A: np.ndarray) -> np.ndarray:
        """A of a Linearization from ``__call__`` in the orthonormal chart of S (the state's
        own units, rad and rad/s): Uᵀ DP U = D A D⁻¹, undoing the balancing."""
        d = self._balance
        return d[:, None] * A / d[None, :]

    def __call__(self, xi: np.ndarray) -> Linearization:
        """In the balanced chart s = D⁻¹Uᵀ(x − x*): D (diagonal, from the initial A) evens
        out positions against velocities, which the Cholesky NLP of a BMI step needs;
        eigenvalues and the H2 norm do not depend on the chart."""
        check = self.grid_check(xi, every=8)  # every 8th node: 5 ms, the gains vary slowly along θ
        if not check["ok"]:  # a ξ whose gains the grid cannot follow: NaN, which every design rejects
            self.rejected = (f"the RK4 grid cannot follow these gains (|hλ| up to {check['fastest']:.3g}, "
                             f"amplified {check['amplification']:.3g}× per step)")
            shape = self.chart.shape[1]
            p = len(self.free)
            nd = self.disturbance_count
            return Linearization(np.full((shape, shape), np.nan), np.full((shape, nd), np.nan),
                                 np.full((self.C_full.shape[0], shape), np.nan),
                                 np.full((p, shape, shape), np.nan), np.full((p, shape, nd), np.nan))
        DP, B, dDP, dB = self.full_jacobians(xi)
        U = self.chart
        A = U.T @ DP @ U
        if not hasattr(self, "_balance"):
            self._balance = matrix_balance(A, permute=False, separate=True)[1][0]
        d = self._balance
        Ui, Uo = U * d[None, :], U / d[None, :]  # x = U D s, s = D⁻¹ Uᵀ x
        if self.start_weight:  # the start error's directions: constant in ξ
            E = self.start_weight * self.start_directions()
            B = np.hstack([B, E])
            dB = np.concatenate([dB, np.zeros((dB.shape[0], *E.shape))], axis=2)
        weight, correlation = self.persistent
        return Linearization(Uo.T @ DP @ Ui, Uo.T @ B, self.C_full @ Ui, Uo.T @ dDP @ Ui, Uo.T @ dB,
                             persistent_weight=weight, persistent_correlation=correlation)
