"""The hybrid walking model (1), (45): extended floating-base dynamics, right/left
pinned-stance dynamics in body-part coordinates, and the rigid impact maps.

Coordinates are named by body part, not by stance/swing: q (pinned, n DOF) is the
base rotations then the joints; the extended q_e prepends the base translations.
Stance "R" pins the right foot at the world origin (its translation components),
"L" the left foot. The Euler-Lagrange equations are formed in virtual-work (Kane)
form, ID(q, q̇, q̈) = Σ_links J_vᵀ m (a + g e_z) + J_ωᵀ (I ω̇ + ω × I ω), which equals
d/dt ∂T/∂q̇ − ∂T/∂q + ∂V/∂q at about half the expression size (no second derivative
of T); the same function gives M = ∂ID/∂q̈ and the bias h = ID(q, q̇, 0) = C q̇ + G.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import casadi as cs
import numpy as np

from bipedctl.config.loader import config_path, load_spec
from bipedctl.config.robot import RobotSpec
from bipedctl.model.kinematics import AXIS_INDEX, euler_zyx, link_poses

STANCES = ("R", "L")
FOOT_OF = {"R": "right", "L": "left"}
TORSO_ROLES = (("yaw", "z"), ("roll", "y"))  # base rotations the reports follow, by world axis
OTHER = {"R": "L", "L": "R"}


def load_robot(path: str | Path | None = None) -> RobotSpec:
    """The robot spec at ``path``; with none, the shipped default 3D biped."""
    return load_spec(RobotSpec, path or config_path("robots", "biped3d"))


def lagrangian_inverse_dynamics(T, V, q, qd, qdd) -> cs.SX:
    """ID = d/dt(∂T/∂q̇) − ∂T/∂q + ∂V/∂q (T quadratic in q̇, V independent of q̇)."""
    p = cs.gradient(T, qd)
    return cs.jtimes(p, q, qd) + cs.jtimes(p, qd, qdd) - cs.gradient(T, q) + cs.gradient(V, q)


def virtual_work_inverse_dynamics(spec: RobotSpec, coms, rotations, omegas, q, qd, qdd) -> cs.SX:
    """ID = Σ_i J_v,iᵀ m_i (a_i + g e_z) + J_ω,iᵀ (I_i ω̇_i + ω_i × I_i ω_i), I_i = R_i I_i,body R_iᵀ,
    from each link's world COM c_i(q), rotation R_i(q) and angular velocity ω_i(q, q̇)."""
    tau = cs.SX.zeros(q.shape[0])
    gz = cs.DM([0, 0, spec.gravity])
    for lk, c, R, w in zip(spec.links, coms, rotations, omegas, strict=True):
        v = cs.jtimes(c, q, qd)
        a = cs.jtimes(v, q, qd) + cs.jtimes(v, qd, qdd)
        wdot = cs.jtimes(w, q, qd) + cs.jtimes(w, qd, qdd)
        Iw = R @ cs.DM(lk.inertia) @ R.T
        tau += cs.jacobian(c, q).T @ (lk.mass * (a + gz))
        tau += cs.jacobian(w, qd).T @ (Iw @ wdot + cs.cross(w, Iw @ w))
    return tau


def _energies(spec: RobotSpec, qe, qde):
    poses = link_poses(spec, qe, qde)
    T = 0
    V = 0
    mtot = sum(lk.mass for lk in spec.links)
    com = cs.SX.zeros(3)
    for lk in spec.links:
        ps = poses[lk.name]
        v = cs.jtimes(ps.com, qe, qde)
        wb = ps.rotation.T @ ps.omega
        T += 0.5 * lk.mass * cs.dot(v, v) + 0.5 * cs.dot(wb, cs.DM(lk.inertia) @ wb)
        V += lk.mass * spec.gravity * ps.com[2]
        com += lk.mass * ps.com
    return T, V, com / mtot, poses


def _link_motion(spec: RobotSpec, poses):
    """Per link (in spec order): world COM, rotation and angular velocity."""
    return ([poses[lk.name].com for lk in spec.links], [poses[lk.name].rotation for lk in spec.links],
            [poses[lk.name].omega for lk in spec.links])


