"""The robot's own units for the gait optimizer, and the checks a gait spec must pass
before any solve.

Every bound that is not in the gait spec is a dimensionless number times the robot's leg
length L (hip to foot, straight leg), its weight m g, or its pendulum time √(L/g). For the
shipped 0.9275 m human leg (√(L/g) = 0.3075 s) they are the values the optimizer had as
constants: a step of 0.2–2 s, the swing foot at least 2 mm up, θ̇ ≥ 0.05 rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bipedctl.config.gait import GaitSpec
from bipedctl.model.legs import HUMAN_LEG, HUMAN_TIME, RobotScale
from bipedctl.model.robot import RobotModel

# The optimizer's former constants for the shipped human leg (L = 0.9275 m, g = 9.81), in the
# robot's units, so that the shipped gaits solve to the same orbits: 0.2–2 s steps, the swing
# foot 2 mm up, θ̇ ≥ 0.05 rad/s.
STEP_TIME = (0.2 / HUMAN_TIME, 2.0 / HUMAN_TIME)  # step duration bounds in √(L/g): 0.65–6.5
FOOT_ABOVE = 0.002 / HUMAN_LEG  # the swing foot's least height between lift-off and touchdown, in L
THETA_RATE = 0.05 * HUMAN_TIME  # the least θ̇, in √(g/L): 0.0154
MAX_FROUDE = 1.0  # v²/(g L): beyond it the stance leg would have to pull (walking, not running)
MAX_STEP = 1.8  # step length in L (the initial guess opens the legs to at most 2·arcsin 0.9)
# gait-spec defaults: (the shipped human's value, its unit) for a robot of its own size
DEFAULTS = {"torque_limit": (250.0, "mgL"), "clearance": (0.04, "L"),
            "liftoff_velocity": (0.02, "v"), "landing_velocity": (0.02, "v")}  # unit: RobotScale.ratio


@dataclass(frozen=True)
class GaitScale(RobotScale):
    """The robot's units (:class:`bipedctl.model.legs.RobotScale`) as the gait optimizer uses them."""

    @classmethod
    def of(cls, model: RobotModel) -> GaitScale:
        base = RobotScale.of(model.spec)
        return cls(base.leg_length, base.gravity, base.weight)

    @property
    def step_time_bounds(self) -> tuple[float, float]:
        return STEP_TIME[0] * self.time, STEP_TIME[1] * self.time

    def resolved(self, spec: GaitSpec) -> GaitSpec:
        """``spec`` with every default left open (None) filled in this robot's units."""
        fill = {k: value * self.ratio(u) for k, (value, u) in DEFAULTS.items() if getattr(spec, k) is None}
        return spec.model_copy(update=fill)


def infeasible(model: RobotModel, spec: GaitSpec) -> list[tuple[str, str]]:
    """(key, message) for every target the robot cannot walk, in its own units."""
    sc = GaitScale.of(model)
    L, errs = sc.leg_length, []
    T = spec.step_duration or spec.length / spec.speed
    lo, hi = sc.step_time_bounds
    key = "step_duration" if spec.step_duration else "step_length"
    if not lo <= T <= hi:
        errs.append((key, f"a step of {T:.3g} s is outside [{lo:.3g}, {hi:.3g}] s, i.e. "
                     f"[{STEP_TIME[0]:.2f}, {STEP_TIME[1]:.2f}]·√(L/g) for this robot's {L:.3g} m leg"))
    froude = spec.speed**2 / (sc.gravity * L)
    if froude >= MAX_FROUDE:
        errs.append(("speed", f"Froude number v²/(gL) = {froude:.3g} ≥ {MAX_FROUDE}: {spec.speed:g} m/s is "
                     f"a run for a {L:.3g} m leg (walking needs v < {np.sqrt(MAX_FROUDE * sc.gravity * L):.3g} m/s)"))
    if spec.length > MAX_STEP * L:
        errs.append(("step_length", f"{spec.length:.3g} m is beyond {MAX_STEP}·L = {MAX_STEP * L:.3g} m "
                     f"for this robot's {L:.3g} m leg"))
    if spec.step_width is not None and spec.step_width > L:
        errs.append(("step_width", f"{spec.step_width:g} m is wider than the {L:.3g} m leg"))
    if spec.clearance is not None and spec.clearance > 0.5 * L:
        errs.append(("clearance", f"{spec.clearance:g} m is more than half the {L:.3g} m leg"))
    return errs
