"""Robustness grid: the conditions (rows) every controller (column) is walked under."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PositiveInt

from bipedctl.config.contact import CONTACT_SPECS, ContactSpec, MujocoContactSpec, override_errors
from bipedctl.config.loader import config_path, load_spec

CONTACT_OF = CONTACT_SPECS


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


GroundStep = Annotated[float, Field(ge=-0.05, le=0.05)]  # [m] per touchdown
GroundRoughness = Annotated[float, Field(ge=0, le=0.05)]  # [m], std of the foothold heights


class Ground(Strict):
    """Ground that is not flat (rigid or MuJoCo contact): every touchdown ``step`` higher than
    its stance foot (stairs), and footholds at heights N(0, roughness²) each [m]."""

    step: GroundStep = 0.0
    roughness: GroundRoughness = 0.0

    @property
    def flat(self) -> bool:
        return not (self.step or self.roughness)

    def heights(self, steps: int, rng: np.random.Generator) -> np.ndarray | None:
        """The touchdown heights of ``steps`` phases, each above its stance foot (None: flat)."""
        if self.flat:
            return None
        footholds = self.roughness * rng.normal(size=steps + 1)
        return self.step + np.diff(footholds)


class Cell(Strict):
    """One condition: a simulator, its contact overrides and the uncertainty applied."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.+-]+$")
    model: Literal["rigid", "compliant", "mujoco"]
    contact: dict[str, float | str | list[float]] = {}  # overrides of the model's contact spec
    disturbance: float = Field(0.0, ge=0)  # std of d[k] on the post-impact velocities [rad/s]
    mass_error: float = Field(0.0, ge=0, lt=1)  # every link mass and inertia × U(1 − a, 1 + a), per trial
    torque_limit: float | Literal["gait"] | None = None  # saturation [N m]; "gait": the gait's limit
    # ground that is not flat (rigid or MuJoCo): see Ground
    ground_step: GroundStep = 0.0
    ground_roughness: GroundRoughness = 0.0

    def ground(self, steps: int, rng: np.random.Generator) -> np.ndarray | None:
        """The touchdown heights of ``steps`` phases, each above its stance foot (None: flat)."""
        return Ground(step=self.ground_step, roughness=self.ground_roughness).heights(steps, rng)

    def contact_spec(self) -> ContactSpec | MujocoContactSpec | None:
        kind = CONTACT_OF.get(self.model)
        if kind is None:
            return None
        return kind.model_validate(self.contact)


class RobustnessGrid(Strict):
    trials: PositiveInt = 10
    steps: PositiveInt = 100
    perturb: float = Field(0.01, ge=0)  # std of the initial velocity perturbation [rad/s]
    seed: int = 0
    # wall-clock seconds per walk (None: no limit). A walk still running then stops and counts
    # against its cell (reason "stopped: over the wall-clock limit"): a compliant walk once
    # ran for more than 28 min, holding a worker and the whole matrix's output
    trial_seconds: float | None = Field(None, gt=0)
    cells: list[Cell] = Field(min_length=1)

    def semantic_errors(self) -> list[tuple[str, str]]:
        errs, names = [], set()
        for i, c in enumerate(self.cells):
            if c.name in names:
                errs.append((f"cells[{i}].name", f"duplicate cell name {c.name!r}"))
            names.add(c.name)
            if (c.ground_step or c.ground_roughness) and c.model == "compliant":
                errs.append((f"cells[{i}].ground_step", "uneven ground is a rigid or MuJoCo condition"))
            if c.contact and c.model == "rigid":
                errs.append((f"cells[{i}].contact", "the rigid model has no contact parameters"))
                continue
            if c.model in CONTACT_OF:
                errs += override_errors(c.model, c.contact, f"cells[{i}].contact")
        return errs


def load_grid(path: str | Path | None) -> RobustnessGrid:
    """The grid at ``path``; with none, the shipped default."""
    return load_spec(RobustnessGrid, path or config_path("robustness", "default"))

