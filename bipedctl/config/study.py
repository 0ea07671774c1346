"""Study spec: ties a robot, a gait, a controller structure and the design settings."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, PositiveInt

from bipedctl.config.controller import RateGainSchedule
from bipedctl.config.loader import config_path, load_spec


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ExpDesign(Strict):
    w: PositiveFloat = 0.1
    max_iter: PositiveInt = 10
    target_rho: PositiveFloat = 1.0
    # the step solver: the Cholesky NLP of (25)-(28) ("relaxed": µ free; "paper": µ > 0),
    # BFGS on the linearized model's true step objective ("nonsmooth"), or BFGS on the smooth
    # reduced step with W the Lyapunov certificate of Â/r ("reduced"; bmi/nonsmooth.py)
    step: Literal["relaxed", "paper", "nonsmooth", "reduced"] = "relaxed"
    across_models: bool = False  # stack the design_models' measured stride maps (one ξ, one margin)
    # "bmi": the iteration (29) of BMI steps; "bfgs": BFGS on ρ(A(ξ)) itself (bmi/direct.py)
    method: Literal["bmi", "bfgs"] = "bmi"
    bfgs_iterations: PositiveInt = 300
    # the design's figure: ρ(A(ξ)) alone, or then, from the stable design either method
    # reached, BFGS on 1/r with r the stability radius of A in the state chart
    # (bmi/linear.stability_radius): the largest error of the stride map, of any structure,
    # that the design provably survives
    objective: Literal["spectral_radius", "stability_radius"] = "spectral_radius"
    # Ipopt's cap per BMI step. At 300 the 3D studies' first steps ended at the cap and the
    # design path depended on rounding: the BLAS thread count (3D default, 1 thread: ρ 0.6116
    # in 6 steps; 2: 0.911 after 15, not converged) or a 1e-14 change in the sensitivities
    # (0.668 in 6 → 0.617 in 9). At 3000 every step solves (462–1032 iterations for the
    # first) and the path is the same with 1 and 2 threads and either sensitivity sum: ρ
    # 0.6491 in 7 steps (3D default, 30 s / 74 s on 1 / 2 threads), 0.5159 in 7 (soft landing)
    step_iterations: PositiveInt = 3000
    # the trust region may widen to w_growth × w after full steps (1: w is the paper's fixed
    # weight, as shipped). On random families w = 0.1 converged at 100 and stalled at 1.
    w_growth: float = Field(1.0, ge=1.0)


class H2Design(Strict):
    w: PositiveFloat = 0.1
    max_iter: PositiveInt = 3
    target_h2: PositiveFloat | None = None
    # stop once H2 ≤ (1 − target_reduction) × the starting design's (with target_h2: the lower)
    target_reduction: float | None = Field(None, gt=0, lt=1)
    max_rho: float = Field(0.9, gt=0, le=1)  # stability margin kept by the H2 iterations
    # extra disturbance channels: the touchdown mismatch of every design model (one stride
    # from x*, in the rigid chart), × mismatch_weight, re-measured before each of `rounds`
    matched_channels: bool = False
    mismatch_weight: PositiveFloat = 10.0
    rounds: PositiveInt = 2
    # "bmi": the iteration (29) of H2 steps; "bfgs": BFGS on ‖T_dc(ξ)‖²_H2 under ρ < max_rho
    method: Literal["bmi", "bfgs"] = "bmi"
    # stack the design_models' measured stride maps as the exp stage does: the H2 norm is
    # their sum, and max_rho holds for every model
    across_models: bool = False
    # the H2 step's solver: the reduced form of (32)-(36) (µ the exact Lyapunov H2² of the
    # linearized model, BFGS on Δξ alone, ended by Newton's decrement test; bmi/nonsmooth.py
    # ReducedH2Step), or the Cholesky NLP, which leaves 1–2 of 8 steps at n = 17 and its one
    # n = 27 step at Ipopt's cap (bench/bench_direct.py) and the 3D state-output steps in the
    # slack form at the cap; the paper's 3D H2 problem (studies/biped3d-h2-paper.yaml) keeps it
    step: Literal["cholesky", "reduced"] = "reduced"
    step_iterations: PositiveInt = 300  # Ipopt's cap per Cholesky step (see ExpDesign.step_iterations)
    w_growth: float = Field(1.0, ge=1.0)  # see ExpDesign.w_growth
    bfgs_iterations: PositiveInt = 300
    # bfgs: weight of a log barrier on ρ < max_rho, in units of the start's H2² (0: the hard
    # cap; the optimum then sits on the cap, where each line search bisects against it)
    barrier: float = Field(0.0, ge=0)
    # the rate-gain schedule the H2 stage puts in the starting design's law before it designs
    # (None: the start's own law), as `design law --rate-gain-start` would: an exp design
    # without it, then the H2 stage with it, in two stages (studies/biped3d-exp.yaml)
    rate_gain_schedule: RateGainSchedule | None = None
    # a study (relative to this one's folder) whose H2 stage runs first, from the `--from`
    # design, into DIR/first-stage: this stage then starts from its result. Chains follow
    # (that study's own first_stage runs before it), each stage with its own terms and settings
    first_stage: str | None = None


class StrideDesign(Strict):
    """The stride-feedback stage (bipedctl.bmi.stride): M for a designed ξ. The noise is in the
    human biped's units (rad, rad/s, m) and scaled to the robot's (rates by its time √(L/g),
    heights by its leg length)."""

    impact_noise: tuple[PositiveFloat, PositiveFloat] = (1e-3, 1e-2)  # σ_q, σ_v after each impact
    ground_noise: PositiveFloat = 2e-3  # σ_h of the touchdown height
    # σ_ηq, σ_ηv of the start signals: soft ground starts a phase 0.1–0.7 rad/s off the rigid
    # model's post-impact rates (results/README.md, session 31)
    signal_noise: tuple[PositiveFloat, PositiveFloat] = (1e-2, 1e-1)
    max_rho: float = Field(0.9, gt=0, le=1)
    iterations: PositiveInt = 100
    # the post-impact correction f the stage adds to the starting controller's law before it
    # designs M (None: the controller's own); the two together: the correction takes the
    # start of a step, M the stride (results/README.md, session 32)
    impact_correction: float | None = Field(None, gt=0, le=0.8)


class DesignModel(Strict):
    """Another model the design must stabilize as well (DESIGN.md §3, "Robust design across
    models"): its stride map, measured by finite differences around its own fixed point,
    joins the rigid one in a stacked plant (one ξ, one margin for all models).

    ``model: rigid`` is the rigid closed loop itself, integrated adaptively and measured at
    the scale ``fd_step``: the central-difference slope of the map over ±fd_step along the
    section's physical axes (rad, and rad/s over the robot's time √(L/g): the size of the
    walk's disturbances, whatever the starting design) instead of its Jacobian at x* alone.
    Where the map bends within that range the two differ, and the design contracts both."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.+-]+$")
    model: Literal["mujoco", "compliant", "rigid"]
    contact: dict[str, float | str | list[float]] = {}  # overrides of the model's contact spec
    fd_step: float = Field(1e-2, gt=0, le=0.1)  # along fd_axes (physical: in rad): the walk's
    # scale, above the map's small jumps (MuJoCo starts a contact at a time step: FD steps of
    # 1e-4 see them)
    modes: int | None = Field(6, ge=1)  # dominant modes of the model kept in the stacked BMI
    # the FD axes: the section's physical ones (fd_step in rad, rates over √(L/g)) or the
    # rigid plant's balanced chart; default physical for rigid, balanced for the soft models
    fd_axes: Literal["physical", "balanced"] | None = None
    # correct the rigid sensitivities the measured map borrows by Broyden's update from the
    # models measured along the design (poincare/measured.py, MeasuredPlant._secant)
    secant: bool = False
    # a sample robot instead of the nominal one: every link's mass and inertia scaled by
    # U(1 ± mass_error) drawn from ``seed`` (as the robustness matrix's ±10% cells draw
    # theirs), walked with the design's own law and orbit
    mass_error: float = Field(0.0, ge=0, lt=1)
    seed: int = Field(0, ge=0)
    # chord-Newton iterations of the fixed-point search (poincare/measured.py): the chord
    # converges linearly, and a cycle far from x* needs more than the default (a sample
    # robot's, 1.55 away: residual 0.025 after 6, 1e-4 after 15)
    newton: PositiveInt = 6


