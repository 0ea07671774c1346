"""MJCF export: the robot spec as a MuJoCo model (floor, foot spheres, one motor per actuator).

The inertial data and joint axes are the spec's, so MuJoCo's mass matrix is the project's
M_e in MuJoCo's velocity coordinates. A 3D base (three translations, three rotations about
coordinate axes) becomes a free joint, the field's usual floating base; its quaternion and
body-frame angular velocity map to the spec's base angles and rates through
:class:`BaseMap`. Any other base (e.g. the planar y–z–pitch one) becomes slide and hinge
joints in the root body, in the spec's order, so that qpos is q_e itself. Several joints in
one body compose in MJCF in the order written, as the spec's compound joints do.
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import casadi as cs
import numpy as np
from scipy.spatial.transform import Rotation

from bipedctl.config.contact import MujocoContactSpec
from bipedctl.config.robot import RobotSpec
from bipedctl.model.kinematics import AXIS_INDEX, axis_rotation
from bipedctl.model.units import in_robot_units

FOOT_GEOM = {"right": "right_foot", "left": "left_foot"}
# uneven ground (to_mjcf's ground_per_foot): one plane per foot, each foot colliding with its
# own only (the collision bits below), each in a mocap body of the same name so that it can
# move while its foot swings (a world geom's pose is computed once, at load)
FOOT_GROUND = {"right": "right_ground", "left": "left_ground"}
_FOOT_BIT = {"right": 1, "left": 2}


def _vec(v) -> str:
    return " ".join(f"{float(a):.10g}" for a in v)


def _axis_letter(axis) -> tuple[str, float] | None:
    """('X'|'Y'|'Z', sign) for a coordinate axis, None otherwise."""
    a = np.asarray(axis, dtype=float)
    i = int(np.argmax(np.abs(a)))
    if abs(abs(a[i]) - 1) > 1e-12 or np.sum(np.abs(a) > 1e-12) != 1:
        return None
    return "XYZ"[i], float(np.sign(a[i]))


def uses_free_joint(spec: RobotSpec) -> bool:
    """A 3D floating base whose rotations are about three distinct coordinate axes."""
    letters = [_axis_letter(r.axis) for r in spec.base.rotation]
    return (len(spec.base.translation) == 3 and len(letters) == 3 and None not in letters
            and len({s[0] for s in letters}) == 3)


@dataclass(frozen=True)
class BaseMap:
    """The spec's base coordinates ↔ MuJoCo's free joint.

    R = R_{a1}(q1) R_{a2}(q2) R_{a3}(q3) (intrinsic rotations about ±coordinate axes);
    MuJoCo's free-joint velocity is (world linear velocity of the body origin, body-frame
    angular velocity ω_b), and ω_b = E(q) q̇_rot with E's columns
    (R_{a2}R_{a3})ᵀ a1, R_{a3}ᵀ a2, a3."""

    sequence: str  # e.g. "ZYX"
    signs: np.ndarray
    axes: np.ndarray  # (3, 3) rotation axes, rows
    translation_rows: tuple[int, ...]

    @classmethod
    def of(cls, spec: RobotSpec) -> BaseMap:
        letters = [_axis_letter(r.axis) for r in spec.base.rotation]
        return cls("".join(s[0] for s in letters), np.array([s[1] for s in letters]),
                   np.array([r.axis for r in spec.base.rotation], dtype=float),
                   tuple(AXIS_INDEX[a] for a in spec.base.translation))

    def _rate_matrix(self, angles: np.ndarray) -> np.ndarray:
        R = [Rotation.from_rotvec(a * t).as_matrix() for a, t in zip(self.axes, angles, strict=True)]
        return np.column_stack([(R[1] @ R[2]).T @ self.axes[0], R[2].T @ self.axes[1], self.axes[2]])

    def to_mujoco(self, qe: np.ndarray, qde: np.ndarray, n_joints: int) -> tuple[np.ndarray, np.ndarray]:
        pos = np.zeros(3)
        pos[list(self.translation_rows)] = qe[:3]
        angles, rates = qe[3:6], qde[3:6]
        quat = Rotation.from_euler(self.sequence, self.signs * angles).as_quat()  # x, y, z, w
        vel = np.zeros(3)
        vel[list(self.translation_rows)] = qde[:3]
        qpos = np.concatenate([pos, quat[[3, 0, 1, 2]], qe[6:6 + n_joints]])
        qvel = np.concatenate([vel, self._rate_matrix(angles) @ rates, qde[6:6 + n_joints]])
        return qpos, qvel

    def from_mujoco(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rows = list(self.translation_rows)
        quat = qpos[3:7]
        angles = self.signs * Rotation.from_quat(quat[[1, 2, 3, 0]]).as_euler(self.sequence)
        rates = np.linalg.solve(self._rate_matrix(angles), qvel[3:6])
        return (np.concatenate([qpos[:3][rows], angles, qpos[7:]]),
                np.concatenate([qvel[:3][rows], rates, qvel[6:]]))

    def from_mujoco_function(self, n_joints: int) -> cs.Function:
        """``from_mujoco`` as one CasADi function (qpos, qvel) → (q_e, q̇_e), for hot loops:
        for distinct axes (i, j, k) with parity ε, R = R_i(φ1) R_j(φ2) R_k(φ3) gives
        φ2 = asin(ε R_ik), φ1 = atan2(−ε R_jk, R_kk), φ3 = atan2(−ε R_ij, R_ii)."""
        qpos, qvel = cs.SX.sym("qpos", 7 + n_joints), cs.SX.sym("qvel", 6 + n_joints)
        w, x, y, z = (qpos[3 + k] for k in range(4))
        R = cs.vertcat(cs.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
                       cs.horzcat(2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
                       cs.horzcat(2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))
        i, j, k = ("XYZ".index(a) for a in self.sequence)
        eps = 1.0 if (j - i) % 3 == 1 else -1.0
        phi = cs.vertcat(cs.atan2(-eps * R[j, k], R[k, k]), cs.asin(eps * R[i, k]), cs.atan2(-eps * R[i, j], R[i, i]))
        angles = cs.DM(self.signs) * phi
        rot = [axis_rotation(a, t) for a, t in zip(self.axes, cs.vertsplit(angles), strict=True)]
        E = cs.horzcat((rot[1] @ rot[2]).T @ cs.DM(self.axes[0]), rot[2].T @ cs.DM(self.axes[1]), cs.DM(self.axes[2]))
        rows = list(self.translation_rows)
        qe = cs.vertcat(qpos[rows], angles, qpos[7:])
        qde = cs.vertcat(qvel[rows], cs.solve(E, qvel[3:6]), qvel[6:])
        return cs.Function("from_mujoco", [qpos, qvel], [qe, qde])

    def velocity_map(self, angles: np.ndarray) -> np.ndarray:
        """T with qvel = T q̇_e (so M_e = Tᵀ M_mujoco T)."""
        n = 6
        T = np.zeros((n, n))
        for k, r in enumerate(self.translation_rows):
            T[r, k] = 1.0
        T[3:6, 3:6] = self._rate_matrix(angles)
        return T


def _inertial(mass: float, com, inertia) -> str:
    I = np.asarray(inertia, dtype=float)  # noqa: E741
    full = _vec([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])
    return f'<inertial pos="{_vec(com)}" mass="{mass:.10g}" fullinertia="{full}"/>'


def _foot_center(point, radius: float) -> np.ndarray:
    """The sphere's centre: ``radius`` from the foot point towards the link origin, so that
    the sphere's lowest point is the foot point when the link is vertical."""
    p = np.asarray(point, dtype=float)
    return p - radius * p / np.linalg.norm(p)


