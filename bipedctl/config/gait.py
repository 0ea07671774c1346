"""Gait spec: what periodic walking orbit the trajectory optimizer should find."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, PositiveInt, model_validator


class GaitSpec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    robot: str = Field(description="robot YAML, relative to this file")
    speed: PositiveFloat = 0.6  # average walking speed along +y [m/s]
    step_length: PositiveFloat | None = None  # [m]; or give step_duration
    step_duration: PositiveFloat | None = None  # [s]
    friction: PositiveFloat = 0.6
    # Defaults None: the shipped human biped's values (250 N m, 4 cm, 2 cm/s) scaled to the
    # robot's m g L, L and √(g L) (bipedctl/gait/scales.py); the gait report lists the values used.
    torque_limit: PositiveFloat | None = None  # [N m], every actuator (and each joint's own effort)
    clearance: float | None = Field(None, ge=0)  # swing-foot height at mid-step [m]
    # "mid": the clearance at mid-step only; "parabola": z_swing ≥ 4 c s(1 − s) at every node
    # (s = t/T). With "mid" the optimum skims 1.3 cm above the ground for the last third of
    # the step, so a 0.02 rad lean lands the foot early (steps 30% short on rigid ground).
    clearance_profile: Literal["mid", "parabola"] = "mid"
    min_normal_force: float = Field(0.2, ge=0)  # fraction of body weight
    step_width: float | None = Field(None, ge=0)  # lateral foot distance [m] (3D)
    intervals: PositiveInt = 60  # RK4 shooting intervals per step in the NLP
    substeps: PositiveInt = 4  # production grid = intervals × substeps RK4 steps (refined orbit)
    bezier_degree: int = Field(5, ge=2, le=12)  # of u*(θ)
    objective: Literal["cmt", "effort"] = "cmt"
    effort_weight: float = Field(0.02, ge=0)  # ∫‖u‖² regularization of the CMT objective
    rate_weight: float = Field(0.05, ge=0)  # penalty on |du*/dθ| (torque rate)
    phasing: dict[str, float] | None = None  # θ = Σ c_j q_j in right stance (default: leg angle)
    symmetric: bool = True  # left step = mirrored right step; false: both steps free (twice the NLP)
    liftoff_velocity: float | None = Field(None, ge=0)  # trailing foot's upward speed after impact [m/s]
    landing_velocity: float | None = Field(None, ge=0)  # swing foot's downward speed at impact [m/s]
    # swing foot's horizontal speed at impact [m/s] at most (None: free). A rigid impact stops
    # any sliding foot at once; soft ground lets it slide while the contact builds up.
    landing_tangential_velocity: float | None = Field(None, ge=0)
    # every coordinate's |q̈| at touchdown at most [rad/s²] (None: free). The impact time moves
    # with any perturbation; the pre-impact state moves by ẋ δt, so a swing leg still
    # accelerating hard at touchdown (200 rad/s² at the knee on the unconstrained optimum)
    # turns millisecond timing errors into rad/s velocity errors through the impact.
    landing_acceleration: float | None = Field(None, gt=0)
    # every coordinate's |q̈| just after the impact, t = 0, at most [rad/s²] (None: free). The
    # law's velocity reference h_d'(θ)θ̇ turns a phase error δθ into an output-rate error
    # h_d''(θ)θ̇ δθ, so a fast post-impact transient on the orbit (the default gait's stance
    # knee at −71 rad/s²) makes the start-of-step normal force hypersensitive to θ (kd times
    # it is 90% of ∂F_n/∂θ = 33,000 N/rad there: a phase error of 0.02 unloads the foot).
    start_acceleration: float | None = Field(None, gt=0)
    # the heading (base rotation about the vertical) within ±yaw_amplitude at every node [rad]
    # (None: free; 3D only). A point-foot gait may swing the torso ±19° per step; soft ground
    # then reverses that yaw rate through the trailing foot's friction in double support.
    yaw_amplitude: float | None = Field(None, gt=0)
    max_iter: PositiveInt = 3000
    time_limit: PositiveFloat | None = None  # wall-clock seconds per Ipopt solve (None: no limit)
    expand: bool = False  # expand the whole NLP to SX (faster iterations, slow and big to build)
    fixed_point_tol: PositiveFloat = 1e-7
    timing_tol: PositiveFloat = 1e-4  # relative error of the refined orbit's step length and duration
    proximal_weight: float = Field(3e-4, ge=0)  # free gait: ε‖w − w_last‖² in the timing re-solves

    @model_validator(mode="after")
    def _one_timing(self):
        if self.step_length is None and self.step_duration is None:
            raise ValueError("give step_length or step_duration")
        if self.step_length is not None and self.step_duration is not None:
            raise ValueError("give step_length or step_duration, not both")
        return self

    @property
    def length(self) -> float:
        return self.step_length if self.step_length is not None else self.speed * self.step_duration