class PersistentDisturbance(Strict):
    """A persistent part of Problem 2's d[k] besides the white one: s[k] v along the channels'
    common direction v (every channel alike: for ``ground_height``, stairs or a slope; soft
    ground, where each touchdown meets ground the stance foot has sunk into), an AR(1)
    sequence of standard deviation ``weight`` (the white part's is 1) and stride-to-stride
    correlation ``correlation``. The H2 norm is then E‖c‖² under both (bmi.linear
    Linearization.h2_system): white d weighs every frequency alike, this part the lowest,
    where the walk's shift on such ground is decided (the DC gain (I − A)⁻¹Bv)."""

    weight: PositiveFloat
    correlation: float = Field(0.99, ge=0, lt=1)


Channels = Literal["velocities", "impact_states", "ground_height"]
Output = Literal["com_velocity", "state", "contact_margins"]


class H2Term(Strict):
    """One more term of Problem 2's objective on the same rigid stride map: with terms j,
    ‖T‖² = ‖T_study‖² + Σ_j weight_j² ‖T_j‖², T_j from the term's d[k] channels to its
    output (the study's own ``disturbance_channels`` → ``output`` is the first term). One A,
    so one ρ: the terms are a stacked plant (bmi.plants.StackedPlant) whose models share ξ.
    E.g. the contact margins under impact-state errors, and the whole state under touchdown
    heights, which holds the walk's shift on stairs (the DC gain (I − A)⁻¹B) that the
    margin output alone leaves free."""

    disturbance_channels: Channels
    output: Output
    weight: PositiveFloat = 1.0


