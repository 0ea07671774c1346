"""Compliant-contact simulation: the floating-base model with both feet on a Hunt–Crossley +
LuGre ground, integrated as a stiff ODE by CVODES (BDF, exact Jacobian by AD).

Nothing here is instantaneous: the swing foot's touchdown is a short stiff transient, both
feet carry load for a while (double support), and the controller switches from the stance-s
law to the other one when the swing foot's normal force exceeds ``switch_force`` × body
weight, checked once per ``control_period`` as a sampled controller would. The laws are the
same nonlinear θ-based ones as in the rigid simulator, fed with the body-part coordinates
q = q_e[n_t:], which do not depend on which foot is down.
"""

from __future__ import annotations

import casadi as cs
import numpy as np

from bipedctl.codegen import Buffered
from bipedctl.config.contact import ContactSpec
from bipedctl.control.layout import ControllerLayout
from bipedctl.gait.orbit import Orbit
from bipedctl.model.robot import RobotModel
from bipedctl.model.units import in_robot_units
from bipedctl.sim.law import phase_start, stance_laws, switch_starts
from bipedctl.sim.rigid import SimulationResult, hip_height_limit
from bipedctl.sim.switching import PhaseLog, StanceSwitching, TouchdownWatch, deadline, section_state


def contact_force(c: ContactSpec, p, v, z):
    """Force on a foot point at p with velocity v and bristle state z (2,), and ż."""
    delta = cs.fmax(0, -p[2])
    fn = cs.fmax(0, c.stiffness * delta**c.exponent * (1 - c.damping * v[2]))
    vt = v[:2]
    # |v|, smoothed at 0 below 1% of the Stribeck speed (1e-4 m/s for the human's 0.01)
    speed = cs.sqrt(cs.sumsqr(vt) + 1e-8 * (c.stribeck_velocity / 0.01) ** 2)
    g = c.mu_coulomb + (c.mu_static - c.mu_coulomb) * cs.exp(-(speed / c.stribeck_velocity) ** 2)
    zd = vt - c.sigma0 * speed / g * z
    ft = -fn * (c.sigma0 * z + c.sigma1 * zd + c.sigma2 * vt)
    return cs.vertcat(ft, fn), zd


