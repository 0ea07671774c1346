"""URDF import: a robot spec (as YAML-ready data) from a URDF's tree and inertial data.

The spec has no link rotations: at the zero posture every link frame is aligned with the
world (z up, walking along +y, the robot's right at +x). A URDF's frames may be rotated
(joint origins with rpy, rotated inertial frames, REP 103's x-forward): each link is
re-expressed in a world-aligned frame at the same origin, R_link = R_parent R_rpy, so that
positions, axes and inertias become R p, R a and R I Rᵀ. That leaves the kinematics and the
dynamics unchanged.

* Fixed joints merge the child into its parent (mass, COM and the parallel-axis inertia).
* A massless link carrying a revolute joint folds into its child as a compound joint when
  the two joints share an origin (the exported hips' helper links).
* The root is the floating base (translation x, y, z; rotations yaw, roll, pitch); a
  massless "world" root fixed or floating to one body is skipped.
* The feet are the two lowest leaf frames at the zero posture unless the map names them.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

FORWARD = {"+x": Rotation.from_euler("z", 90, degrees=True), "+y": Rotation.identity()}


class ImportProblem(ValueError):
    """The URDF cannot become a spec (the message says what to add to the map file)."""


@dataclass
class _Body:
    name: str
    mass: float
    com: np.ndarray  # world-aligned, from the link origin
    inertia: np.ndarray  # about the COM, world-aligned
    parent: str | None = None
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))  # in the parent's aligned frame
    joints: list[dict] = field(default_factory=list)
    frame: np.ndarray = field(default_factory=lambda: np.zeros(3))  # origin at the zero posture (world)


def _floats(text: str | None, default: str) -> np.ndarray:
    return np.array([float(v) for v in (text or default).split()])


def _origin(el) -> tuple[np.ndarray, Rotation]:
    o = el.find("origin") if el is not None else None
    if o is None:
        return np.zeros(3), Rotation.identity()
    return _floats(o.get("xyz"), "0 0 0"), Rotation.from_euler("xyz", _floats(o.get("rpy"), "0 0 0"))


def _inertial(link, R: Rotation) -> tuple[float, np.ndarray, np.ndarray]:
    el = link.find("inertial")
    if el is None or el.find("mass") is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    mass = float(el.find("mass").get("value"))
    xyz, rpy = _origin(el)
    i = el.find("inertia")
    g = {k: float(i.get(k, 0.0)) if i is not None else 0.0 for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]], [g["ixz"], g["iyz"], g["izz"]]])
    Rc = (R * rpy).as_matrix()
    return mass, R.apply(xyz), Rc @ inertia @ Rc.T


def _merge(into: _Body, body: _Body, offset: np.ndarray) -> None:
    """Add ``body`` (its frame at ``offset`` in ``into``'s aligned frame) to ``into``."""
    m = into.mass + body.mass
    if m <= 0:
        return
    c_b = offset + body.com
    com = (into.mass * into.com + body.mass * c_b) / m

    def shifted(I, mass, c):  # parallel axis: about ``com``
        d = c - com
        return I + mass * (d @ d * np.eye(3) - np.outer(d, d))

    into.inertia = shifted(into.inertia, into.mass, into.com) + shifted(body.inertia, body.mass, c_b)
    into.mass, into.com = m, com


@dataclass
class Imported:
    spec: dict  # RobotSpec data
    notes: list[str]  # what was merged, folded, averaged or assumed


def import_urdf(text: str, forward: str = "+x", feet: dict | None = None, name: str | None = None,
                symmetrize: float = 0.01) -> Imported:
    """The spec of a URDF. ``forward``: the URDF axis the robot walks along ("+x", REP 103, or
    "+y", the spec's own, as `robot export-urdf` writes). ``feet``: {side: {link, point}} in the
    URDF's link frames. Mirror-paired leg links whose data agree to ``symmetrize`` (relative) are
    replaced by their mirrored average, so that a symmetric gait exists."""
    try:
        root_el = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ImportProblem(f"not XML: {exc}") from None
    links = {lk.get("name"): lk for lk in root_el.findall("link")}
    joints = root_el.findall("joint")
    children: dict[str, list] = {n: [] for n in links}
    is_child = set()
    for j in joints:
        p, c = j.find("parent").get("link"), j.find("child").get("link")
        if p not in links or c not in links:
            raise ImportProblem(f"joint {j.get('name')!r} connects unknown links {p!r} → {c!r}")
        children[p].append(j)
        is_child.add(c)
    roots = [n for n in links if n not in is_child]
    if len(roots) != 1:
        raise ImportProblem(f"one root link expected, found {roots}")
    notes: list[str] = []
    root, R0 = roots[0], FORWARD[forward]
    if _inertial(links[root], R0)[0] == 0 and len(children[root]) == 1 \
            and children[root][0].get("type") in ("fixed", "floating"):
        j = children[root][0]
        notes.append(f"root {root!r} is a massless world frame: {j.find('child').get('link')!r} is the floating base")
        root = j.find("child").get("link")
    bodies: dict[str, _Body] = {}
    owner: dict[str, tuple[str, np.ndarray]] = {}  # URDF link -> (spec body, its frame in the body's frame)

    def visit(name: str, R: Rotation, parent: str | None, offset: np.ndarray, world: np.ndarray,
              via: dict | None) -> None:
        mass, com, inertia = _inertial(links[name], R)
        body = _Body(name, mass, com, inertia)
        if via is None and parent is not None:  # fixed joint: merged into the parent body
            host, at = owner[parent]
            _merge(bodies[host], body, at + offset)
            owner[name] = (host, at + offset)
            notes.append(f"fixed joint: link {name!r} merged into {host!r}")
        else:
            body.parent = owner[parent][0] if parent else None
            body.origin = (owner[parent][1] + offset) if parent else np.zeros(3)
            body.frame = world
            body.joints = [via] if via else []
            bodies[name] = body
            owner[name] = (name, np.zeros(3))
        for j in children[name]:
            xyz, rpy = _origin(j)
            kind = j.get("type")
            Rc = R * rpy
            child = j.find("child").get("link")
            if kind in ("revolute", "continuous"):
                axis = Rc.apply(_floats(j.find("axis").get("xyz") if j.find("axis") is not None else None, "1 0 0"))
                lim = j.find("limit")
                spec_joint = {"name": j.get("name"), "axis": [float(a) for a in axis / np.linalg.norm(axis)]}
                if kind == "revolute" and lim is not None and lim.get("lower") is not None:
                    spec_joint["limits"] = [float(lim.get("lower")), float(lim.get("upper"))]
                if lim is not None and lim.get("effort") is not None:
                    spec_joint["effort"] = float(lim.get("effort"))
                visit(child, Rc, name, R.apply(xyz), world + R.apply(xyz), spec_joint)
            elif kind == "fixed":
                visit(child, Rc, name, R.apply(xyz), world + R.apply(xyz), None)
            else:
                raise ImportProblem(f"joint {j.get('name')!r} is {kind!r}: only revolute, continuous and fixed "
                                    "joints below the floating base are supported")

    visit(root, R0, None, np.zeros(3), np.zeros(3), None)
    _fold_massless(bodies, notes)
    foot_spec = _feet(bodies, owner, links, children, feet, R0, notes)
    spec = _spec(bodies, root, foot_spec, name or root_el.get("name", "robot"))
    if symmetrize:
        _symmetrize(spec, symmetrize, notes)
    return Imported(spec, notes)


def _fold_massless(bodies: dict[str, _Body], notes: list[str]) -> None:
    for name in list(bodies):
        b = bodies[name]
        if b.mass > 0 or b.parent is None:
            continue
        kids = [c for c in bodies.values() if c.parent == name]
        if len(kids) != 1 or np.linalg.norm(kids[0].origin) > 1e-12:
            raise ImportProblem(f"link {name!r} has no mass and its joints do not share an origin with one "
                                "child's: give it a mass in the URDF")
        kid = kids[0]
        kid.joints = b.joints + kid.joints
        kid.origin, kid.parent = b.origin, b.parent
        del bodies[name]
        notes.append(f"massless link {name!r} folded: {', '.join(j['name'] for j in kid.joints)} "
                     f"form a compound joint of {kid.name!r}")


def _feet(bodies, owner, links, children, given, R0: Rotation, notes) -> dict:
    """{side: {link, point}} in spec bodies; given in URDF frames, or the two lowest leaves."""
    if given:
        out = {}
        for side, f in given.items():
            if f["link"] not in owner:
                raise ImportProblem(f"feet.{side}.link {f['link']!r} is not a link of the URDF")
            host, at = owner[f["link"]]
            out[side] = {"link": host, "point": list(at + R0.apply(np.asarray(f.get("point", [0, 0, 0]), float)))}
        return out
    leaves = [n for n in owner if not children[n]]
    world = {}
    for n in leaves:
        host, at = owner[n]
        world[n] = bodies[host].frame + at
    lowest = sorted(leaves, key=lambda n: world[n][2])[:2]
    if len(lowest) < 2 or abs(world[lowest[0]][2] - world[lowest[1]][2]) > 1e-6:
        raise ImportProblem(f"cannot tell the feet (lowest leaf links: {lowest}): name them in the map's feet:")
    right, left = sorted(lowest, key=lambda n: -world[n][0])  # the robot's right is +x
    notes.append(f"feet: {right!r} (right) and {left!r} (left), the two lowest leaf frames")
    return {side: {"link": owner[n][0], "point": [float(v) for v in owner[n][1]]}
            for side, n in (("right", right), ("left", left))}


def _clean(v, scale: float = 1.0) -> list:
    """Rotations leave 1e-16 where the URDF had zeros: round them back to 0."""
    a = np.asarray(v, dtype=float)
    return np.where(np.abs(a) < 1e-12 * max(scale, 1e-300), 0.0, a).tolist()


def _spec(bodies: dict[str, _Body], root: str, feet: dict, name: str) -> dict:
    for b in bodies.values():
        for j in b.joints:
            j["axis"] = _clean(j["axis"])
    links = []
    for b in bodies.values():
        entry = {"name": b.name, "parent": b.parent}
        if b.parent is not None:
            entry |= {"origin": [float(v) for v in b.origin], "joints": b.joints}
        entry |= {"mass": float(b.mass), "com": _clean(b.com, 1e-3),
                  "inertia": _clean(0.5 * (b.inertia + b.inertia.T), float(np.abs(b.inertia).max()))}
        links.append(entry)
    base = {"translation": ["x", "y", "z"],
            "rotation": [{"name": f"{root}_{a}", "axis": ax} for a, ax in
                         (("yaw", [0, 0, 1]), ("roll", [0, 1, 0]), ("pitch", [1, 0, 0]))]}
    return {"name": name, "description": f"imported from URDF ({name})", "gravity": 9.81, "base": base,
            "links": links, "feet": feet, "subsystems": {}}


def _symmetrize(spec: dict, tol: float, notes: list[str]) -> None:
    """Average each right-leg link with its mirrored left partner (x ↦ −x) when they agree."""
    by = {lk["name"]: lk for lk in spec["links"]}

    def chain(side):
        out, cur = [], by[spec["feet"][side]["link"]]
        while cur["parent"] is not None:
            out.append(cur)
            cur = by[cur["parent"]]
        return out[::-1]

    right, left = chain("right"), chain("left")
    if len(right) != len(left):
        return
    F = np.diag([-1.0, 1.0, 1.0])
    for r, lft in zip(right, left, strict=True):
        pr = [np.array(r[k], float) for k in ("origin", "com", "inertia")] + [np.array(r["mass"])]
        pl = [F @ np.array(lft["origin"], float), F @ np.array(lft["com"], float),
              F @ np.array(lft["inertia"], float) @ F, np.array(lft["mass"])]
        scale = max(float(np.abs(a).max()) for a in pr) or 1.0
        if max(float(np.abs(a - b).max()) for a, b in zip(pr, pl, strict=True)) > tol * scale:
            continue
        avg = [(a + b) / 2 for a, b in zip(pr, pl, strict=True)]
        diff = max(float(np.abs(a - b).max()) for a, b in zip(pr, pl, strict=True))
        if diff == 0:
            continue
        for lk, M in ((r, np.eye(3)), (lft, F)):
            lk["origin"], lk["com"] = (M @ avg[0]).tolist(), (M @ avg[1]).tolist()
            lk["inertia"], lk["mass"] = (M @ avg[2] @ M).tolist(), float(avg[3])
        notes.append(f"links {r['name']!r} and {lft['name']!r} averaged as mirror images (they differed by "
                     f"{diff:.2g}, under {tol:.0%})")
    image = F @ np.array(spec["feet"]["right"]["point"])  # a near-mirrored left foot is snapped to it
    if np.allclose(image, spec["feet"]["left"]["point"], atol=tol * 0.1 + 1e-12):
        spec["feet"]["left"]["point"] = image.tolist()
