"""Gait design: a period-one walking orbit (Assumption 1). The chain is the NLP
(:mod:`bipedctl.gait.transcription`: multiple shooting on a coarse RK4 grid, Ipopt), its
refinement onto the production grid with the timing correction (:mod:`bipedctl.gait.refine`),
and the orbit artifact with its figures of merit (:mod:`bipedctl.gait.metrics`)."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bipedctl.config.gait import GaitSpec
from bipedctl.gait.metrics import gait_metrics, node_signals
from bipedctl.gait.orbit import LeftStep, Orbit, StepSolution
from bipedctl.gait.refine import correct_timing, refine_orbit
from bipedctl.gait.scales import GaitScale
from bipedctl.gait.transcription import GaitNLP, _mirrored, default_phasing, goal_of, phasing_vector
from bipedctl.model.mirror import mirror_matrix
from bipedctl.model.robot import RobotModel

__all__ = ["GaitSolution", "StepSolution", "default_phasing", "node_signals", "phasing_vector",
           "refine_orbit", "solve_gait", "to_orbit"]


@dataclass
class GaitSolution:
    steps: list[StepSolution]  # [right] (symmetric gait: left = its mirror) or [right, left]
    solver_status: str
    solver_iterations: int
    seconds: float
    constraint_violation: float  # max over shooting defects, dynamics and constraints
    objective: str
    stages: list[dict]
    nlp_values: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)  # the NLP optimum by name
    heading_torque: float = 0.0  # free gait: torque offset that closes the refined orbit's heading [N m]
    fixed_point_residual: float = 0.0  # ‖r‖∞ of the refined orbit's periodicity, impacts and guards


def solve_gait(model: RobotModel, spec: GaitSpec, *, log: Callable[[str], None] | None = None,
               print_level: int = 0, warm: dict[str, np.ndarray] | None = None) -> GaitSolution:
    """Design the orbit; raises nothing on failure, the status says what happened.

    Symmetric gait: the right step, periodic through the R→L impact and the mirror S.
    Free gait: a right and a left step, periodic through both impacts, warm-started from
    the symmetric optimum mirrored; see :func:`refine_orbit` for its heading."""
    spec = GaitScale.of(model).resolved(spec)  # the defaults in the robot's own units
    t_start = time.perf_counter()
    if not spec.symmetric and warm is None:  # a cold free 3D NLP crawls; its symmetric twin does not
        if log:
            log("free gait: the symmetric optimum first, mirrored as the initial guess")
        twin = solve_gait(model, spec.model_copy(update={"symmetric": True, "substeps": 1}), log=log,
                          print_level=print_level)
        if twin.solver_status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            warm = _mirrored(model, twin.nlp_values)
    nlp = GaitNLP.build(model, spec, warm, print_level, log)
    goal = goal_of(spec, len(nlp.steps))
    # the CMT optimum straight from the cold guess; effort first only if that fails
    p_final = 0.0 if spec.objective == "effort" else 1.0
    sol, ok = nlp.solve(p_final, spec.objective, nlp.guess, goal)
    if not ok and p_final == 1.0:
        sol, ok = nlp.solve(0.0, "effort", nlp.guess, goal)
        if ok:
            sol, ok = nlp.solve(1.0, "cmt", np.array(sol["x"]).ravel(), goal)
    viol = nlp.violation(sol)
    result, sol, heading_torque, resid = correct_timing(model, spec, nlp, sol, ok, p_final, goal, log)
    stages = nlp.stages
    return GaitSolution(result, stages[-1]["status"], sum(s["iterations"] for s in stages),
                        time.perf_counter() - t_start, max(viol, resid), spec.objective, stages,
                        nlp.tr.values(np.array(sol["x"]).ravel()), heading_torque, resid)


def to_orbit(model: RobotModel, sol: GaitSolution, hashes: dict[str, str] | None = None) -> Orbit:
    """The orbit artifact of a solved gait, with its figures of merit."""
    S = mirror_matrix(model.spec)
    act = model.index(model.actuators)
    right = sol.steps[0]
    left = None
    if len(sol.steps) == 2:
        lf = sol.steps[1]
        left = LeftStep(lf.nodes, lf.T, lf.alpha, lf.c, lf.theta_range)
    orbit = Orbit(model.spec.name, right.nodes, right.T, right.alpha, right.c, right.theta_range, S,
                  S[np.ix_(act, act)], hashes or {}, {}, left)
    orbit.metrics = gait_metrics(model, orbit) | {
        "solver_status": sol.solver_status, "solver_iterations": sol.solver_iterations,
        "seconds": sol.seconds, "constraint_violation": sol.constraint_violation,
        "heading_torque": sol.heading_torque, "fixed_point_residual": sol.fixed_point_residual,
        "objective": sol.objective, "stages": sol.stages}
    return orbit
