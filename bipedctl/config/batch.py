"""Batch file: runs of bipedctl commands, sweeps over study fields, dependencies between
runs and expectations on their results (``bipedctl batch BATCH.yaml``)."""

from __future__ import annotations

import re
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

COMMANDS = ("gait", "analyze", "design exp", "design h2", "design stride", "simulate", "robustness")
DESIGNS = ("design exp", "design h2", "design stride")  # the runs that write a controller.yaml
# command options a run may set, with their types (the CLI's options of the same name)
OPTIONS: dict[str, dict[str, type | tuple]] = {
    "gait": {},
    "analyze": {},
    "design exp": {},
    "design h2": {},
    "design stride": {"iterations": int, "max_rho": float, "impact_correction": float},
    "simulate": {"model": str, "contact": str, "steps": int, "perturb": float, "disturbance": float,
                 "seed": int, "trials": int, "max_fall_rate": float},
    "robustness": {"grid": str, "trials": int, "steps": int, "max_fall_rate": float},
}
# the files a sweep or a `set` may reach besides the study itself: "controller.kp", "gait.speed"
LINKED = ("controller", "gait")
EXPECT = re.compile(r"^\s*([A-Za-z_][\w.\[\]-]*)\s*(<=|>=|==|!=|<|>)\s*(\S+)\s*$")
NAME = r"^[A-Za-z0-9_.+-]+$"


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RunSpec(Strict):
    """One run: a command on a study, optionally swept over study fields."""

    name: str = Field(pattern=NAME)
    command: Literal["gait", "analyze", "design exp", "design h2", "design stride", "simulate", "robustness"]
    study: str | None = None  # relative to the batch file; default: the shipped 3D study
    gait: str | None = None  # `gait` only: a gait file instead of the study's
    # a run name (its design's controller.yaml) or a controller file
    controller: str | None = None
    compare: list[str] = []  # simulate / robustness: more controllers (run names or files)
    from_: str | None = Field(None, alias="from")  # design h2 / stride: the design run it starts from
    set: dict[str, Any] = {}  # fixed overrides of study fields ("exp.w", "controller.kp", "gait.speed")
    sweep: dict[str, list[Any]] = {}  # one run per point of the grid (Cartesian product)
    options: dict[str, Any] = {}  # command options (OPTIONS)
    expect: list[str] = []  # "final.spectral_radius < 0.7", "fall_rate <= 0.05"

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class BatchSpec(Strict):
    """A batch file: its runs, and defaults for them."""

    study: str | None = None  # the study of every run that names none (default: the shipped 3D one)
    runs: list[RunSpec] = Field(min_length=1)
    workers: int | None = Field(None, ge=1)  # default for --workers

    def semantic_errors(self) -> list[tuple[str, str]]:
        """Rules across fields: unique names, each command's options, expectations, from."""
        errs: list[tuple[str, str]] = []
        names = [r.name for r in self.runs]
        for i, r in enumerate(self.runs):
            where = f"runs[{i}]"
            if names.count(r.name) > 1 and names.index(r.name) == i:
                errs.append((f"{where}.name", f"two runs are named {r.name!r}"))
            allowed = OPTIONS[r.command]
            for key, value in r.options.items():
                if key not in allowed:
                    hint = ", ".join(allowed) or "none"
                    errs.append((f"{where}.options.{key}", f"unknown option of {r.command} (allowed: {hint})"))
                elif not _is(value, allowed[key]):
                    errs.append((f"{where}.options.{key}", f"expected {allowed[key].__name__}"))
            for key, values in r.sweep.items():
                if not values:
                    errs.append((f"{where}.sweep.{key}", "an empty list of values"))
            for k, e in enumerate(r.expect):
                if not EXPECT.match(e) or not _number(EXPECT.match(e).group(3)):
                    errs.append((f"{where}.expect[{k}]", "expected 'path op number', op one of < <= > >= == !="))
            if r.command == "design h2" and not r.from_:
                errs.append((f"{where}.from", "design h2 starts from an exp run: give its name"))
            if r.command == "design stride" and not r.from_:
                errs.append((f"{where}.from", "design stride starts from a design run: give its name"))
            if r.from_ and r.command not in ("design h2", "design stride"):
                errs.append((f"{where}.from", "only design h2 and design stride start from another run"))
            if r.gait and r.command != "gait":
                errs.append((f"{where}.gait", "only the gait command takes a gait file"))
            if r.compare and r.command not in ("simulate", "robustness"):
                errs.append((f"{where}.compare", "only simulate and robustness compare controllers"))
            if both := sorted(set(r.set) & set(r.sweep)):
                errs.append((f"{where}.sweep", "a field is both set and swept: " + ", ".join(both)))
        return errs


def _number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _is(value: Any, kind: type) -> bool:
    if kind is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, kind)
