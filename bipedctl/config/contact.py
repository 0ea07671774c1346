"""Compliant ground contact: Hunt–Crossley normal force and normalized LuGre friction."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, model_validator


class ContactSpec(BaseModel):
    """Per foot point, with penetration δ = max(0, −p_z):
    F_n = max(0, k δ^e (1 + b δ̇)) (Hunt–Crossley), and LuGre friction with bristle state z
    ż = v − σ0 |v| z / g(v), g(v) = µ_c + (µ_s − µ_c) exp(−(|v|/v_s)²),
    F_t = −F_n (σ0 z + σ1 ż + σ2 v), v the foot's tangential velocity."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    stiffness: PositiveFloat = 1.0e7  # k [N/m^e]: ~1.7 mm static penetration at 75 kg
    exponent: float = Field(1.5, ge=1.0, le=2.0)  # e
    damping: float = Field(5.0, ge=0)  # b [s/m]
    mu_static: PositiveFloat = 0.8  # µ_s
    mu_coulomb: PositiveFloat = 0.6  # µ_c
    stribeck_velocity: PositiveFloat = 0.01  # v_s [m/s]
    sigma0: PositiveFloat = 1000.0  # bristle stiffness per unit normal force [1/m]
    sigma1: float = Field(20.0, ge=0)  # bristle damping [s/m] (ζ ≈ 1 at σ0 = 1000)
    sigma2: float = Field(0.0, ge=0)  # viscous friction [s/m]
    switch_force: float = Field(0.2, gt=0, lt=1)  # swing-foot F_n / body weight that switches stance
    rtol: PositiveFloat = 1e-6
    atol: PositiveFloat = 1e-7
    control_period: PositiveFloat = 1e-3  # [s] the stance switch is checked at this rate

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

    foot_radius: PositiveFloat = 0.01  # [m]
    time_constant: PositiveFloat = 0.004  # [s] solref[0]; MuJoCo clamps it below 2 × timestep
    damping_ratio: PositiveFloat = 1.0  # solref[1]
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    friction: PositiveFloat = 1.0  # sliding µ
    cone: Literal["pyramidal", "elliptic"] = "elliptic"
    timestep: PositiveFloat = 2.5e-4  # [s]
    integrator: Literal["Euler", "implicitfast", "RK4"] = "implicitfast"
    control_period: PositiveFloat = 1e-3  # [s]
    switch_force: float = Field(0.2, gt=0, lt=1)
    torque_limit: PositiveFloat | None = None  # [N m] motor saturation (None: unlimited)

    @model_validator(mode="after")
    def _rates(self) -> MujocoContactSpec:
        if self.time_constant < 2 * self.timestep:
            raise ValueError(f"time_constant {self.time_constant} s is below 2 × timestep "
                             f"({2 * self.timestep} s): MuJoCo would silently stiffen it")
        if self.control_period < self.timestep:
            raise ValueError("control_period must not be shorter than timestep")
        return self


CONTACT_SPECS = {"compliant": ContactSpec, "mujoco": MujocoContactSpec}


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
