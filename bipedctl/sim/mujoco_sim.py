"""MuJoCo simulation: an independent physics engine and contact model (soft constraints at
sphere feet, solref/solimp) walking the project's nonlinear θ-based law.

The model is the spec exported as MJCF (:func:`bipedctl.model.mjcf.to_mjcf`); the law is
evaluated at the control rate on the body-part coordinates q (the torso angles come from
the free joint's quaternion, their rates from its body-frame angular velocity) and held
between updates. Stance switching, fall detection and the mid-left-stance samples are the
compliant simulator's (:mod:`bipedctl.sim.switching`). Nothing here uses the project's
dynamics: only its kinematics, to place the robot at the start and to report the COM.
"""

from __future__ import annotations

import casadi as cs
import numpy as np

from bipedctl.codegen import Buffered
from bipedctl.config.contact import MujocoContactSpec
from bipedctl.control.layout import ControllerLayout
from bipedctl.gait.orbit import Orbit
from bipedctl.model.mjcf import FOOT_GEOM, FOOT_GROUND, BaseMap, to_mjcf, uses_free_joint
from bipedctl.model.robot import OTHER, RobotModel
from bipedctl.model.units import in_robot_units
from bipedctl.sim.law import phase_start, stance_laws, switch_starts
from bipedctl.sim.rigid import SimulationResult, hip_height_limit
from bipedctl.sim.switching import (
    DIVERGED,
    HIP_TOO_LOW,
    PhaseLog,
    StanceSwitching,
    TouchdownWatch,
    deadline,
    rate_limit,
    section_state,
)


class MujocoMissing(RuntimeError):
    """The optional ``mujoco`` package is not installed."""


def import_mujoco():
    try:
        import mujoco
    except ImportError as exc:
        raise MujocoMissing("the MuJoCo simulator needs the optional extra: pip install 'bipedctl[mujoco]'") from exc
    return mujoco


