"""Model mismatch: the robot spec with its inertial data perturbed (the robustness matrix's
±10% cells, and the sample robots a design may stabilize besides the nominal one)."""

from __future__ import annotations

import numpy as np

from bipedctl.config.robot import RobotSpec


def perturbed_robot(spec: RobotSpec, error: float, rng: np.random.Generator) -> RobotSpec:
    """Every link's mass and inertia scaled by independent factors U(1 − error, 1 + error)."""
    links = []
    for lk in spec.links:
        fm, fi = rng.uniform(1 - error, 1 + error, size=2)
        inertia = tuple(tuple(fi * v for v in row) for row in lk.inertia)
        links.append(lk.model_copy(update={"mass": fm * lk.mass, "inertia": inertia}))
    return spec.model_copy(update={"links": links})
