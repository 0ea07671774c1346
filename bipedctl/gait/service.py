"""Design the orbit of a (robot, gait) pair or reload it from the cache / a shipped file."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from bipedctl.config.errors import ConfigError
from bipedctl.config.loader import spec_hash
from bipedctl.gait import cache_dir, load_gait, orbit_key
from bipedctl.gait.optimize import phasing_vector, solve_gait, to_orbit
from bipedctl.gait.orbit import Orbit
from bipedctl.gait.scales import GaitScale, infeasible
from bipedctl.gait.transcription import static_torque_problems
from bipedctl.model.mirror import mirror_asymmetry
from bipedctl.model.robot import RobotModel

MIRROR_TOL = 1e-9  # relative; above it a symmetric gait becomes a free one


class GaitFailed(RuntimeError):
    """The optimizer did not find an orbit that meets the spec (exit status 1)."""

    def __init__(self, message: str, orbit: Orbit | None = None) -> None:
        super().__init__(message)
        self.orbit = orbit


def gait_is_valid(orbit: Orbit, tol: float) -> str | None:
    """None if the orbit is acceptable, else why not."""
    m = orbit.metrics
    if m.get("solver_status") not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        return f"the gait optimizer failed: {m.get('solver_status')}"
    if m.get("constraint_violation", 1.0) > tol:
        return f"constraint violation {m['constraint_violation']:.1e} exceeds {tol:.0e}"
    for s in ("R", "L"):
        if not np.all(np.diff(orbit.phase(s).theta()) > 0):
            return f"the phasing variable θ is not strictly increasing on the {s} stance phase"
    return None


def design_orbit(model: RobotModel, robot_path: Path, gait_path: Path,
                 log: Callable[[str], None] | None = None, print_level: int = 0) -> Orbit:
    spec = load_gait(gait_path)
    try:
        phasing_vector(model, spec)
    except ConfigError as exc:
        raise ConfigError(str(gait_path), exc.key_path, exc.message) from None
    problems = infeasible(model, spec) + static_torque_problems(model, spec)  # before any solve
    if problems:
        raise ConfigError(str(gait_path), *problems[0], more=problems[1:])
    asymmetry = mirror_asymmetry(model)
    if spec.symmetric and asymmetry > MIRROR_TOL:  # a mirrored left step would not be the robot's
        if log:
            log(f"the robot is not mirror symmetric (mirrored left and right dynamics differ by "
                f"{asymmetry:.1e}, relative): designing a free gait, both steps, instead of a symmetric one")
        spec = spec.model_copy(update={"symmetric": False})
    sol = solve_gait(model, spec, log=log, print_level=print_level)
    orbit = to_orbit(model, sol, {"key": orbit_key(robot_path, gait_path),
                                  "robot": spec_hash(robot_path), "gait": spec_hash(gait_path)})
    orbit.metrics["settings"] = GaitScale.of(model).resolved(spec).model_dump()  # the values used
    orbit.metrics["mirror_asymmetry"] = asymmetry
    why = gait_is_valid(orbit, spec.fixed_point_tol)
    if why:
        raise GaitFailed(why, orbit)
    return orbit


def obtain_orbit(model: RobotModel, robot_path: Path, gait_path: Path,
                 shipped: Path | None = None, log: Callable[[str], None] | None = None) -> Orbit:
    """A shipped or cached orbit whose hashes match the inputs, else a new design (cached)."""
    key = orbit_key(robot_path, gait_path)
    cached = cache_dir() / "orbits" / f"{key}.npz"
    for candidate in (shipped, cached):
        if candidate is not None and Path(candidate).is_file():
            orbit = Orbit.load(Path(candidate))
            if orbit.hashes.get("key") == key:
                if log:
                    log(f"orbit loaded from {candidate}")
                return orbit
    if log:
        log("designing the gait (no cached orbit matches the robot and gait files)")
    orbit = design_orbit(model, robot_path, gait_path, log=log)
    orbit.save(cached)
    return orbit


def refined_orbit(model: RobotModel, orbit: Orbit, factor: int) -> Orbit:
    """The same gait on a grid ``factor`` times finer (Newton on the fine multiple-shooting
    equations, u*(θ) fixed), for gains whose fastest closed-loop mode the production grid
    cannot follow. Cached beside the orbit it refines. A free gait is refined by its gait
    file's ``substeps`` instead (its heading closure is part of the gait solve)."""
    import dataclasses

    from bipedctl.gait.optimize import StepSolution, refine_orbit

    if not orbit.symmetric:
        raise GaitFailed(f"the gains need a grid {factor}× finer: raise the free gait's substeps {factor}×")
    key = f"{orbit.hashes.get('key', 'orbit')}-x{factor}"
    cached = cache_dir() / "orbits" / f"{key}.npz"
    if cached.is_file():
        return Orbit.load(cached)
    right = StepSolution("R", orbit.nodes, orbit.T, orbit.alpha, orbit.c, tuple(orbit.theta_range))
    steps, _, residual = refine_orbit(model, [right], factor, mirror=orbit.mirror)
    if residual > 1e-8:
        raise GaitFailed(f"refining the orbit {factor}× left a fixed-point residual of {residual:.2e}")
    fine = dataclasses.replace(orbit, nodes=steps[0].nodes, T=steps[0].T,
                               hashes=orbit.hashes | {"key": key},
                               metrics=orbit.metrics | {"refined": factor, "refined_residual": residual})
    fine.save(cached)
    return fine