def _grounds(c: MujocoContactSpec, solref: str, solimp: str, per_foot: bool) -> list[str]:
    """The floor, or a plane per foot, each in its mocap body (FOOT_GROUND)."""
    def plane(name: str, bit: int) -> str:
        return (f'<geom name="{name}" type="plane" size="0 0 1" contype="0" conaffinity="{bit}" '
                f'friction="{c.friction:.10g} 0.005 0.0001" solref="{solref}" solimp="{solimp}" condim="3"/>')
    if not per_foot:
        return [f"    {plane('floor', 1)}"]
    return [f'    <body name="{FOOT_GROUND[f]}" mocap="true">{plane(FOOT_GROUND[f], _FOOT_BIT[f])}</body>'
            for f in ("right", "left")]


def to_mjcf(spec: RobotSpec, contact: MujocoContactSpec | None = None, ground_per_foot: bool = False) -> str:
    """The robot on a floor as an MJCF document; ``ground_per_foot``: a plane per foot
    instead of one floor (FOOT_GROUND), for ground that is not flat (MujocoSimulator)."""
    c = in_robot_units(contact or MujocoContactSpec(), spec)
    free = uses_free_joint(spec)
    feet_on = {f.link: (side, f.point) for side, f in spec.feet.items()}
    children: dict[str | None, list] = {}
    for lk in spec.ordered_links():
        children.setdefault(lk.parent, []).append(lk)
    solref = f"{c.time_constant:.10g} {c.damping_ratio:.10g}"
    solimp = _vec(c.solimp)

    def body(lk, depth: int) -> list[str]:
        pad = "  " * depth
        out = [f'{pad}<body name={quoteattr(lk.name)} pos="{_vec(lk.origin)}">',
               f"{pad}  {_inertial(lk.mass, lk.com, lk.inertia)}"]
        if lk.parent is None:
            if free:
                out.append(f'{pad}  <freejoint name="base"/>')
            else:
                for ax in spec.base.translation:
                    axis = np.eye(3)[AXIS_INDEX[ax]]
                    out.append(f'{pad}  <joint name="base_{ax}" type="slide" axis="{_vec(axis)}"/>')
                for r in spec.base.rotation:
                    out.append(f'{pad}  <joint name={quoteattr(r.name)} type="hinge" axis="{_vec(r.axis)}"/>')
        for j in lk.joints:
            out.append(f'{pad}  <joint name={quoteattr(j.name)} type="hinge" axis="{_vec(j.axis)}"/>')
        if lk.name in feet_on:
            side, point = feet_on[lk.name]
            out.append(f'{pad}  <geom name="{FOOT_GEOM[side]}" type="sphere" size="{c.foot_radius:.10g}" '
                       f'pos="{_vec(_foot_center(point, c.foot_radius))}" friction="{c.friction:.10g} 0.005 0.0001" '
                       f'solref="{solref}" solimp="{solimp}" condim="3" '
                       f'contype="{_FOOT_BIT[side] if ground_per_foot else 1}" conaffinity="0"/>')
        for ch in children.get(lk.name, []):
            out += body(ch, depth + 1)
        out.append(f"{pad}</body>")
        return out

    root = children[None][0]
    motors = "\n".join(f'    <motor name={quoteattr(a)} joint={quoteattr(a)} gear="1"/>' for a in spec.actuators)
    lines = [
        f"<mujoco model={quoteattr(spec.name)}>",
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{c.timestep:.10g}" gravity="0 0 {-spec.gravity:.10g}" integrator="{c.integrator}" '
        f'cone="{c.cone}"/>',
        "  <default><geom contype=\"0\" conaffinity=\"0\"/></default>",
        "  <worldbody>",
        *_grounds(c, solref, solimp, ground_per_foot),
        *body(root, 2),
        "  </worldbody>",
        "  <actuator>",
        motors,
        "  </actuator>",
        "</mujoco>",
        "",
    ]
    return "\n".join(lines)  # only the feet collide, and only with the floor