class CompliantSimulator:
    """The closed loop on compliant ground, N steps, disturbances at the L→R switches."""

    def __init__(self, model: RobotModel, orbit: Orbit, layout: ControllerLayout, xi: np.ndarray,
                 contact: ContactSpec | None = None, min_hip_height: float | None = None,
                 chunk: float = 0.05, laws: dict[str, cs.Function] | None = None,
                 torque_limit: float | None = None, law_model: RobotModel | None = None) -> None:
        """``laws`` (stance → u(x)) replaces the designed θ-based laws, e.g. for a drop test;
        ``torque_limit`` saturates the designed laws (see PhaseLaw); ``law_model`` as in
        :func:`~bipedctl.sim.law.stance_laws`."""
        self.model, self.orbit = model, orbit
        self.contact = in_robot_units(contact or ContactSpec(), model.spec)
        c = self.contact
        m, n, nt = model, model.n, model.n_translation
        ne = n + nt
        self.n, self.nt, self.ne = n, nt, ne
        self.weight = model.weight
        self.T = orbit.T
        self.min_hip_height = hip_height_limit(model, orbit) if min_hip_height is None else min_hip_height
        self.x_star = orbit.x_star
        laws, self.starts = stance_laws(model, orbit, layout, xi, torque_limit, laws, law_model)
        self.laws = laws  # stance → u(x, x₀), compiled into the dynamics below
        self.switch_starts = {s: Buffered(f) for s, f in switch_starts(model).items()}
        X = cs.MX.sym("X", 2 * ne + 4)
        qe, qde, z = X[:ne], X[ne:2 * ne], X[2 * ne:]
        stance = cs.MX.sym("left_stance")  # 0: right-stance law, 1: left-stance law
        start = cs.MX.sym("start", 2 * n)  # the pinned state the current phase started in
        x = cs.vertcat(qe[nt:], qde[nt:])
        # short-circuit: only the active stance's law (and its AD Jacobian) is evaluated, 3×
        # faster CVODES steps with the contact guard's model-based ground force in the law
        u = cs.if_else(stance < 0.5, laws["R"](x, start), laws["L"](x, start), True)
        feet = m.floating.feet(qe)
        jac = m.floating.foot_jacobians(qe)
        Se = np.zeros((ne, len(m.actuators)))
        Se[nt:] = m.input_matrix
        gen, zds, fns = cs.DM(Se) @ u - m.floating.bias(qe, qde), [], []
        for k in range(2):  # right, left
            F, zd = contact_force(c, feet[k], jac[k] @ qde, z[2 * k: 2 * k + 2])
            gen += jac[k].T @ F
            zds.append(zd)
            fns.append(F[2])
        qdd = cs.solve(m.floating.mass_matrix(qe), gen)
        ode = cs.vertcat(qde, qdd, *zds)
        self.control_period = c.control_period
        k_per = max(1, round(chunk / c.control_period))
        grid = c.control_period * np.arange(1, k_per + 1)
        self.chunk = float(grid[-1])
        # a chunk takes 20–250 steps while walking; a state blowing up is caught by the
        # switching's rate limit, so the cap only bounds the work on the way there
        opts = {"abstol": c.atol, "reltol": c.rtol, "max_num_steps": 20000}
        self.F = cs.integrator("compliant", "cvodes", {"x": X, "p": cs.vertcat(stance, start), "ode": ode},
                               0.0, grid, opts)
        h = cs.MX.sym("h")  # one step of any length h ≤ a control period (time scaled to [0, 1])
        self.F_short = cs.integrator("compliant_short", "cvodes",
                                     {"x": X, "p": cs.vertcat(stance, h, start), "ode": h * ode}, 0.0, 1.0, opts)
        vcom = cs.jacobian(m.floating.com(qe), X) @ cs.vertcat(qde, cs.MX.zeros(ne + 4))
        # per grid point: F_n right, F_n left, base height, penetration, largest |q̇_i|, the
        # right and left foot heights; COM velocity
        pen = cs.fmax(0, -cs.fmin(feet[0][2], feet[1][2]))
        rate = cs.mmax(cs.fabs(qde[nt:]))
        rows = cs.vertcat(fns[0], fns[1], qe[nt - 1], pen, rate, feet[0][2], feet[1][2])
        self._monitor_one = cs.Function("monitor", [X], [rows, vcom])
        self.monitor = self._monitor_one.map(k_per)
        self.mid_state = section_state(orbit)  # the samples' section: mid left stance
        qs = cs.MX.sym("qe", ne)
        self._left_height = cs.Function("left_height", [qs], [m.floating.feet(qs)[1][2]])
        self.v_mid = np.array(m.pinned("L").com(self.mid_state[:n], self.mid_state[n:])[1]).ravel()

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """x0 on S_{R→L} (pinned, right foot at the origin) lowered by the static penetration
        of the whole weight on one foot; bristles relaxed."""
        n, nt = self.n, self.nt
        qe, qde = (np.array(a).ravel() for a in self.model.pinned("R").base(x0[:n], x0[n:]))
        c = self.contact
        qe[nt - 1] -= (self.weight / c.stiffness) ** (1 / c.exponent)
        return np.concatenate([qe, qde, np.zeros(4)])

    def _params(self, stance: str, start: np.ndarray, *extra: float) -> np.ndarray:
        """The integrators' parameters: which law, (the short step's h,) the phase's start."""
        return np.concatenate([[float(stance == "L"), *extra], start])

    def integrate(self, X: np.ndarray, duration: float, stance: str = "R") -> tuple[np.ndarray, np.ndarray]:
        """States and monitor rows (F_n right, F_n left, base height, penetration, rate) on the
        control-period grid over ``duration`` (whole chunks), one stance law throughout."""
        states, mons = [], []
        for _ in range(max(1, round(duration / self.chunk))):
            out = np.array(self.F(x0=X, p=self._params(stance, self.starts[stance]))["xf"])
            states.append(out)
            mons.append(np.array(self.monitor(out)[0]))
            X = out[:, -1]
        return np.hstack(states), np.hstack(mons)

    def next_touchdown(self, x0: np.ndarray) -> np.ndarray | None:
        """From x0 on S_{R→L} (the left foot touching down), the pinned state at the next left
        touchdown (its foot point crossing the ground, interpolated on the control grid),
        with the stance switches of :meth:`run`; None if the robot fell. One stride of this
        ground's return map, comparable with the rigid map's P(x0)."""
        ne = self.ne
        X = self.initial_state(np.asarray(x0, dtype=float))
        sw = StanceSwitching.for_orbit(self.orbit, self.weight, self.contact.switch_force, self.min_hip_height)
        t, prev, forces = 0.0, None, np.array(self._monitor_one(X)[0])[:2, 0]
        start = self.starts["R"]
        watch = TouchdownWatch(0.4 * sw.step_time, touchdown=self.pinned(X))
        while t < 4 * self.T:
            try:
                out = np.array(self.F(x0=X, p=self._params(sw.stance, start))["xf"])
            except RuntimeError:
                return None
            mon = np.array(self.monitor(out)[0])
            grid_t = t + self.control_period * np.arange(1, out.shape[1] + 1)
            j, event = sw.scan(grid_t, mon[:2], mon[2], mon[4])
            if event not in (None, "switch"):
                return None
            self._watch(watch, sw, grid_t, mon, out, j)
            if sw.done >= 2:  # right stance again: watch the left foot come down
                for i in range(j + 1):
                    h = float(self._left_height(out[:ne, i]))
                    if prev is not None and prev[0] > 0 >= h:
                        a = prev[0] / (prev[0] - h)
                        return self.pinned(prev[1] + a * (out[:, i] - prev[1]))
                    prev = (h, out[:, i])
            if event == "switch":
                before = (out[:, j - 1], mon[:2, j - 1], grid_t[j - 1]) if j else (X, forces, t)
                try:
                    X, t = self._switch_point(sw, *before, mon[:2, j], start)
                except RuntimeError:
                    return None
                start = phase_start(self.switch_starts[sw.stance], watch.switch(t, self.pinned(X)))
                sw.switch(t)
                prev = None
                forces = np.array(self._monitor_one(X)[0])[:2, 0]  # X is off the grid
            else:
                X, t, forces = out[:, j].copy(), float(grid_t[j]), mon[:2, j]
        return None

    def _watch(self, watch: TouchdownWatch, sw: StanceSwitching, times: np.ndarray, mon: np.ndarray,
               out: np.ndarray, j: int) -> None:
        """The swing foot's samples up to the event at column j, for its touchdown state x⁻."""
        row = 6 if sw.stance == "R" else 5
        for i in range(j + 1):
            watch.see(float(times[i]), float(mon[row, i]), self.pinned(out[:, i]))

    def _switch_point(self, sw: StanceSwitching, X0: np.ndarray, f0: np.ndarray, t0: float,
                      f1: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, float]:
        """The state and time where the swing foot's force crosses the threshold inside the
        control period after (X0, t0): linear in the forces at its ends, integrated exactly
        with the old law. A switch on the control grid makes the stride map jump wherever the
        switch moves to the next grid point (on the planar robot, 3.5× the map's typical
        increment along a line of 0.2 mrad/s steps), which finite differences read as a
        wrong Jacobian. :meth:`run` keeps the sampled switch, as a controller would."""
        k = sw.swing_row
        a = float(np.clip((sw.switch_force - f0[k]) / (f1[k] - f0[k]), 0.0, 1.0)) if f1[k] != f0[k] else 1.0
        h = a * self.control_period
        if h <= 0:
            return X0.copy(), t0
        X = np.array(self.F_short(x0=X0, p=self._params(sw.stance, start, h))["xf"]).ravel()
        return X, t0 + h

    def pinned(self, X: np.ndarray) -> np.ndarray:
        ne, nt = self.ne, self.nt
        return np.concatenate([X[nt:ne], X[ne + nt: 2 * ne]])

    def run(self, x0: np.ndarray | None = None, steps: int = 100, disturbances: np.ndarray | None = None,
            keep_trajectories: bool = False, progress=None, time_limit: float | None = None) -> SimulationResult:
        """Start at x0 (default x*) in right stance as the left foot touches down. Samples:
        the state and COM velocity at mid left stance of every stride."""
        ne, nt = self.ne, self.nt
        X = self.initial_state(self.x_star if x0 is None else np.asarray(x0, dtype=float))
        sw = StanceSwitching.for_orbit(self.orbit, self.weight, self.contact.switch_force, self.min_hip_height)
        sw.deadline = deadline(time_limit)  # a walk that takes longer stops, unfinished
        t, samples, vcoms, max_pen, reason = 0.0, [], [], 0.0, "completed"
        log = PhaseLog(keep_trajectories)
        log.start(0.0, self.pinned(X), X[:nt])
        start = self.starts["R"]
        watch = TouchdownWatch(0.4 * sw.step_time, touchdown=self.pinned(X))  # the walk starts at a touchdown
        while sw.done < steps:
            try:
                out = np.array(self.F(x0=X, p=self._params(sw.stance, start))["xf"])
            except RuntimeError as err:  # CVODES gives up on a state that has blown up
                reason = f"fell: the integrator failed ({str(err).splitlines()[-1][-60:]})"
                break
            mon, vcom = (np.array(a) for a in self.monitor(out))
            max_pen = max(max_pen, float(mon[3].max()))
            grid_t = t + self.control_period * np.arange(1, out.shape[1] + 1)
            j, event = sw.scan(grid_t, mon[:2], mon[2], mon[4])
            self._watch(watch, sw, grid_t, mon, out, j)
            X, t = out[:, j].copy(), float(grid_t[j])
            k = sw.section_index(out[nt:ne, : j + 1])
            if k is not None:
                samples.append(self.pinned(out[:, k]))
                vcoms.append(vcom[:, k])
            log.extend(grid_t[: j + 1], [self.pinned(out[:, i]) for i in range(j + 1)], out[:nt, : j + 1].T)
            if event not in (None, "switch"):
                reason = event
                break
            if event == "switch":
                log.close(sw.stance)
                log.start(t, self.pinned(X), X[:nt])
                old, pre = sw.stance, watch.switch(t, self.pinned(X))
                dk = None
                if sw.switch(t) == "R" and disturbances is not None:
                    dk = disturbances[(sw.done - 1) // 2]
                    X[ne + nt: 2 * ne] += dk
                start = phase_start(self.switch_starts[old], pre, dk)
                if progress:
                    progress(sw.done)
        done = sw.done
        samples = np.array(samples).reshape(-1, 2 * self.n)
        dist = np.linalg.norm(samples - self.mid_state, axis=1)
        dv = np.array([np.linalg.norm(v - self.v_mid) for v in vcoms])
        # the compliant gait's own periodic orbit is not the rigid one: its convergence shows
        # in the stride-to-stride change of the samples
        change = np.linalg.norm(np.diff(samples, axis=0), axis=1)
        extras = {"max_penetration": max_pen, "stride_change": change}
        log.close(sw.stance, final=True)  # the phase in which the run ended
        return SimulationResult(done, reason != "completed", reason, samples, dist, dv, log.times, log.states,
                                log.stances, extras, log.bases)


class CompliantStrides:
    """ξ, [x] ↦ [next left touchdown on compliant ground, or None] in this process, the
    interface of bipedctl.sim.strides.ParallelStrides (one CVODES stride is ~0.6 s; the laws
    are rebuilt per ξ)."""

    def __init__(self, model: RobotModel, orbit: Orbit, layout: ControllerLayout, contact: ContactSpec) -> None:
        self.args, self.contact, self._key, self._sim = (model, orbit, layout), contact, None, None

    def __call__(self, xi: np.ndarray, states: list[np.ndarray]) -> list[np.ndarray | None]:
        key = np.asarray(xi).tobytes()
        if key != self._key:
            self._sim, self._key = CompliantSimulator(*self.args, np.asarray(xi, dtype=float), self.contact), key
        return [self._sim.next_touchdown(x) for x in states]

    def close(self) -> None:
        self._sim = None
