"""``bipedctl schema KIND``: the JSON schema of a spec file, from its pydantic model."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from bipedctl.config.contact import ContactSpec, MujocoContactSpec
from bipedctl.config.controller import ControllerSpec
from bipedctl.config.gait import GaitSpec
from bipedctl.config.robot import RobotSpec
from bipedctl.config.robustness import RobustnessGrid
from bipedctl.config.study import StudySpec

SCHEMAS = {"robot": RobotSpec, "gait": GaitSpec, "controller": ControllerSpec, "study": StudySpec,
           "contact": ContactSpec, "mujoco-contact": MujocoContactSpec, "robustness": RobustnessGrid}


def schema(kind: Annotated[str, typer.Argument(help=f"One of: {', '.join(SCHEMAS)}.")]) -> None:
    """Print the JSON schema of a spec file: every key, its type, default and constraints."""
    if kind not in SCHEMAS:
        typer.echo(f"error: unknown spec kind {kind!r}; expected one of {', '.join(SCHEMAS)}", err=True)
        raise typer.Exit(2)
    typer.echo(json.dumps(SCHEMAS[kind].model_json_schema(), indent=2))
