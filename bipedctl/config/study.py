"""Study spec: ties a robot, a gait, a controller structure and the design settings."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, PositiveInt

from bipedctl.config.loader import config_path, load_spec


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ExpDesign(Strict):
    w: PositiveFloat = 0.1
    max_iter: PositiveInt = 10
    target_rho: PositiveFloat = 1.0
    step: Literal["relaxed", "paper"] = "relaxed"


class H2Design(Strict):
    w: PositiveFloat = 0.1
    max_iter: PositiveInt = 3
    target_h2: PositiveFloat | None = None
    max_rho: float = Field(0.9, gt=0, le=1)  # stability margin kept by the H2 iterations


class StudySpec(Strict):
    name: str
    robot: str
    gait: str
    controller: str
    exp: ExpDesign = ExpDesign()
    h2: H2Design = H2Design()
    disturbance_channels: Literal["velocities"] = "velocities"
    # H2 performance output c = C x: the COM velocity (the paper's) or the whole state
    output: Literal["com_velocity", "state"] = "com_velocity"
    orbit: str | None = Field(None, description="shipped orbit file (used when its hashes match)")


def load_study(path: str | Path | None) -> tuple[StudySpec, Path]:
    """The study and the folder its relative paths start from; default: the 3D study."""
    path = Path(path) if path else config_path("studies", "biped3d-exp")
    return load_spec(StudySpec, path), path.resolve().parent
