"""Contact specs in the simulated robot's own units: every field a contact file leaves open
(None) gets the shipped human's value carried to this robot's leg length L, weight m g and
time √(L/g) (``bipedctl.config.contact.ROBOT_UNITS``), so a small robot gets the same static
penetration in L, the same dimensionless damping and the same control rate per √(L/g)."""

from __future__ import annotations

from pydantic import ValidationError

from bipedctl.config.contact import ROBOT_UNITS, ContactSpec, MujocoContactSpec
from bipedctl.config.errors import ConfigError
from bipedctl.config.robot import RobotSpec
from bipedctl.model.legs import RobotScale


def in_robot_units(contact: ContactSpec | MujocoContactSpec, robot: RobotSpec):
    """``contact`` with its open fields filled for ``robot`` (validated again: the MuJoCo
    time constant against the time step)."""
    sc = RobotScale.of(robot)
    length, time = sc.exact_ratio("L"), sc.exact_ratio("t")
    force = sc.exact_ratio("mgL") / length

    def ratio(unit) -> float:
        if unit == "stiffness":  # k δ^e is a force
            return force / length ** contact.exponent
        a, b, c = unit
        return length**a * force**b * time**c

    fill = {k: value * ratio(unit) for k, (value, unit) in ROBOT_UNITS.items()
            if k in type(contact).model_fields and getattr(contact, k) is None}
    try:
        return type(contact).model_validate(contact.model_dump() | fill)
    except ValidationError as exc:  # a given value against a default in this robot's units
        err = exc.errors()[0]
        raise ConfigError("contact", ".".join(str(p) for p in err["loc"]),
                          f"{err['msg']} (with the open fields in this robot's units: "
                          + ", ".join(f"{k} = {v:.3g}" for k, v in fill.items()) + ")") from None
