"""Robot spec: a kinematic tree of rigid links on a floating-base torso, point feet,
actuated joints, subsystems and their measured global variables (SI units)."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, field_validator

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]
Name = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Joint(Strict):
    """A revolute degree of freedom; several in one link make a compound joint (hip)."""

    name: Name
    axis: Vec3
    actuated: bool = True
    limits: tuple[float, float] | None = None
    effort: PositiveFloat | None = None  # the motor's torque limit [N m] (None: the gait's torque_limit)

    @field_validator("axis")
    @classmethod
    def _unit(cls, v: Vec3) -> Vec3:
        n = float(np.linalg.norm(v))
        if n < 1e-9:
            raise ValueError("joint axis must be nonzero")
        return tuple(float(a) / n for a in v)

    @field_validator("limits")
    @classmethod
    def _ordered(cls, v):
        if v is not None and not v[0] < v[1]:
            raise ValueError("limits must be [lower, upper] with lower < upper")
        return v


class BaseRotation(Strict):
    name: Name
    axis: Vec3

    _unit = field_validator("axis")(Joint._unit.__func__)


class FloatingBase(Strict):
    """Unactuated coordinates of the root link: world translations, then rotations
    applied in order (the 3D default is Z-Y-X: yaw, roll, pitch)."""

    translation: list[Literal["x", "y", "z"]]
    rotation: list[BaseRotation]


class Link(Strict):
    name: Name
    parent: Name | None = None
    origin: Vec3 = (0.0, 0.0, 0.0)  # joint position in the parent frame
    joints: list[Joint] = []
    mass: PositiveFloat
    com: Vec3  # in the link frame
    inertia: Mat3  # about the COM, in the link frame

    @field_validator("inertia")
    @classmethod
    def _physical(cls, v: Mat3) -> Mat3:
        inertia = np.array(v, dtype=float)
        if not np.allclose(inertia, inertia.T, atol=1e-12):
            raise ValueError("inertia must be symmetric")
        eig = np.linalg.eigvalsh(inertia)
        if eig[0] <= 0:
            raise ValueError("inertia must be positive definite")
        if eig[0] + eig[1] < eig[2] * (1 - 1e-9):
            raise ValueError("principal moments violate the triangle inequality")
        return v


class Foot(Strict):
    link: Name
    point: Vec3  # contact point in the link frame


class GlobalVariable(Strict):
    """An absolute angle of a link (Z-Y-X Euler angles of its world rotation),
    e.g. a thigh IMU's roll."""

    name: Name
    link: Name
    angle: Literal["yaw", "roll", "pitch"]


class Subsystem(Strict):
    coordinates: list[Name]
    actuators: list[Name]
    global_variables: list[Name] = []


def partition_errors(groups: dict[str, Subsystem], coords: list[str], actuated: set[str],
                     gv_names: list[str]) -> tuple[list[tuple[str, str]], dict[str, str], dict[str, str]]:
    """Errors of a grouping into subsystems (unknown names, a coordinate claimed twice, an
    actuator that is not an actuated joint of its own subsystem) as (key path, message),
    with the owner of each coordinate and the subsystem driving each actuator."""
    errs, owner, driver = [], {}, {}
    for sname, sub in groups.items():
        for k, c in enumerate(sub.coordinates):
            if c not in coords:
                errs.append((f"subsystems.{sname}.coordinates[{k}]", f"unknown coordinate {c!r}"))
            elif c in owner:
                errs.append((f"subsystems.{sname}.coordinates[{k}]",
                             f"coordinate {c!r} already belongs to subsystem {owner[c]!r}"))
            else:
                owner[c] = sname
        for k, a in enumerate(sub.actuators):
            if a not in coords:
                errs.append((f"subsystems.{sname}.actuators[{k}]", f"unknown joint {a!r}"))
            elif a not in actuated:
                errs.append((f"subsystems.{sname}.actuators[{k}]", f"joint {a!r} is not actuated"))
            elif a not in sub.coordinates:
                errs.append((f"subsystems.{sname}.actuators[{k}]",
                             f"actuator {a!r} is not one of this subsystem's coordinates"))
            else:
                driver[a] = sname
        for k, g in enumerate(sub.global_variables):
            if g not in gv_names:
                errs.append((f"subsystems.{sname}.global_variables[{k}]", f"unknown global variable {g!r}"))
    return errs, owner, driver


