"""Each leg's joints from the kinematic tree, never from their names.

A leg is the chain of joints from the root link (the torso) to a foot's link. At the zero
posture every link frame is aligned with the world (the schema has joint origins, no
rotations), so a joint's axis in the spec is its world axis there: with z up and walking
along +y, an axis along ±x is sagittal (pitch, knee), along ±y frontal (roll). The hip
pitch is a leg's first sagittal joint, the knee its second, the hip roll its first frontal
joint. The mirror partner of a leg joint is the joint at the same place in the other leg.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bipedctl.config.robot import RobotSpec

SAGITTAL = np.array([1.0, 0.0, 0.0])  # axis of pitch rotations (the walking plane is y–z)
FRONTAL = np.array([0.0, 1.0, 0.0])  # axis of roll rotations
_ALIGNED = 1 - 1e-9


@dataclass(frozen=True)
class Joint:
    name: str
    axis: np.ndarray  # world axis at the zero posture
    position: np.ndarray  # world position at the zero posture, torso origin at 0


@dataclass(frozen=True)
class Leg:
    side: str  # "right" or "left", as the spec's feet
    joints: tuple[Joint, ...]  # torso to foot
    foot: np.ndarray  # the foot point at the zero posture, torso origin at 0

    def about(self, axis: np.ndarray) -> list[Joint]:
        """The leg's joints whose axis is ± ``axis``, torso to foot."""
        return [j for j in self.joints if abs(float(j.axis @ axis)) > _ALIGNED]

    def _nth(self, axis: np.ndarray, k: int) -> Joint | None:
        found = self.about(axis)
        return found[k] if len(found) > k else None

    @property
    def hip_pitch(self) -> Joint | None:
        return self._nth(SAGITTAL, 0)

    @property
    def knee(self) -> Joint | None:
        return self._nth(SAGITTAL, 1)

    @property
    def hip_roll(self) -> Joint | None:
        return self._nth(FRONTAL, 0)

    @property
    def hip(self) -> np.ndarray:
        """The hip centre: the position of the leg's first joint."""
        return self.joints[0].position

    @property
    def length(self) -> float:
        """Hip centre to foot point at the zero posture (the straight leg)."""
        return float(np.linalg.norm(self.foot - self.hip))


def leg(spec: RobotSpec, side: str) -> Leg:
    """The leg ending at ``spec.feet[side]`` (ValueError if it has no joint)."""
    by_name = {lk.name: lk for lk in spec.links}
    chain, cur = [], by_name[spec.feet[side].link]
    while cur.parent is not None:
        chain.append(cur)
        cur = by_name[cur.parent]
    chain.reverse()
    joints, origin = [], np.zeros(3)
    for lk in chain:
        origin = origin + np.asarray(lk.origin, dtype=float)
        joints += [Joint(j.name, np.asarray(j.axis, dtype=float), origin.copy()) for j in lk.joints]
    if not joints:
        raise ValueError(f"the {side} foot's link {spec.feet[side].link!r} is not moved by any joint")
    return Leg(side, tuple(joints), origin + np.asarray(spec.feet[side].point, dtype=float))


def leg_angle_gradient(spec: RobotSpec, side: str) -> dict[str, float]:
    """∂θ/∂q at the zero posture of θ = atan2(Δy, Δz), Δ = hip − foot: the sagittal angle of
    the leg's foot-to-hip line, which grows as the hip passes over the stance foot.

    A rotation about a unit axis a through p moves a point r at a × (r − p). The base
    rotations turn the whole line; a leg joint turns the part of the leg below it."""
    lg = leg(spec, side)
    delta = lg.hip - lg.foot
    grad: dict[str, float] = {}

    def angle_rate(d_delta: np.ndarray) -> float:
        return float((delta[2] * d_delta[1] - delta[1] * d_delta[2]) / (delta[1] ** 2 + delta[2] ** 2))

    for r in spec.base.rotation:
        grad[r.name] = angle_rate(np.cross(np.asarray(r.axis, dtype=float), delta))
    for j in lg.joints:
        grad[j.name] = angle_rate(-np.cross(j.axis, lg.foot - j.position))
    return grad


def mirror_partners(spec: RobotSpec) -> dict[str, str]:
    """Coordinate → its mirror image's coordinate: base rotations and joints on neither leg
    are their own images; the k-th joint of the right leg pairs with the k-th of the left.
    The spec's ``mirror`` pairs override (both ways). ValueError if the legs differ in
    their number of joints and no override covers them."""
    right, left = leg(spec, "right"), leg(spec, "left")
    partner = {c: c for c in spec.coordinates}
    if len(right.joints) == len(left.joints):
        for a, b in zip(right.joints, left.joints, strict=True):
            partner[a.name], partner[b.name] = b.name, a.name
    elif not spec.mirror:
        raise ValueError(f"the legs have {len(right.joints)} and {len(left.joints)} joints: "
                         "give the robot a `mirror:` map of partner joints")
    for a, b in spec.mirror.items():
        partner[a], partner[b] = b, a
    return partner


def default_subsystems(spec: RobotSpec) -> dict[str, dict[str, list[str]]]:
    """One subsystem per leg; the base rotations and every joint on neither leg go with the
    right leg (the paper's human / prosthesis split with the right leg as the human's)."""
    right, left = ({j.name for j in leg(spec, s).joints} for s in ("right", "left"))
    actuated = set(spec.actuators)
    first = [c for c in spec.coordinates if c not in left]
    second = [c for c in spec.coordinates if c in left]
    return {f"{side}_leg": {"coordinates": coords, "actuators": [c for c in coords if c in actuated]}
            for side, coords in (("right", first), ("left", second))}


HUMAN_LEG, HUMAN_MGL = 0.9275, 75.0 * 9.81 * 0.9275  # the shipped biped's leg [m] and m g L [N m]
HUMAN_TIME = float(np.sqrt(HUMAN_LEG / 9.81))  # its √(L/g) [s]


@dataclass(frozen=True)
class RobotScale:
    """The robot's own units: leg length L, weight m g, time √(L/g). ``ratio(unit)`` is the
    factor that carries a value of the shipped human biped to this robot ("L": a length,
    "mgL": a torque, "t": a time, "v": a speed), so that defaults keep their dimensionless size."""

    leg_length: float
    gravity: float
    weight: float

    @classmethod
    def of(cls, spec: RobotSpec) -> RobotScale:
        return cls(leg(spec, "right").length, spec.gravity, sum(lk.mass for lk in spec.links) * spec.gravity)

    @property
    def time(self) -> float:
        return float(np.sqrt(self.leg_length / self.gravity))

    def ratio(self, unit: str) -> float:
        length, time = self.leg_length / HUMAN_LEG, self.time / HUMAN_TIME
        return {"L": length, "mgL": self.weight * self.leg_length / HUMAN_MGL, "t": time, "v": length / time}[unit]

    def exact_ratio(self, unit: str) -> float:
        """``ratio`` to 12 significant digits: exactly 1 for the human itself (its weight is a
        sum of link masses, 1 only up to rounding), so that values carried by it stay the
        human's to the last bit."""
        return float(f"{self.ratio(unit):.12g}")