@dataclass(frozen=True)
class FloatingModel:
    """The extended (floating-base) model in q_e = (base translations, q); CasADi Functions."""

    mass_matrix: cs.Function  # q_e → M_e
    bias: cs.Function  # (q_e, q̇_e) → h_e
    energy: cs.Function  # (q_e, q̇_e) → (T, V)
    feet: cs.Function  # q_e → (p_right, p_left)
    foot_jacobians: cs.Function  # q_e → (J_right, J_left) = ∂p/∂q_e
    com: cs.Function  # q_e → p_com
    skeleton: cs.Function  # q_e → segments (3 × 2k, the stick figure's endpoints)

    def foot_jacobian(self, qe, stance: str):
        """∂p/∂q_e of the foot of ``stance`` ("R" or "L")."""
        return self.foot_jacobians(qe)[STANCES.index(stance)]


@dataclass(frozen=True)
class PinnedModel:
    """One stance phase's model (1): the stance foot pinned at the world origin, the state
    (q, q̇) in the pinned coordinates; CasADi Functions."""

    stance: str
    base: cs.Function  # (q, q̇) → (q_e, q̇_e): the floating-base state with this foot at 0
    inverse_dynamics: cs.Function  # (q, q̇, q̈) → τ = M q̈ + h
    mass_matrix: cs.Function  # q → M
    bias: cs.Function  # (q, q̇) → h = C q̇ + G
    energy: cs.Function  # (q, q̇) → (T, V)
    com: cs.Function  # (q, q̇) → (p, v)
    grf: cs.Function  # (q, q̇, q̈) → F, the ground reaction at the stance foot
    feet: cs.Function  # (q, q̇) → (p_right, p_left, v_right, v_left)
    swing_foot: cs.Function  # (q, q̇) → (p, v) of the other foot
    forward_dynamics: cs.Function  # (q, q̇, u) → q̈
    impact: cs.Function  # Δ ending this stance (45): (q, q̇⁻) → (q̇⁺, impulse, v_lifting_foot)
    # the other foot stopped too, by an impulse there with this foot pinned: (q, q̇) → (q̇⁺,
    # impulse). After the impact that starts this stance it completes the inelastic touchdown
    # of both feet (an M-orthogonal projection onto a subspace of the pinned velocities, so
    # the two in turn are the simultaneous one), for a trailing foot that cannot lift
    hold_other: cs.Function
    # double support with this foot and the other on the ground: (q, q̇, u) → (q̈, F at the
    # other foot); this foot's reaction is then grf(q, q̇, q̈) − F
    double_support: cs.Function