class MujocoSimulator:
    """The closed loop in MuJoCo, N steps, disturbances at the L→R switches."""

    def __init__(self, model: RobotModel, orbit: Orbit, layout: ControllerLayout, xi: np.ndarray,
                 contact: MujocoContactSpec | None = None, min_hip_height: float | None = None,
                 laws: dict[str, cs.Function] | None = None, law_model: RobotModel | None = None,
                 uneven_ground: bool = False) -> None:
        mj = self.mujoco = import_mujoco()
        self.model, self.orbit = model, orbit
        self.contact = c = in_robot_units(contact or MujocoContactSpec(), model.spec)
        # uneven_ground: a plane per foot (run's ``ground``); the flat floor otherwise
        self.mj = mj.MjModel.from_xml_string(to_mjcf(model.spec, c, ground_per_foot=uneven_ground))
        self.data = mj.MjData(self.mj)
        self.n, self.nt, self.ne = model.n, model.n_translation, model.n_ext
        self.free = uses_free_joint(model.spec)
        self.base_map = BaseMap.of(model.spec) if self.free else None
        self._from_mujoco = Buffered(self.base_map.from_mujoco_function(self.n - 3)) if self.free else None
        laws, self.starts = stance_laws(model, orbit, layout, xi, c.torque_limit, laws, law_model)
        self.laws = {s: Buffered(f) for s, f in laws.items()}
        self.switch_starts = {s: Buffered(f) for s, f in switch_starts(model).items()}
        self.feet = [mj.mj_name2id(self.mj, mj.mjtObj.mjOBJ_GEOM, FOOT_GEOM[s]) for s in ("right", "left")]
        self.grounds = ([int(self.mj.body_mocapid[mj.mj_name2id(self.mj, mj.mjtObj.mjOBJ_BODY, FOOT_GROUND[s])])
                         for s in ("right", "left")] if uneven_ground else None)  # mocap indices
        self.substeps = max(1, round(c.control_period / c.timestep))
        self.control_period = self.substeps * self.mj.opt.timestep
        self.weight = model.weight
        self.min_hip_height = hip_height_limit(model, orbit) if min_hip_height is None else min_hip_height
        self.x_star = orbit.x_star
        self.mid_state = section_state(orbit)
        qe, qde = cs.MX.sym("qe", self.ne), cs.MX.sym("qde", self.ne)
        self._vcom = Buffered(cs.Function("vcom", [qe, qde], [cs.jtimes(model.floating.com(qe), qe, qde)]))
        self.v_mid = self._vcom(*self._extended_mid())[0]
        self._force = np.zeros(6)

    def _extended_mid(self):
        x = self.mid_state
        qe, qde = (np.array(a).ravel() for a in self.model.pinned("L").base(x[: self.n], x[self.n:]))
        return qe, qde

    # -- state maps -----------------------------------------------------------------------
    def set_extended(self, qe: np.ndarray, qde: np.ndarray) -> None:
        d = self.data
        if self.free:
            d.qpos[:], d.qvel[:] = self.base_map.to_mujoco(qe, qde, self.n - 3)
        else:
            d.qpos[:], d.qvel[:] = qe, qde
        self.mujoco.mj_forward(self.mj, d)

    def extended(self) -> tuple[np.ndarray, np.ndarray]:
        d = self.data
        if self.free:
            qe, qde = self._from_mujoco(d.qpos, d.qvel)
            return qe, qde
        return d.qpos.copy(), d.qvel.copy()

    def initial_state(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x0 on S_{R→L} (right foot point on the ground at the origin) in extended coordinates."""
        qe, qde = (np.array(a).ravel() for a in self.model.pinned("R").base(x0[: self.n], x0[self.n:]))
        return qe, qde

    def place(self, x0: np.ndarray) -> None:
        """Put the robot in pinned state x0 (right foot down) at the height where the left
        foot's sphere just touches the floor, the touchdown section's own condition (the foot
        point at ground level would start the sphere 0.1 mm deep at 0.5 m/s: a 11 kN spike)."""
        qe, qde = self.initial_state(x0)
        self.set_extended(qe, qde)
        qe = qe.copy()
        # 1 nm above the floor: the first step, not the placement, starts the contact
        qe[self.nt - 1] -= self.data.geom_xpos[self.feet[1]][2] - self.contact.foot_radius - 1e-9
        self.set_extended(qe, qde)

    def normal_forces(self) -> np.ndarray:
        """Normal contact force on the right and left foot [N]."""
        mj, d, out = self.mujoco, self.data, np.zeros(2)
        for i in range(d.ncon):
            con = d.contact[i]
            for k, g in enumerate(self.feet):
                if g in (con.geom1, con.geom2):
                    mj.mj_contactForce(self.mj, d, i, self._force)
                    out[k] += self._force[0]
        return out

    def foot_height(self, foot: int, levels: np.ndarray | None = None) -> float:
        """The lowest point of ``foot``'s sphere (0 right, 1 left) above its ground [m] at the
        current qpos (a step reports the geometry of the state it started from, so the
        kinematics are brought up to date first)."""
        self.mujoco.mj_kinematics(self.mj, self.data)
        level = 0.0 if levels is None else float(levels[foot])
        return float(self.data.geom_xpos[self.feet[foot]][2]) - self.contact.foot_radius - level

    # -- walking ----------------------------------------------------------------------------
    def _ground_levels(self, ground: np.ndarray | None) -> np.ndarray:
        """Each foot's ground height (right, left), both planes back at 0 for a new walk."""
        if ground is not None and self.grounds is None:
            raise ValueError("uneven ground needs the simulator built with uneven_ground=True")
        for g in self.grounds or ():
            self.data.mocap_pos[g][2] = 0.0
        return np.zeros(2)

    def _move_ground_once_lifted(self, levels: np.ndarray, foot: int, target: float) -> bool:
        """Move ``foot``'s plane to ``target`` once that foot is off the ground (unloaded, and
        3 mm above both its plane and the target: a plane raised to just under a foot that has
        only begun to lift would scuff it), so the next touchdown meets it; False while not."""
        if self.normal_forces()[foot] > 0:
            return False
        if self.data.geom_xpos[self.feet[foot]][2] - self.contact.foot_radius - max(levels[foot], target) < 0.003:
            return False
        self.data.mocap_pos[self.grounds[foot]][2] = levels[foot] = target
        return True

    def run(self, x0: np.ndarray | None = None, steps: int = 100, disturbances: np.ndarray | None = None,
            keep_trajectories: bool = False, progress=None, time_limit: float | None = None,
            ground: np.ndarray | None = None) -> SimulationResult:
        """Start at x0 (default x*) in right stance as the left foot touches down; samples the
        state and COM velocity at mid left stance of every stride. ``ground[k]`` is the height
        of the touchdown ending the k-th stance after the first switch above that stance
        foot's ground (the rigid simulator's convention; default flat): the swinging foot's
        plane moves there once the foot has left the ground."""
        mj, d, n, nt = self.mujoco, self.data, self.n, self.nt
        levels = self._ground_levels(ground)
        moving: tuple[int, float] | None = None  # (foot, its ground's next height) until moved
        self.place(self.x_star if x0 is None else np.asarray(x0, dtype=float))
        sw = StanceSwitching.for_orbit(self.orbit, self.weight, self.contact.switch_force, self.min_hip_height)
        sw.deadline = deadline(time_limit)  # a walk that takes longer stops, unfinished
        log = PhaseLog(keep_trajectories)
        qe, qde = self.extended()
        x = np.concatenate([qe[nt:], qde[nt:]])
        log.start(0.0, x, qe[:nt])
        samples, vcoms, max_pen, reason, t = [], [], 0.0, "completed", 0.0
        start = self.starts["R"]
        watch = TouchdownWatch(0.4 * sw.step_time, touchdown=x)  # the walk starts at a touchdown
        while sw.done < steps:
            d.ctrl[:] = self.laws[sw.stance](x, start)[0]
            mj.mj_step(self.mj, d, self.substeps)
            t += self.control_period
            qe, qde = self.extended()
            if not (np.all(np.isfinite(qe)) and np.all(np.isfinite(qde))):
                reason = "fell: the simulation diverged"
                break
            x = np.concatenate([qe[nt:], qde[nt:]])
            if d.ncon:
                max_pen = max(max_pen, float(-min(0.0, d.contact.dist.min())))
            if moving is not None and self._move_ground_once_lifted(levels, *moving):
                moving = None
            stance_ground = levels[0 if sw.stance == "R" else 1]
            watch.see(t, self.foot_height(sw.swing_row, levels), x)
            _, event = sw.scan(np.array([t]), self.normal_forces()[:, None], np.array([qe[nt - 1] - stance_ground]),
                               np.abs(qde[nt:]).max(keepdims=True))
            if sw.section_index(x[:n, None]) is not None:
                samples.append(x)
                vcoms.append(self._vcom(qe, qde)[0])
            log.extend([t], [x], [qe[:nt]])
            if event not in (None, "switch"):
                reason = event
                break
            if event == "switch":
                log.close(sw.stance)
                log.start(t, x, qe[:nt])
                pre = watch.switch(t, x)
                new = sw.switch(t)
                if ground is not None and sw.done - 1 < len(ground):  # the lifting foot's next ground
                    stance_foot = 0 if new == "R" else 1
                    moving = (1 - stance_foot, levels[stance_foot] + float(ground[sw.done - 1]))
                dk = disturbances[(sw.done - 1) // 2] if new == "R" and disturbances is not None else None
                if dk is not None:
                    qde = qde.copy()
                    qde[nt:] += dk
                    self.set_extended(qe, qde)
                    x = np.concatenate([qe[nt:], qde[nt:]])
                start = phase_start(self.switch_starts[OTHER[new]], pre, dk)
                if progress:
                    progress(sw.done)
        log.close(sw.stance, final=True)
        samples = np.array(samples).reshape(-1, 2 * n)
        dist = np.linalg.norm(samples - self.mid_state, axis=1)
        dv = np.array([np.linalg.norm(v - self.v_mid) for v in vcoms])
        change = np.linalg.norm(np.diff(samples, axis=0), axis=1)
        extras = {"max_penetration": max_pen, "stride_change": change, "switch_times": np.array(sw.history)}
        return SimulationResult(sw.done, reason != "completed", reason, samples, dist, dv, log.times, log.states,
                                log.stances, extras, log.bases)


class Fell(RuntimeError):
    """A stride of the return map did not complete (the robot fell)."""


class MujocoStrideMap:
    """The return map of the MuJoCo closed loop on its own touchdown section, for finite
    differences: x⁻ (pinned, the right foot down, the left foot's sphere just touching the
    floor) ↦ the state at the next such touchdown.

    To make the map continuous in x, the law is evaluated at every physics step, a stance
    switch happens inside the step where the swing foot's force crosses the threshold (the
    control of that step blends the two laws by the fraction of the step after the
    crossing, found by interpolating the force), and the section crossing is interpolated.
    What stays discrete is MuJoCo's own time stepping (a contact starts at a step)."""

    def __init__(self, sim: MujocoSimulator) -> None:
        self.sim = sim
        mj = sim.mujoco
        self.radius = float(sim.mj.geom_size[sim.feet[0]][0])
        self.dt = float(sim.mj.opt.timestep)
        self.threshold = sim.contact.switch_force * sim.weight
        self.T = sim.orbit.T
        self.max_rate = rate_limit(sim.orbit)
        self._mj = mj

    def stride(self, x: np.ndarray, max_time: float | None = None) -> np.ndarray:
        sim, mj, d, nt = self.sim, self._mj, self.sim.data, self.sim.nt
        sim.place(x)
        stance, t, t_switch, switches = "R", 0.0, -np.inf, 0  # the left foot touches down at t = 0
        max_time = max_time or 3 * self.T
        qe, qde = sim.extended()
        xk = np.concatenate([qe[nt:], qde[nt:]])
        forces, height, x_prev = np.zeros(2), np.inf, xk
        start = sim.starts["R"]
        watch = TouchdownWatch(0.4 * self.T, touchdown=xk)
        # MuJoCo's step reports the contact forces and geometry of the state it starts from:
        # a threshold crossing seen in the step from x_k is switched inside that step (one
        # step late, consistently), and a section crossing lies between x_{k-1} and x_k
        while t < max_time:
            u = sim.laws[stance](xk, start)[0]
            saved = (d.qpos.copy(), d.qvel.copy(), d.qacc_warmstart.copy(), d.time)
            d.ctrl[:] = u
            mj.mj_step(sim.mj, d)
            new_forces = sim.normal_forces()
            k = 1 if stance == "R" else 0  # the swing foot
            if t - t_switch > 0.4 * self.T and new_forces[k] > self.threshold >= forces[k]:
                alpha = (new_forces[k] - self.threshold) / (new_forces[k] - forces[k])
                other = "L" if stance == "R" else "R"
                t_switch = t + (1 - alpha) * self.dt  # the new phase starts inside this step
                start = phase_start(sim.switch_starts[stance], watch.switch(t_switch, xk))
                d.qpos[:], d.qvel[:], d.qacc_warmstart[:], d.time = saved
                d.ctrl[:] = (1 - alpha) * u + alpha * sim.laws[other](xk, start)[0]
                mj.mj_step(sim.mj, d)
                new_forces = sim.normal_forces()
                stance, switches = other, switches + 1
            t += self.dt
            qe, qde = sim.extended()
            rate = np.abs(qde[nt:]).max()
            if not np.isfinite(rate) or rate > self.max_rate:
                raise Fell(DIVERGED)
            if qe[nt - 1] < sim.min_hip_height:
                raise Fell(HIP_TOO_LOW)
            x_new = np.concatenate([qe[nt:], qde[nt:]])
            new_height = d.geom_xpos[sim.feet[1]][2] - self.radius  # of x_k
            watch.see(t, sim.foot_height(1 if stance == "R" else 0), x_new)  # of x_new
            if switches >= 2 and new_height <= 0 < height:
                beta = height / (height - new_height)
                return x_prev + beta * (xk - x_prev)
            x_prev, xk, forces, height = xk, x_new, new_forces, new_height
        raise Fell("no touchdown within the time limit")
