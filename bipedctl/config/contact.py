"""Compliant ground contact: Hunt–Crossley normal force and normalized LuGre friction."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, model_validator

# The stance switch of the soft-contact simulators: the law changes stance when the new foot
# carries this fraction of the body weight. The designs' rigid model resets when the swing
# foot touches and gives the new stance foot the whole load at once; on soft ground the load
# passes over in a double support of tens of ms, and each stance law (its contact guard too)
# assumes its own foot is the support. At 0.2 the law switched while the old foot still
# carried 80%: the touchdown design fell in 8 of 10 MuJoCo 20 ms walks (6 of 10 at 0.5) and
# in 3 of 3 compliant µ 1.0 walks (0 of 3 at 0.5); see results/README.md, session 25.
SWITCH_LOAD = 0.5


class ContactSpec(BaseModel):
    """Per foot point, with penetration δ = max(0, −p_z):
    F_n = max(0, k δ^e (1 + b δ̇)) (Hunt–Crossley), and LuGre friction with bristle state z
    ż = v − σ0 |v| z / g(v), g(v) = µ_c + (µ_s − µ_c) exp(−(|v|/v_s)²),
    F_t = −F_n (σ0 z + σ1 ż + σ2 v), v the foot's tangential velocity."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # A field left out (None) takes the shipped human's value (ROBOT_UNITS) in the simulated
    # robot's own units (leg length L, weight m g, √(L/g)): the same static penetration in L,
    # the same dimensionless damping and bristle deflection.
    stiffness: PositiveFloat | None = None  # k [N/m^e]: 1e7 for 75 kg, ~1.7 mm static penetration
    exponent: float = Field(1.5, ge=1.0, le=2.0)  # e
    damping: float | None = Field(None, ge=0)  # b [s/m]: 5
    mu_static: PositiveFloat = 0.8  # µ_s
    mu_coulomb: PositiveFloat = 0.6  # µ_c
    stribeck_velocity: PositiveFloat | None = None  # v_s [m/s]: 0.01
    sigma0: PositiveFloat | None = None  # bristle stiffness per unit normal force [1/m]: 1000
    sigma1: float | None = Field(None, ge=0)  # bristle damping [s/m]: 20 (ζ ≈ 1 at σ0 = 1000)
    sigma2: float | None = Field(None, ge=0)  # viscous friction [s/m]: 0
    # swing-foot F_n / body weight that switches stance: half, where the new foot carries the
    # larger share, as the rigid model's reset assumes it carries all (SWITCH_LOAD)
    switch_force: float = Field(SWITCH_LOAD, gt=0, lt=1)
    rtol: PositiveFloat = 1e-6
    atol: PositiveFloat = 1e-7
    control_period: PositiveFloat | None = None  # [s] the stance switch is checked at this rate: 1e-3

    @model_validator(mode="after")
    def _friction_order(self) -> ContactSpec:
        if self.mu_coulomb > self.mu_static:
            raise ValueError("mu_coulomb must not exceed mu_static")
        return self


class MujocoContactSpec(BaseModel):
    """MuJoCo's soft contact at a sphere foot: solref = (time constant, damping ratio) sets the
    normal (and, through the pyramid/elliptic cone, tangential) stiffness; solimp the
    impedance curve; ``friction`` the sliding coefficient. The law runs at ``control_period``
    (zero-order hold) and switches stance when the swing foot carries ``switch_force`` ×
    body weight, as in the compliant simulator."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # None: the human's value (ROBOT_UNITS) in the robot's units, as for ContactSpec
    foot_radius: PositiveFloat | None = None  # [m]: 0.01
    time_constant: PositiveFloat | None = None  # [s] solref[0]: 0.004; MuJoCo clamps it below 2 × timestep
    damping_ratio: PositiveFloat = 1.0  # solref[1]
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    friction: PositiveFloat = 1.0  # sliding µ
    cone: Literal["pyramidal", "elliptic"] = "elliptic"
    timestep: PositiveFloat | None = None  # [s]: 2.5e-4
    integrator: Literal["Euler", "implicitfast", "RK4"] = "implicitfast"
    control_period: PositiveFloat | None = None  # [s]: 1e-3
    switch_force: float = Field(SWITCH_LOAD, gt=0, lt=1)
    torque_limit: PositiveFloat | None = None  # [N m] motor saturation (None: unlimited)

    @model_validator(mode="after")
    def _rates(self) -> MujocoContactSpec:
        # each pair checked once both are known (open ones are filled in the robot's units,
        # bipedctl.model.units, and checked again there)
        if None not in (self.time_constant, self.timestep) and self.time_constant < 2 * self.timestep:
            raise ValueError(f"time_constant {self.time_constant} s is below 2 × timestep "
                             f"({2 * self.timestep} s): MuJoCo would silently stiffen it")
        if None not in (self.control_period, self.timestep) and self.control_period < self.timestep:
            raise ValueError("control_period must not be shorter than timestep")
        return self


CONTACT_SPECS = {"compliant": ContactSpec, "mujoco": MujocoContactSpec}
# The open defaults: (the shipped 75 kg, 0.9275 m human's value, its unit). Units are
# exponents of (length L, force m g, time √(L/g)); "stiffness" is a force per length^e.
ROBOT_UNITS = {
    "stiffness": (1.0e7, "stiffness"), "damping": (5.0, (-1, 0, 1)), "stribeck_velocity": (0.01, (1, 0, -1)),
    "sigma0": (1000.0, (-1, 0, 0)), "sigma1": (20.0, (-1, 0, 1)), "sigma2": (0.0, (-1, 0, 1)),
    "control_period": (1e-3, (0, 0, 1)), "foot_radius": (0.01, (1, 0, 0)),
    "time_constant": (0.004, (0, 0, 1)), "timestep": (2.5e-4, (0, 0, 1))}


def override_errors(model: str, overrides: dict, where: str) -> list[tuple[str, str]]:
    """Errors of a dict of contact overrides for ``model`` as (key path under ``where``, message)."""
    from pydantic import ValidationError

    try:
        CONTACT_SPECS[model].model_validate(overrides)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(p) for p in err["loc"])
        msg = "unknown key" if err["type"] == "extra_forbidden" else err["msg"]
        return [(f"{where}.{key}".rstrip("."), msg)]
    return []