@dataclass
class RobotModel:
    """Symbolic model of one robot spec: the floating-base model, one pinned model per stance
    (``pinned(stance)``) and the global variables ψ(q)."""

    spec: RobotSpec
    floating: FloatingModel | None = None
    stances: dict[str, PinnedModel] = field(default_factory=dict)
    global_variables: cs.Function | None = None  # q → ψ, the absolute angles of spec links

    # ---- layout ---------------------------------------------------------
    @property
    def coordinates(self) -> list[str]:
        return self.spec.coordinates

    @property
    def n(self) -> int:
        """Pinned degrees of freedom (state dimension 2n)."""
        return len(self.spec.coordinates)

    @property
    def n_translation(self) -> int:
        return len(self.spec.base.translation)

    @property
    def n_ext(self) -> int:
        return self.n + self.n_translation

    @property
    def actuators(self) -> list[str]:
        return self.spec.actuators

    @cached_property
    def input_matrix(self) -> np.ndarray:
        """B in M q̈ + h = B u: selects the actuated joints."""
        B = np.zeros((self.n, len(self.actuators)))
        for j, a in enumerate(self.actuators):
            B[self.coordinates.index(a), j] = 1.0
        return B

    @property
    def total_mass(self) -> float:
        return float(sum(lk.mass for lk in self.spec.links))

    @property
    def weight(self) -> float:
        """m g [N]."""
        return self.total_mass * self.spec.gravity

    @property
    def global_variable_names(self) -> list[str]:
        return [g.name for g in self.spec.global_variables]

    def base_rotation_about(self, axis: str) -> int | None:
        """Index in q of the base rotation about the world axis ``axis`` (x, y, z; either
        sign), or None: with z up and walking along +y, "z" is the torso's yaw, "y" its roll."""
        for k, r in enumerate(self.spec.base.rotation):
            if abs(abs(r.axis[AXIS_INDEX[axis]]) - 1.0) < 1e-12:
                return k
        return None

    def heading_coordinate(self) -> int | None:
        """Index in q of the heading: the base's first rotation when it is about the vertical
        (Z-Y-X order), so that q_k ↦ q_k + δ rotates the whole robot about the world z axis.
        The dynamics, the guard and the impact maps do not change under that rotation."""
        return 0 if self.base_rotation_about("z") == 0 else None

    def heading_dependent_globals(self) -> list[str]:
        """The global variables a heading change moves: the absolute yaw angles (roll and pitch
        of Z-Y-X Euler angles do not depend on the heading)."""
        return [g.name for g in self.spec.global_variables if g.angle == "yaw"]

    def torso_angles(self) -> dict[str, int]:
        """{"torso_<role>": index in q} for the base rotations the spec has, found by axis
        (``TORSO_ROLES``: yaw about z, roll about y); the keys are the reports' field names."""
        found = {f"torso_{role}": self.base_rotation_about(axis) for role, axis in TORSO_ROLES}
        return {k: v for k, v in found.items() if v is not None}

    def index(self, names: list[str]) -> list[int]:
        return [self.coordinates.index(c) for c in names]

    def pinned(self, stance: str) -> PinnedModel:
        """The model of the stance phase with foot ``stance`` ("R" or "L") on the ground."""
        return self.stances[stance]


def _spatial(v: cs.MX, rows: list[int]) -> cs.MX:
    """A force or impulse on the base's translation rows as a 3-vector (zeros elsewhere)."""
    out = cs.MX.zeros(3)
    for i, r in enumerate(rows):
        out[r] = v[i]
    return out