class StudySpec(Strict):
    name: str
    robot: str
    gait: str
    controller: str
    exp: ExpDesign = ExpDesign()
    h2: H2Design = H2Design()
    stride: StrideDesign = StrideDesign()
    # d[k] of Problem 2: "velocities" (the paper's: the post-impact velocities of the L→R
    # impact), "impact_states" (every state component after both impacts: the gain from an
    # impact model's error, positions included, to the next stride) or "ground_height" (the
    # ground at each touchdown higher or lower than the stance foot; see PoincarePlant)
    disturbance_channels: Channels = "velocities"
    # H2 performance output c = C x: the COM velocity (the paper's), the whole state, or the
    # within-step contact margins' relative use (friction cone and normal force along both
    # stance phases, bipedctl/poincare/margins.py: margin_output)
    output: Output = "com_velocity"
    # more terms of the H2 objective, each its own channels → output on the same stride map
    h2_terms: list[H2Term] = []
    persistent_disturbance: PersistentDisturbance | None = None  # white d[k] alone when absent
    # The error a walk starts from, besides d[k]: a velocity error δq̇ of the section state
    # (x₀ = x* + (0, δq̇), the robustness matrix's start), weighed against d[k]'s unit
    # covariance. Its response c_k = C A^k (0, δq̇), k ≥ 0, is the transient the shipped
    # designs' walks fall in (the first two steps); ‖T‖²_H2 adds w² Σ_k ‖C A^k E‖² (see
    # PoincarePlant.start_weight)
    start_perturbation: PositiveFloat | None = None
    orbit: str | None = Field(None, description="shipped orbit file (used when its hashes match)")
    design_models: list[DesignModel] = []  # contact models designed for besides the rigid one

    def semantic_errors(self) -> list[tuple[str, str]]:
        from bipedctl.config.contact import override_errors

        errs, names = [], set()
        if self.h2.matched_channels and not self.design_models:
            errs.append(("h2.matched_channels", "needs design_models (the contact models to match)"))
        if self.exp.across_models and not self.design_models:
            errs.append(("exp.across_models", "needs design_models (the contact models to stack)"))
        if self.h2.across_models and not self.design_models:
            errs.append(("h2.across_models", "needs design_models (the contact models to stack)"))
        if self.h2.across_models and self.h2.matched_channels:
            errs.append(("h2.across_models", "either stack the models or match their mismatch, not both"))
        if self.persistent_disturbance is not None:
            if self.h2.method == "bmi" and self.h2.step == "cholesky":
                errs.append(("persistent_disturbance", "the Cholesky H2 step assumes white d[k]: "
                             "use h2.method: bfgs or h2.step: reduced"))
            if self.h2.across_models or self.h2.matched_channels:
                errs.append(("persistent_disturbance", "not with h2.across_models or h2.matched_channels "
                             "(their stacked models' d[k] is white)"))
        if self.h2_terms and (self.h2.across_models or self.h2.matched_channels):
            errs.append(("h2_terms", "not with h2.across_models or h2.matched_channels (one stacking at a time)"))
        if self.h2_terms and self.persistent_disturbance is not None:
            errs.append(("h2_terms", "not with persistent_disturbance (the stacked terms' d[k] is white)"))
        if self.start_perturbation is not None and self.persistent_disturbance is not None:
            errs.append(("start_perturbation", "not with persistent_disturbance (whose direction spans "
                         "the d[k] channels only)"))
        for i, m in enumerate(self.design_models):
            if m.name in names:
                errs.append((f"design_models[{i}].name", f"duplicate model name {m.name!r}"))
            names.add(m.name)
            if m.model == "rigid":
                if m.contact:
                    errs.append((f"design_models[{i}].contact", "the rigid model has no contact parameters"))
                continue
            errs += override_errors(m.model, m.contact, f"design_models[{i}].contact")
        return errs


def load_study(path: str | Path | None) -> tuple[StudySpec, Path]:
    """The study and the folder its relative paths start from; default: the 3D study."""
    path = Path(path) if path else config_path("studies", "biped3d-exp")
    return load_spec(StudySpec, path), path.resolve().parent