class RobotSpec(Strict):
    name: str
    description: str = ""
    source: str = ""
    gravity: PositiveFloat = 9.81
    base: FloatingBase
    links: list[Link] = Field(min_length=1)
    feet: dict[Literal["right", "left"], Foot]
    global_variables: list[GlobalVariable] = []
    subsystems: dict[Name, Subsystem]
    # mirror partners {joint: joint} where the legs' tree does not give them (legs of
    # different joint counts); by default the k-th joint of one leg mirrors the k-th of the other
    mirror: dict[Name, Name] = {}

    # ---- derived layout -------------------------------------------------
    def ordered_links(self) -> list[Link]:
        """Links parents-first (the spec's order need not be)."""
        by_name = {lk.name: lk for lk in self.links}
        done: list[Link] = []
        seen: set[str] = set()

        def visit(lk: Link) -> None:
            if lk.name in seen:
                return
            if lk.parent is not None:
                visit(by_name[lk.parent])
            seen.add(lk.name)
            done.append(lk)

        for lk in self.links:
            visit(lk)
        return done

    @property
    def joints(self) -> list[Joint]:
        return [j for lk in self.ordered_links() for j in lk.joints]

    @property
    def coordinates(self) -> list[str]:
        """Pinned (single-support) coordinates q: base rotations then joints."""
        return [r.name for r in self.base.rotation] + [j.name for j in self.joints]

    @property
    def actuators(self) -> list[str]:
        return [j.name for j in self.joints if j.actuated]

    # ---- cross-field rules ---------------------------------------------
    def semantic_errors(self) -> list[tuple[str, str]]:
        errs: list[tuple[str, str]] = []
        names = [lk.name for lk in self.links]
        by_name = {lk.name: lk for lk in self.links}
        for i, lk in enumerate(self.links):
            if names.count(lk.name) > 1:
                errs.append((f"links[{i}].name", f"duplicate link name {lk.name!r}"))
            if lk.parent is not None and lk.parent not in by_name:
                errs.append((f"links[{i}].parent", f"unknown parent link {lk.parent!r}"))
        roots = [i for i, lk in enumerate(self.links) if lk.parent is None]
        if len(roots) != 1:
            errs.append(("links", f"exactly one root link (parent: null) expected, found {len(roots)}"))
        else:
            if self.links[roots[0]].joints:
                errs.append((f"links[{roots[0]}].joints",
                             "the root link moves by the base coordinates; it has no joints"))
        if errs:
            return errs
        for i, lk in enumerate(self.links):  # cycles: walk to the root
            seen, cur = set(), lk
            while cur.parent is not None:
                if cur.name in seen:
                    return [(f"links[{i}].parent", f"cycle in the kinematic tree through {lk.name!r}")]
                seen.add(cur.name)
                cur = by_name[cur.parent]
        coords = [r.name for r in self.base.rotation] + [j.name for lk in self.links for j in lk.joints]
        dup = sorted({c for c in coords if coords.count(c) > 1})
        if dup:
            errs.append(("links", f"duplicate coordinate names {dup}"))
        for side, foot in self.feet.items():
            if foot.link not in by_name:
                errs.append((f"feet.{side}.link", f"unknown link {foot.link!r}"))
        if set(self.feet) != {"right", "left"}:
            errs.append(("feet", "both 'right' and 'left' feet are required"))
        for a, b in self.mirror.items():
            for name in (a, b):
                if name not in coords:
                    errs.append((f"mirror.{a}", f"unknown coordinate {name!r}"))
        gv_names = [g.name for g in self.global_variables]
        for i, g in enumerate(self.global_variables):
            if g.link not in by_name:
                errs.append((f"global_variables[{i}].link", f"unknown link {g.link!r}"))
        errs += self.plausibility_errors()
        actuated = {j.name for lk in self.links for j in lk.joints if j.actuated}
        sub_errs, owner, _ = partition_errors(self.subsystems, coords, actuated, gv_names)
        errs += sub_errs
        missing = [c for c in coords if c not in owner]
        if self.subsystems and missing:
            errs.append(("subsystems", f"coordinates owned by no subsystem: {missing}"))
        return errs

    def plausibility_errors(self) -> list[tuple[str, str]]:
        """Units the numbers cannot be in (SI expected): a length beyond 5 m (millimetres?),
        a link below 0.1% of the robot's mass (grams?), a radius of gyration beyond 5 m."""
        errs: list[tuple[str, str]] = []
        total = sum(lk.mass for lk in self.links)
        for i, lk in enumerate(self.links):
            for key, vec in (("origin", lk.origin), ("com", lk.com)):
                if float(np.linalg.norm(vec)) > 5.0:
                    errs.append((f"links[{i}].{key}", f"{float(np.linalg.norm(vec)):g} m from its frame: "
                                 "lengths are in metres"))
            if lk.mass < 1e-3 * total:
                errs.append((f"links[{i}].mass", f"{lk.mass:g} kg is {100 * lk.mass / total:.2g}% of the "
                             f"robot's {total:g} kg: masses are in kilograms"))
            gyration = float(np.sqrt(np.linalg.eigvalsh(np.array(lk.inertia, dtype=float))[-1] / lk.mass))
            if gyration > 5.0:
                errs.append((f"links[{i}].inertia", f"radius of gyration {gyration:g} m: inertias are in kg m²"))
        for side, foot in self.feet.items():
            if float(np.linalg.norm(foot.point)) > 5.0:
                errs.append((f"feet.{side}.point", "more than 5 m from its link's frame: lengths are in metres"))
        return errs


class ImportMap(Strict):
    """`bipedctl robot import --map`: what a URDF does not say."""

    name: str | None = None
    forward: Literal["+x", "+y"] = "+x"  # the URDF axis the robot walks along (REP 103: +x)
    feet: dict[Literal["right", "left"], Foot] | None = None  # links and points in the URDF's frames
    subsystems: dict[Name, Subsystem] | None = None  # default: one per leg, the torso with the right
    mirror: dict[Name, Name] = {}
    symmetrize: float = Field(0.01, ge=0)  # average mirror links that differ by less (relative); 0: never
