"""Controller spec: the decentralized structure (9)-(18) and the initial parameters ξ⁰."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, field_validator, model_validator

Matrix = list[list[float]]
Kind = Literal["H", "H_hat", "K1", "K2"]

# the parameter blocks each family has (the paper's H_i, Ĥ_i of (17) or K_i1, K_i2 of (16))
FAMILY_KINDS: dict[str, tuple[str, str]] = {"output_pd": ("H", "H_hat"), "state_feedback": ("K1", "K2")}


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PhaseBlocks(Strict):
    """Explicit parameter blocks of one stance phase (override the initial choice)."""

    H: Matrix | None = None
    H_hat: Matrix | None = None
    K1: Matrix | None = None
    K2: Matrix | None = None
    # stride feedback M_i (bipedctl.control.stride): rows the subsystem's errors (its
    # coordinates, then its global variables), columns its start signals (coordinates,
    # their rates, global variables, their rates)
    stride: Matrix | None = None

    @field_validator("H", "H_hat", "K1", "K2", "stride")
    @classmethod
    def _rectangular(cls, v: Matrix | None) -> Matrix | None:
        if v is not None and len({len(row) for row in v}) > 1:
            raise ValueError(f"rows of different lengths {[len(row) for row in v]}: a matrix needs equal rows")
        return v


class SubsystemController(Strict):
    """Local law of subsystem i, fed only by x_i, θ, θ̇, ψ_i, ψ̇_i.

    output_pd (17)-(18) with D_i = I: y_i = H_i (q_i − q_d,i(θ)) + Ĥ_i (ψ_i − ψ_d,i(θ)),
    u_i = u*_i(θ) − kp y_i − kd ẏ_i.
    state_feedback (16): u_i = u*_i(θ) − K_i1 (x_i − x_d,i(θ)) − K_i2 (Ψ_i − Ψ_d,i(θ)), with
    x_i = (q_i, q̇_i) and Ψ_i = (ψ_i, ψ̇_i); K_i1 is m_i × 2n_i, K_i2 is m_i × 2v_i.

    ``coordinates``, ``actuators`` and ``global_variables`` default to the robot's subsystem of
    the same name; give them to regroup (one subsystem with everything: the centralized law).
    """

    coordinates: list[str] | None = None
    actuators: list[str] | None = None
    global_variables: list[str] | None = None
    initial: Literal["shape_variables"] = "shape_variables"  # outputs = the actuated joints
    free: list[Kind] | None = None  # default: both blocks of the family
    free_phases: list[Literal["R", "L"]] = ["R", "L"]
    phases: dict[Literal["R", "L"], PhaseBlocks] = {}


class ContactGuard(Strict):
    """The contact guard (bipedctl.control.guard): the law's torque is moved, where needed, so
    that the stance foot's ground reaction keeps F_z ≥ ``normal_force`` · m g and
    |F_t| ≤ ``friction`` · F_z. Both must hold along the orbit (checked when the study loads)."""

    normal_force: float = Field(0.1, gt=0, lt=1)  # a fraction of the robot's weight
    friction: PositiveFloat = 0.5  # the friction ratio |F_t| / F_z the law keeps below


class RateGainSchedule(Strict):
    """The rate gains K_v scaled by g(σ) = g₀ + (1 − g₀) s(σ/f) in each phase, σ = (θ − θ_start)
    / (θ_end − θ_start) and s the C² ramp from 0 to 1 (bipedctl.control.schedule)."""

    start: float = Field(gt=0, le=1)  # g₀: the share of K_v at the impact
    fraction: float = Field(gt=0, le=1)  # f: the share of the phase over which it rises to 1


class ControllerSpec(Strict):
    family: Literal["output_pd", "state_feedback"] = "output_pd"
    # output_pd: the PD gains; state_feedback: the initial K_i1. None: the shipped human biped's
    # 200 N m/rad and 30 N m s/rad in the robot's m g L and √(L/g) (bipedctl.model.legs.RobotScale)
    kp: PositiveFloat | None = None
    kd: PositiveFloat | None = None
    subsystems: dict[str, SubsystemController] = Field(min_length=1)
    # output_pd only: the fraction of each phase's θ range over which the output errors and
    # rates the phase starts with are blended out of y (a post-impact correction, as in
    # HZD practice on MABEL and ATRIAS); None: the paper's law, which tracks them at once
    impact_correction: float | None = Field(None, gt=0, le=0.8)
    # the contact guard (bipedctl.control.guard); None: the paper's law, blind to the contact
    contact_guard: ContactGuard | None = None
    # stride feedback (bipedctl.control.stride): each phase shifts the references by M_i times
    # the subsystem's own start signals; the phases' ``stride`` blocks (default 0) hold M_i
    stride_feedback: bool = False
    # the rate gains lowered at the start of each phase (bipedctl.control.schedule); None: K_v
    # throughout, as in the paper
    rate_gain_schedule: RateGainSchedule | None = None
    # how the references q_d(θ), ψ_d(θ) continue past the orbit's θ range (a touchdown later
    # or a start earlier than the orbit's, bipedctl.sim.law): "linear", at the end's rate
    # dq_d/dθ (a late swing foot keeps its landing motion), or "quadratic", with the end's
    # d²q_d/dθ² too (what every controller file meant before the option; on the 3D default
    # gait it drives the landing swing leg 2–3 rad/s off for a touchdown 4% of a step late)
    reference_extension: Literal["linear", "quadratic"] = "quadratic"

    @model_validator(mode="after")
    def _correction_needs_outputs(self) -> ControllerSpec:
        if self.impact_correction is not None and self.family != "output_pd":
            raise ValueError("impact_correction blends output errors: it needs family output_pd")
        if not self.stride_feedback and any(b.stride is not None for sub in self.subsystems.values()
                                            for b in sub.phases.values()):
            raise ValueError("stride blocks are given but stride_feedback is off: set stride_feedback: true")
        return self