def build_model(spec: RobotSpec) -> RobotModel:
    """Generate all symbolic functions of the hybrid model for ``spec``."""
    model = RobotModel(spec)
    n, nt = model.n, model.n_translation
    ne = n + nt
    ext: dict[str, cs.Function] = {}
    pin: dict[str, dict[str, cs.Function]] = {s: {} for s in STANCES}
    tr_rows = [AXIS_INDEX[a] for a in spec.base.translation]

    # -- extended (floating-base) dynamics M_e, h_e -----------------------
    qe, qde, qdde = cs.SX.sym("qe", ne), cs.SX.sym("qde", ne), cs.SX.sym("qdde", ne)
    Te, Ve, com_e, poses = _energies(spec, qe, qde)
    motion_e = _link_motion(spec, poses)
    ide = virtual_work_inverse_dynamics(spec, *motion_e, qe, qde, qdde)
    Me = cs.jacobian(ide, qdde)
    he = cs.substitute(ide, qdde, cs.SX.zeros(ne))
    ext["mass_matrix"] = cs.Function("mass_matrix_ext", [qe], [cs.cse(Me)], ["qe"], ["M"])
    ext["bias"] = cs.Function("bias_ext", [qe, qde], [cs.cse(he)], ["qe", "qde"], ["h"])
    ext["energy"] = cs.Function("energy_ext", [qe, qde], [Te, Ve], ["qe", "qde"], ["T", "V"])
    feet_e = {s: poses[spec.feet[FOOT_OF[s]].link] for s in STANCES}
    foot_pos_e = {
        s: feet_e[s].origin + feet_e[s].rotation @ cs.DM(spec.feet[FOOT_OF[s]].point)
        for s in STANCES
    }
    ext["feet"] = cs.Function(
        "feet_ext", [qe], [foot_pos_e["R"], foot_pos_e["L"]], ["qe"], ["p_right", "p_left"]
    )
    ext["foot_jacobians"] = cs.Function(
        "foot_jacobians_ext", [qe],
        [cs.jacobian(foot_pos_e["R"], qe), cs.jacobian(foot_pos_e["L"], qe)], ["qe"], ["J_right", "J_left"])
    ext["com"] = cs.Function("com_ext", [qe], [com_e], ["qe"], ["p_com"])
    # stick figure: parent → child joint per link, shank → foot point, and the base link
    # drawn from its origin through twice its COM offset (the torso's top)
    segs = []
    for lk in spec.links:
        ps = poses[lk.name]
        start = poses[lk.parent].origin if lk.parent else ps.origin
        end = ps.origin if lk.parent else ps.origin + 2 * (ps.com - ps.origin)
        segs += [start, end]
    for s in STANCES:
        segs += [feet_e[s].origin, foot_pos_e[s]]
    ext["skeleton"] = cs.Function("skeleton_ext", [qe], [cs.horzcat(*segs)], ["qe"], ["segments"])
    psi = []
    for g in spec.global_variables:
        psi.append(euler_zyx(poses[g.link].rotation)[("yaw", "roll", "pitch").index(g.angle)])
    q = cs.SX.sym("q", n)
    qd, qdd = cs.SX.sym("qd", n), cs.SX.sym("qdd", n)
    psi_q = cs.substitute(cs.vertcat(*psi), qe, cs.vertcat(cs.SX.zeros(nt), q)) if psi else cs.SX(0, 1)
    model.global_variables = cs.Function("global_variables", [q], [psi_q], ["q"], ["psi"])

    # -- pinned stance dynamics (foot s at the origin) -----------------------
    for s in STANCES:
        r = cs.substitute(foot_pos_e[s], qe, cs.vertcat(cs.SX.zeros(nt), q))
        qe_s = cs.vertcat(-r[tr_rows], q)  # base translation keeps the foot at 0
        qde_s = cs.jtimes(qe_s, q, qd)
        pin[s]["base"] = cs.Function(f"base_{s}", [q, qd], [qe_s, qde_s], ["q", "qd"], ["qe", "qde"])
        T, V, com, pr, pl = cs.substitute([Te, Ve, com_e, foot_pos_e["R"], foot_pos_e["L"]],
                                          [cs.vertcat(qe, qde)], [cs.vertcat(qe_s, qde_s)])
        nl = len(spec.links)
        moved = cs.substitute([*motion_e[0], *motion_e[1], *motion_e[2]],
                              [cs.vertcat(qe, qde)], [cs.vertcat(qe_s, qde_s)])
        ids = virtual_work_inverse_dynamics(spec, moved[:nl], moved[nl:2 * nl], moved[2 * nl:], q, qd, qdd)
        M = cs.jacobian(ids, qdd)
        h = cs.substitute(ids, qdd, cs.SX.zeros(n))
        pin[s]["inverse_dynamics"] = cs.Function(
            f"inverse_dynamics_{s}", [q, qd, qdd], [cs.cse(ids)], ["q", "qd", "qdd"], ["tau"])
        pin[s]["mass_matrix"] = cs.Function(f"mass_matrix_{s}", [q], [cs.cse(M)], ["q"], ["M"])
        pin[s]["bias"] = cs.Function(f"bias_{s}", [q, qd], [cs.cse(h)], ["q", "qd"], ["h"])
        pin[s]["energy"] = cs.Function(f"energy_{s}", [q, qd], [T, V], ["q", "qd"], ["T", "V"])
        vcom = cs.jtimes(com, q, qd)
        acom = cs.jtimes(vcom, q, qd) + cs.jtimes(vcom, qd, qdd)
        grf = model.total_mass * (acom + cs.DM([0, 0, spec.gravity]))
        pin[s]["com"] = cs.Function(f"com_{s}", [q, qd], [com, vcom], ["q", "qd"], ["p", "v"])
        pin[s]["grf"] = cs.Function(f"grf_{s}", [q, qd, qdd], [cs.cse(grf)], ["q", "qd", "qdd"], ["F"])
        pin[s]["feet"] = cs.Function(
            f"feet_{s}", [q, qd], [pr, pl, cs.jtimes(pr, q, qd), cs.jtimes(pl, q, qd)],
            ["q", "qd"], ["p_right", "p_left", "v_right", "v_left"])
        p_sw, v_sw = (pl, cs.jtimes(pl, q, qd)) if s == "R" else (pr, cs.jtimes(pr, q, qd))
        pin[s]["swing_foot"] = cs.Function(f"swing_foot_{s}", [q, qd], [p_sw, v_sw], ["q", "qd"], ["p", "v"])

    # -- forward dynamics and impacts through a linear solve (MX) -------------
    Bm = cs.DM(model.input_matrix)
    qm, qdm, um = cs.MX.sym("q", n), cs.MX.sym("qd", n), cs.MX.sym("u", len(spec.actuators))
    for s in STANCES:
        qddm = cs.solve(pin[s]["mass_matrix"](qm), Bm @ um - pin[s]["bias"](qm, qdm))
        pin[s]["forward_dynamics"] = cs.Function(
            f"forward_dynamics_{s}", [qm, qdm, um], [qddm], ["q", "qd", "u"], ["qdd"])
    Jfoot = {s: cs.Function(f"Jfoot_{s}", [qe], [cs.jacobian(foot_pos_e[s][tr_rows], qe)])
             for s in STANCES}
    for s in STANCES:  # impact ending stance s: the other foot strikes
        new = OTHER[s]
        qe_m, qde_m = pin[s]["base"](qm, qdm)
        Mem = ext["mass_matrix"](qe_m)
        J = Jfoot[new](qe_m)
        kkt = cs.vertcat(cs.horzcat(Mem, -J.T), cs.horzcat(J, cs.MX.zeros(nt, nt)))
        sol = cs.solve(kkt, cs.vertcat(Mem @ qde_m, cs.MX.zeros(nt)))
        qde_p = sol[:ne]
        impulse = cs.MX.zeros(3)
        for i, row in enumerate(tr_rows):
            impulse[row] = sol[ne + i]
        v_old = cs.jacobian(foot_pos_e[s], qe)
        v_old = cs.Function("v_old", [qe], [v_old])(qe_m) @ qde_p
        pin[s]["impact"] = cs.Function(
            f"impact_{s}{new}", [qm, qdm], [qde_p[nt:], impulse, v_old],
            ["q", "qd_minus"], ["qd_plus", "impulse", "v_lifting_foot"])
    for s in STANCES:  # the other foot held too: M q̈ + h = B u + J_oᵀ F, J_o q̈ + J̇_o q̇ = 0
        p_o, v_o = (v[tr_rows] for v in pin[s]["swing_foot"](qm, qdm))
        J_o = cs.jacobian(p_o, qm)
        Mm = pin[s]["mass_matrix"](qm)
        kkt = cs.vertcat(cs.horzcat(Mm, -J_o.T), cs.horzcat(J_o, cs.MX.zeros(nt, nt)))
        hold = cs.solve(kkt, cs.vertcat(Mm @ qdm, cs.MX.zeros(nt)))  # M(q̇⁺ − q̇) = J_oᵀ Λ, J_o q̇⁺ = 0
        pin[s]["hold_other"] = cs.Function(f"hold_other_{s}", [qm, qdm], [hold[:n], _spatial(hold[n:], tr_rows)],
                                           ["q", "qd"], ["qd_plus", "impulse"])
        sol = cs.solve(kkt, cs.vertcat(Bm @ um - pin[s]["bias"](qm, qdm), -cs.jtimes(v_o, qm, qdm)))
        pin[s]["double_support"] = cs.Function(
            f"double_support_{s}", [qm, qdm, um], [sol[:n], _spatial(sol[n:], tr_rows)],
            ["q", "qd", "u"], ["qdd", "F_other"])
    model.floating = FloatingModel(**ext)
    model.stances = {s: PinnedModel(stance=s, **pin[s]) for s in STANCES}
    return model
