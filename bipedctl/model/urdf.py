"""URDF export: the same tree and inertial data; compound joints get massless links, and
the feet are massless leaf links at their contact points (fixed joints).

URDF has no floating joint of its own: load the file with a free-flyer root
(e.g. ``pinocchio.buildModelFromUrdf(path, pinocchio.JointModelFreeFlyer())``).
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

from bipedctl.config.robot import RobotSpec


def _vec(v) -> str:
    return " ".join(f"{float(a):.10g}" for a in v)


def _inertial(mass: float, com, inertia) -> str:
    I = inertia  # noqa: E741
    return (
        f'    <inertial><origin xyz="{_vec(com)}" rpy="0 0 0"/><mass value="{mass:.10g}"/>'
        f'<inertia ixx="{I[0][0]:.10g}" ixy="{I[0][1]:.10g}" ixz="{I[0][2]:.10g}" '
        f'iyy="{I[1][1]:.10g}" iyz="{I[1][2]:.10g}" izz="{I[2][2]:.10g}"/></inertial>\n'
    )


def to_urdf(spec: RobotSpec) -> str:
    out = [f'<?xml version="1.0"?>\n<robot name={quoteattr(spec.name)}>\n']
    for lk in spec.ordered_links():
        parent = lk.parent
        for i, j in enumerate(lk.joints):
            last = i == len(lk.joints) - 1
            child = lk.name if last else f"{lk.name}__{j.name}"
            origin = lk.origin if i == 0 else (0.0, 0.0, 0.0)
            kind = "revolute" if j.limits else "continuous"
            limit = (f'<limit lower="{j.limits[0]:.10g}" upper="{j.limits[1]:.10g}" '
                     'effort="1000" velocity="100"/>') if j.limits else ""
            out.append(
                f'  <joint name="{j.name}" type="{kind}"><parent link="{parent}"/>'
                f'<child link="{child}"/><origin xyz="{_vec(origin)}" rpy="0 0 0"/>'
                f'<axis xyz="{_vec(j.axis)}"/>{limit}</joint>\n')
            if not last:
                out.append(f'  <link name="{child}"/>\n')
            parent = child
        out.append(f'  <link name="{lk.name}">\n{_inertial(lk.mass, lk.com, lk.inertia)}  </link>\n')
    for side, foot in spec.feet.items():  # the contact points as frames (leaf links) an import finds
        name = f"{foot.link}__{side}_foot"
        out.append(f'  <joint name="{name}" type="fixed"><parent link="{foot.link}"/><child link="{name}"/>'
                   f'<origin xyz="{_vec(foot.point)}" rpy="0 0 0"/></joint>\n  <link name="{name}"/>\n')
    out.append("</robot>\n")
    return "".join(out)
