"""Rigid-impact hybrid simulation with the nonlinear θ-based decentralized law.

The law is the paper's (17)-(18) (for every subsystem i, y_i = H_i (q_i − q_d,i(θ)) +
Ĥ_i (ψ_i − ψ_d,i(θ)), u_i = u*_i(θ) − kp y_i − kd ẏ_i) or the state feedback (16), with the
references cubic splines through the orbit's nodes and u*(θ) the orbit's Bézier law. It is
integrated by an adaptive Runge–Kutta method with event location on the guard, so it shares
neither the integrator nor the controller implementation of the Poincaré stage.

Beyond the hybrid model: where the single-foot impact (and d[k]) would drive the trailing
foot into the ground (its velocity after them points down), an impulse there stops it too, and
a double-support phase follows, both feet held, until the trailing foot's normal force reaches
zero and it lifts off. The stride map of the design never does this (on and near the orbit
the trailing foot lifts at once); soft-contact simulators do it by themselves.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as cs
import numpy as np
from scipy.integrate import solve_ivp

from bipedctl.codegen import Buffered, compiled
from bipedctl.control.layout import ControllerLayout
from bipedctl.gait.orbit import Orbit
from bipedctl.model.kinematics import AXIS_INDEX
from bipedctl.model.robot import OTHER, RobotModel
from bipedctl.sim.law import PhaseLaw
from bipedctl.sim.switching import TIMED_OUT, deadline, past


@dataclass
class SimulationResult:
    steps: int  # completed steps (impacts)
    fell: bool
    reason: str
    samples: np.ndarray  # states at the R→L impacts (Poincaré samples), (k, 2n)
    distances: np.ndarray  # ‖x_k − x*‖ per stride
    com_velocity_deviation: np.ndarray  # ‖v_com(x_k) − v_com(x*)‖ per stride
    times: list[np.ndarray] = field(default_factory=list)
    states: list[np.ndarray] = field(default_factory=list)
    stances: list[str] = field(default_factory=list)
    extras: dict = field(default_factory=dict)  # simulator-specific figures (e.g. penetration)
    base_translations: list[np.ndarray] = field(default_factory=list)  # world (n_t, k) per phase

    def world(self, k: int) -> np.ndarray:
        """Extended coordinates q_e (world frame) along phase k, (n_e, frames)."""
        n = self.states[k].shape[0] // 2
        return np.vstack([self.base_translations[k], self.states[k][:n]])

    def decay_rate(self, skip: int = 1) -> float:
        """Per-stride contraction fitted to log ‖x_k − x*‖ over the strides before the walk
        reaches its error floor (nan if fewer than 3). A converged walk settles where the
        simulator's own cycle sits, ~1e-4 from the map's x* (the RK4 grid): fitting the flat
        tail too would bias the rate towards 1. The floor is the median of the last quarter
        when that is under 10% of the first distance (else there is none), and the fit keeps
        the strides above 3× the floor."""
        d = self.distances[skip:]
        d = d[d > 1e-10]
        if len(d) < 3:
            return float("nan")
        tail = float(np.median(d[-max(3, len(d) // 4):]))
        if tail < 0.1 * d[0]:
            above = d > 3 * tail
            d = d[: int(np.argmin(above)) if not above.all() else len(d)]
            if len(d) < 3:
                return float("nan")
        return float(np.exp(np.polyfit(np.arange(len(d)), np.log(d), 1)[0]))


def hip_height_limit(model: RobotModel, orbit: Orbit, fraction: float = 0.8) -> float:
    """``fraction`` of the lowest hip (base origin) height above the stance foot on the orbit:
    below it the robot is falling (an absolute limit caught the 3D biped only after its state
    had blown up)."""
    nt = model.n_translation
    heights = [float(model.pinned(s).base(x[: model.n], x[model.n:])[0][nt - 1])
               for s in ("R", "L") for x in orbit.phase(s).nodes.T]
    return fraction * min(heights)


def _standing(x: np.ndarray):
    """A solution of no duration at x: the trajectory of a walk that ends where it starts."""
    return solve_ivp(lambda _t, y: np.zeros_like(y), (0, 0), x)


class _Stalled(Exception):
    """One step needed more dynamics evaluations than any walk does (a near-singular state)."""


class RigidSimulator:
    """Two-phase closed loop, many steps, disturbances on the post-impact velocities."""

    def __init__(self, model: RobotModel, orbit: Orbit, layout: ControllerLayout, xi: np.ndarray,
                 friction: float = 0.6, min_hip_height: float | None = None, rtol: float = 1e-8,
                 compile: bool = False, torque_limit: float | None = None,
                 law_model: RobotModel | None = None) -> None:
        """``compile`` generates and compiles C for the closed-loop dynamics (about 3 s per
        phase with gcc -O1 the first time, cached after; 4× faster evaluations: worth it
        for long runs). ``min_hip_height`` defaults to :func:`hip_height_limit`;
        ``torque_limit`` saturates the law (see PhaseLaw). ``law_model`` is the model the law
        is built on, when it is not the simulated one (model mismatch: the design's robot)."""
        self.model, self.orbit, self.friction = model, orbit, friction
        self.laws = {s: PhaseLaw(law_model or model, orbit, layout, s, xi, torque_limit) for s in ("R", "L")}
        self.rtol = rtol
        # a step takes a few thousand evaluations; a stiff, failing one once ran for 30 min
        self.max_evaluations = 200_000
        self.min_hip_height = hip_height_limit(model, orbit) if min_hip_height is None else min_hip_height
        self.x_star = orbit.x_star
        self.v_star = self._vcom("R", self.x_star)
        self.T = orbit.T
        self._dyn = {}
        for s in ("R", "L"):  # one call: closed-loop q̈, ground reaction force, swing foot height
            x, x0 = cs.MX.sym("x", 2 * model.n), cs.MX.sym("x0", 2 * model.n)  # x0: the phase's start
            q, v = x[: model.n], x[model.n:]
            qdd = model.pinned(s).forward_dynamics(q, v, self.laws[s].fn(x, x0))
            swing_z = model.pinned(s).swing_foot(q, v)[0][2]
            dyn = cs.Function(f"dyn_{s}", [x, x0], [qdd, model.pinned(s).grf(q, v, qdd), swing_z])
            self._dyn[s] = Buffered(compiled(dyn) if compile else dyn)
        self._compile = compile
        self._ds: dict[str, Buffered] = {}  # double support, built when a walk first needs it

    def _evaluator(self, f, start: np.ndarray):
        """x ↦ f(x, start), memoized on the last x (the events ask for the points the
        integrator visited) and capped at ``max_evaluations`` per phase (raises _Stalled)."""
        memo, calls = {}, [0]

        def at(x):
            key = x.tobytes()
            if key not in memo:
                calls[0] += 1
                if calls[0] > self.max_evaluations:
                    raise _Stalled
                memo.clear()
                memo[key] = f(x, start)
            return memo[key]
        return at

    def _hip_margin(self, s: str, x: np.ndarray) -> float:
        """Hip (torso origin) height above the stance foot, less the fall limit."""
        m, n = self.model, self.model.n
        qe = np.array(m.pinned(s).base(x[:n], x[n:])[0]).ravel()
        return float(qe[m.n_translation - 1]) - self.min_hip_height

    def _friction_margin(self, F: np.ndarray) -> float:
        return self.friction * F[2] - float(np.hypot(F[0], F[1]))

    def _double_support_dynamics(self, s: str) -> Buffered:
        """(x, x₀) → (q̈, stance foot's reaction, trailing foot's reaction) with both feet held."""
        if s not in self._ds:
            m = self.model
            x, x0 = cs.MX.sym("x", 2 * m.n), cs.MX.sym("x0", 2 * m.n)
            q, v = x[: m.n], x[m.n:]
            qdd, F_other = m.pinned(s).double_support(q, v, self.laws[s].fn(x, x0))
            f = cs.Function(f"double_support_{s}", [x, x0], [qdd, m.pinned(s).grf(q, v, qdd) - F_other, F_other])
            self._ds[s] = Buffered(compiled(f) if self._compile else f)
        return self._ds[s]

    def _double_support(self, s: str, x0: np.ndarray):
        """From a touchdown that left both feet at rest (stance s begins), both held until the
        trailing foot's normal force reaches zero: (the solution or None, a fall reason or
        None, the state at lift-off)."""
        n = self.model.n
        dyn = self._evaluator(self._double_support_dynamics(s), x0)

        def rhs(_t, x):
            return np.concatenate([x[n:], dyn(x)[0]])

        def lift_off(_t, x):
            return float(dyn(x)[2][2])

        def force_check(foot: int, kind: str):  # foot 1: the stance foot, 2: the trailing one
            def ev(_t, x):
                F = dyn(x)[foot]
                return F[2] if kind == "load" else self._friction_margin(F)
            ev.terminal, ev.direction = True, -1
            return ev

        def low(_t, x):
            return self._hip_margin(s, x)

        lift_off.terminal, lift_off.direction = True, -1
        low.terminal, low.direction = True, -1
        checks = {"stance foot lifted in double support": force_check(1, "load"),
                  "friction cone left in double support": force_check(1, "friction"),
                  "trailing foot slipped in double support": force_check(2, "friction"), "hip too low": low}
        if lift_off(0.0, x0) <= 0:  # the law lifts the trailing foot at once
            return None, None, x0
        for why, ev in checks.items():
            if ev(0.0, x0) < 0:
                return None, "fell: " + why, x0
        try:
            sol = solve_ivp(rhs, (0, 0.5 * self.T), x0, method="DOP853", rtol=self.rtol, atol=self.rtol,
                            events=[lift_off, *checks.values()])
        except _Stalled:
            return None, f"fell: the integrator stalled (over {self.max_evaluations} evaluations in double support)", x0
        if sol.status == 1 and sol.t_events[0].size:
            return sol, None, sol.y_events[0][0]
        if sol.status == 1:
            why = next(w for w, e in zip(checks, sol.t_events[1:], strict=True) if e.size)
            return sol, "fell: " + why, sol.y[:, -1]
        return sol, "fell: stuck in double support", sol.y[:, -1]

    def ground_force(self, s: str, x: np.ndarray, start: np.ndarray) -> np.ndarray:
        """The stance foot's ground reaction force at x in stance s, the phase having started
        at ``start`` (which only the post-impact correction reads)."""
        return np.array(self._dyn[s](x, start)[1]).ravel()

    def _vcom(self, s, x):
        n = self.model.n
        return np.array(self.model.pinned(s).com(x[:n], x[n:])[1]).ravel()

    def _phase(self, s: str, x0: np.ndarray, ground: float = 0.0, start: np.ndarray | None = None):
        """One stance phase from x0 until the swing foot reaches ``ground`` (its touchdown
        height above the stance foot's level), or a fall; ``start`` is the state the phase
        began in (default x0; after a double support, the state after the touchdown)."""
        n = self.model.n
        accel_force = self._evaluator(self._dyn[s], x0 if start is None else start)

        def rhs(_t, x):
            return np.concatenate([x[n:], accel_force(x)[0]])

        def guard(_t, x):
            return float(accel_force(x)[2][0]) - ground

        def lift(_t, x):
            return float(accel_force(x)[1][2])

        def slip(_t, x):
            return self._friction_margin(accel_force(x)[1])

        def low(_t, x):
            return self._hip_margin(s, x)

        guard.terminal, guard.direction = True, -1
        checks = {"stance foot lifted": lift, "friction cone left": slip, "hip too low": low}
        for ev in checks.values():
            ev.terminal, ev.direction = True, -1
        for why, ev in checks.items():  # the events see crossings only, not a start outside
            if ev(0.0, x0) < 0:
                return _standing(x0), "fell: " + why

        def fall(events: list[np.ndarray]) -> str:  # the reason of the check that fired
            return "fell: " + next(why for why, e in zip(checks, events, strict=True) if e.size)

        try:
            return self._integrate(rhs, guard, checks, fall, x0)
        except _Stalled:
            why = f"fell: the integrator stalled (over {self.max_evaluations} dynamics evaluations in one step)"
            return _standing(x0), why

    def _integrate(self, rhs, guard, checks, fall, x0):
        # the swing foot starts on the ground: only count the guard after it has lifted
        t_min = 0.2 * self.T
        pre = solve_ivp(rhs, (0, t_min), x0, method="DOP853", rtol=self.rtol, atol=self.rtol,
                        events=list(checks.values()), dense_output=False)
        if pre.status == 1:
            return pre, fall(pre.t_events)
        sol = solve_ivp(rhs, (t_min, 3 * self.T), pre.y[:, -1], method="DOP853", rtol=self.rtol,
                        atol=self.rtol, events=[guard, *checks.values()])
        sol.t = np.concatenate([pre.t, sol.t[1:]])
        sol.y = np.hstack([pre.y, sol.y[:, 1:]])
        if sol.status == 1 and sol.t_events[0].size:
            return sol, None
        if sol.status == 1:
            return sol, fall(sol.t_events[1:])
        return sol, "fell: no impact within the time limit"

    def run(self, x0: np.ndarray | None = None, steps: int = 100,
            disturbances: np.ndarray | None = None, keep_trajectories: bool = False,
            progress=None, ground: np.ndarray | None = None, time_limit: float | None = None) -> SimulationResult:
        """Start at x0 on S_{R→L} (default x*), take ``steps`` steps (impacts). ``ground[k]``
        is the height of the touchdown ending phase k above that phase's stance foot [m]
        (default 0: flat; a constant δ: stairs of δ per step). A walk still running after
        ``time_limit`` seconds stops after its current step (reason TIMED_OUT)."""
        n, m = self.model.n, self.model
        x = (self.x_star if x0 is None else np.asarray(x0, dtype=float)).copy()
        samples, ts, xs, stances, bases = [x.copy()], [], [], [], []
        s, reason, done = "R", "completed", 0  # x is the pre-impact state ending stance s
        double_supports = 0  # touchdowns the trailing foot could not leave at once
        foot = np.zeros(3)  # world position of the current stance foot
        stop = deadline(time_limit)
        for k in range(steps):
            if past(stop):
                reason = TIMED_OUT
                break
            new = OTHER[s]
            qd_plus = np.array(m.pinned(s).impact(x[:n], x[n:])[0]).ravel()
            xp = np.concatenate([x[:n], qd_plus])
            if disturbances is not None and new == "R":
                xp[n:] += disturbances[k // 2]
            # a trailing foot driven into the ground is stopped there too: double support
            both = float(np.array(m.pinned(new).swing_foot(xp[:n], xp[n:])[1])[2, 0]) < 0
            if both:
                xp[n:] = np.array(m.pinned(new).hold_other(xp[:n], xp[n:])[0]).ravel()
                double_supports += 1
            ds, why, x_lift = self._double_support(new, xp) if both else (None, None, xp)
            if not why:
                sol, why = self._phase(new, x_lift, 0.0 if ground is None else float(ground[k]), start=xp)
                if ds is not None:
                    sol.t = np.concatenate([ds.t, ds.t[-1] + sol.t[1:]])
                    sol.y = np.hstack([ds.y, sol.y[:, 1:]])
            else:
                sol = ds if ds is not None else _standing(xp)
            if keep_trajectories:
                ts.append(sol.t)
                xs.append(sol.y)
                stances.append(new)
                bases.append(self._base_world(new, sol.y, foot))
            if why:
                reason = why
                break
            x = sol.y_events[0][0]
            foot = foot + np.array(m.pinned(new).swing_foot(x[:n], x[n:])[0]).ravel()
            s, done = new, k + 1
            if s == "R":
                samples.append(x.copy())
            if progress:
                progress(done)
        samples = np.array(samples)
        dist = np.linalg.norm(samples - self.x_star, axis=1)
        dv = np.array([np.linalg.norm(self._vcom("R", xk) - self.v_star) for xk in samples])
        return SimulationResult(done, reason != "completed", reason, samples, dist, dv, ts, xs, stances,
                                extras={"double_supports": double_supports}, base_translations=bases)

    def next_touchdown(self, x0: np.ndarray) -> np.ndarray | None:
        """From x0 on S_{R→L}, the state at the next R→L touchdown (one stride of the return
        map, integrated adaptively), or None if the robot fell: the interface of
        bipedctl.sim.strides.ParallelStrides, as CompliantSimulator.next_touchdown."""
        walk = self.run(np.asarray(x0, dtype=float), steps=2)
        return None if walk.fell else walk.samples[1]

    def _base_world(self, s: str, y: np.ndarray, foot: np.ndarray) -> np.ndarray:
        n, m = self.model.n, self.model
        rows = [AXIS_INDEX[a] for a in m.spec.base.translation]
        tr = np.column_stack([np.array(m.pinned(s).base(y[:n, k], y[n:, k])[0]).ravel()[: m.n_translation]
                              for k in range(y.shape[1])])
        return tr + foot[rows, None]
