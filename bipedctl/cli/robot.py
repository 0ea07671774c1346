"""``bipedctl robot show|check|import|export-urdf|export-mjcf``."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Annotated

import typer
import yaml
from rich.table import Table

from bipedctl.cli.common import console, handles_bad_input, write_atomic
from bipedctl.cli.starter import starter_files
from bipedctl.config.contact import MujocoContactSpec
from bipedctl.config.errors import ConfigError
from bipedctl.config.loader import load_spec, validate
from bipedctl.config.robot import ImportMap, RobotSpec
from bipedctl.model import build_model, load_robot
from bipedctl.model.checks import run_checks
from bipedctl.model.legs import default_subsystems
from bipedctl.model.mjcf import to_mjcf
from bipedctl.model.urdf import to_urdf
from bipedctl.model.urdf_import import ImportProblem, import_urdf

app = typer.Typer(help="Inspect, check and export robot specs.", no_args_is_help=True)

RobotArg = Annotated[Path | None, typer.Argument(help="Robot YAML (default: the 3D biped).")]


@app.command()
@handles_bad_input
def show(robot: RobotArg = None) -> None:
    """Links, degrees of freedom, masses and subsystems."""
    spec = load_robot(robot)
    table = Table(title=f"{spec.name}: {spec.description}")
    for col in ("link", "parent", "joints", "mass [kg]", "COM [m]"):
        table.add_column(col)
    for lk in spec.ordered_links():
        joints = ", ".join(j.name + ("" if j.actuated else " (passive)") for j in lk.joints)
        if lk.parent is None:
            joints = "floating base: " + ", ".join(
                [f"{a} translation" for a in spec.base.translation] + [r.name for r in spec.base.rotation])
        table.add_row(lk.name, lk.parent or "—", joints, f"{lk.mass:.3f}",
                      " ".join(f"{c:+.3f}" for c in lk.com))
    console.print(table)
    n = len(spec.coordinates)
    console.print(f"total mass {sum(lk.mass for lk in spec.links):.2f} kg; single support: {n} DOF, "
                  f"{2 * n} states, {len(spec.actuators)} actuators; source: {spec.source or '—'}")
    sub = Table(title="subsystems")
    for col in ("name", "coordinates", "actuators", "measured global variables"):
        sub.add_column(col)
    for name, s in spec.subsystems.items():
        sub.add_row(name, ", ".join(s.coordinates), ", ".join(s.actuators),
                    ", ".join(s.global_variables) or "—")
    console.print(sub)


@app.command()
@handles_bad_input
def check(robot: RobotArg = None,
          samples: Annotated[int, typer.Option(help="Random states per check.")] = 20) -> None:
    """Physics checks on random states; exit 1 if any fails."""
    spec = load_robot(robot)
    results = run_checks(build_model(spec), samples=samples)
    table = Table(title=f"physics checks: {spec.name}")
    for col in ("check", "result", "detail"):
        table.add_column(col)
    for c in results:
        table.add_row(c.name, "[green]pass[/]" if c.passed else "[red]FAIL[/]", c.detail)
    console.print(table)
    if not all(c.passed for c in results):
        raise typer.Exit(1)


@app.command("export-urdf")
@handles_bad_input
def export_urdf(robot: RobotArg = None,
                out: Annotated[Path, typer.Option("-o", "--out", help="URDF file to write.")] = Path(
                    "robot.urdf")) -> None:
    """Write a URDF (load it with a free-flyer root joint)."""
    write_atomic(out, to_urdf(load_robot(robot)))
    console.print(f"wrote {out}")


@app.command("export-mjcf")
@handles_bad_input
def export_mjcf(robot: RobotArg = None,
                contact: Annotated[Path | None, typer.Option(help="MuJoCo contact YAML (foot radius, solref, "
                                                              "friction, time step).")] = None,
                out: Annotated[Path, typer.Option("-o", "--out", help="MJCF file to write.")] = Path(
                    "robot.xml")) -> None:
    """Write the robot as MJCF: free-floating torso, floor, sphere feet, one motor per actuator."""
    spec = load_robot(robot)
    c = load_spec(MujocoContactSpec, contact) if contact else MujocoContactSpec()
    write_atomic(out, to_mjcf(spec, c))
    console.print(f"wrote {out}")


@app.command("import")
@handles_bad_input
def import_(urdf: Annotated[Path, typer.Argument(help="URDF file.")],
            out: Annotated[Path, typer.Option("--out", help="Folder for robot.yaml and its starter files.")],
            map_file: Annotated[Path | None, typer.Option("--map", help="Map YAML: forward axis, feet, "
                                                          "subsystems, mirror pairs.")] = None) -> None:
    """A robot spec from a URDF, with a starter gait, controller and study beside it: then
    `bipedctl design exp DIR/study.yaml` runs with no edits."""
    mp = load_spec(ImportMap, map_file) if map_file else ImportMap()
    if not urdf.is_file():
        raise ConfigError(str(urdf), "", "file not found")
    try:
        imp = import_urdf(urdf.read_text(), mp.forward, mp.model_dump()["feet"], mp.name, mp.symmetrize)
    except ImportProblem as exc:
        raise ConfigError(str(urdf), "", str(exc)) from None
    data = imp.spec | {"mirror": mp.mirror, "source": f"bipedctl robot import {urdf.name}"}
    data["subsystems"] = mp.model_dump()["subsystems"] or {}
    spec = validate(RobotSpec, data, str(urdf))
    if not mp.subsystems:
        spec = validate(RobotSpec, data | {"subsystems": default_subsystems(spec)}, str(urdf))
        imp.notes.append("subsystems: " + "; ".join(f"{k}: {', '.join(v.coordinates)}"
                                                     for k, v in spec.subsystems.items()))
    starters = starter_files(spec)
    header = "".join(f"# {line}\n" for line in [f"imported from {urdf} by `bipedctl robot import`", *imp.notes])
    out.mkdir(parents=True, exist_ok=True)
    dump = functools.partial(yaml.safe_dump, sort_keys=False, default_flow_style=None)
    write_atomic(out / "robot.yaml", header + dump(spec.model_dump(mode="json")))
    for kind, content in starters.items():
        write_atomic(out / f"{kind}.yaml", f"# starter {kind} for {spec.name}, scaled from the shipped 3D "
                     f"biped's (`bipedctl robot import`)\n" + dump(content))
    for line in imp.notes:
        console.print(f"  {line}", highlight=False)
    console.print(f"wrote {out}/robot.yaml, gait.yaml, controller.yaml, study.yaml")
