"""Contact specs in the simulated robot's own units: every field a contact file leaves open
(None) gets the shipped human's value carried to this robot's leg length L, weight m g and
time √(L/g) (``bipedctl.config.contact.ROBOT_UNITS``), so a small robot gets the same static
penetration in L, the same dimensionless damping and the same control rate per √(L/g)."""

from __future__ import annotations

from bipedctl.config.contact import ROBOT_UNITS, ContactSpec, MujocoContactSpec
from bipedctl.config.robot import RobotSpec
from bipedctl.model.legs import HUMAN_LEG, HUMAN_MGL, HUMAN_TIME, RobotScale


def in_robot_units(contact: ContactSpec | MujocoContactSpec, robot: RobotSpec):
    """``contact`` with its open fields filled for ``robot`` (validated again: the MuJoCo
    time constant against the time step)."""
    sc = RobotScale.of(robot)
    length, time = sc.leg_length / HUMAN_LEG, sc.time / HUMAN_TIME
    force = sc.weight * sc.leg_length / HUMAN_MGL / length

    def ratio(unit) -> float:
        if unit == "stiffness":  # k δ^e is a force
            return force / length ** contact.exponent
        a, b, c = unit
        return length**a * force**b * time**c

    # ratios to 12 digits: the human's own (sums of link masses) are 1 up to rounding, and
    # its defaults must stay exactly the values its results were computed with
    fill = {k: value * float(f"{ratio(unit):.12g}") for k, (value, unit) in ROBOT_UNITS.items()
            if k in type(contact).model_fields and getattr(contact, k) is None}
    return type(contact).model_validate(contact.model_dump() | fill)
