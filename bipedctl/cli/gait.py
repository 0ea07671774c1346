"""``bipedctl gait``: design the periodic walking orbit."""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from bipedctl.cli.common import console, handles_bad_input, is_terminal, write_json, write_page
from bipedctl.config.loader import config_path, spec_hash
from bipedctl.gait import cache_dir, load_gait
from bipedctl.gait.optimize import node_signals
from bipedctl.gait.service import GaitFailed, design_orbit
from bipedctl.model import build_model, load_robot
from bipedctl.report.meta import provenance
from bipedctl.report.plots import gait_plots


@handles_bad_input
def gait(spec: Annotated[Path | None, typer.Argument(help="Gait YAML (default: 3D, 0.6 m/s).")] = None,
         out: Annotated[Path, typer.Option("--out")] = Path("out/gait"),
         verbose: Annotated[bool, typer.Option(help="Show Ipopt's iterations.")] = False) -> None:
    """Trajectory optimization of a symmetric period-one gait; writes orbit.npz."""
    gait_path = Path(spec) if spec else config_path("gaits", "biped3d-0.6")
    gspec = load_gait(gait_path)
    robot_path = (gait_path.resolve().parent / gspec.robot)
    model = build_model(load_robot(robot_path))
    failed = None
    with console.status("optimizing the gait…", spinner="dots") if is_terminal() and not verbose \
            else nullcontext():
        try:
            orbit = design_orbit(model, robot_path, gait_path, log=console.log,
                                 print_level=5 if verbose else 0)
        except GaitFailed as exc:
            failed, orbit = str(exc), exc.orbit
    m = orbit.metrics
    table = Table(title=f"gait: {gait_path.name}")
    table.add_column("quantity")
    table.add_column("value")
    for k in ("step_length", "step_duration", "speed", "cmt", "peak_torque", "min_normal_force",
              "max_friction_ratio", "constraint_violation", "fixed_point_residual", "solver_status", "seconds"):
        v = m[k]
        table.add_row(k, f"{v:.5g}" if isinstance(v, float) else str(v))
    console.print(table)
    out.mkdir(parents=True, exist_ok=True)
    if not failed:
        orbit.save(out / "orbit.npz")
        orbit.save(cache_dir() / "orbits" / f"{orbit.hashes['key']}.npz")  # `analyze`, `design` find it
        _plots(model, orbit, out / "gait.png")
    write_json(out / "report.json", {"status": "failed" if failed else "ok", "reason": failed,
                                     "metrics": m, "provenance": provenance(
                                         {"robot": spec_hash(robot_path), "gait": spec_hash(gait_path)})})
    write_page(out)
    if failed:
        console.print(f"[red]gait failed:[/] {failed}")
        raise typer.Exit(1)


def _plots(model, orbit, path: Path) -> None:
    ph = orbit.phase("R")
    X = ph.nodes
    u, _, F = node_signals(model, orbit, "R")
    swing = model.pinned("R").swing_foot
    height = np.array([float(swing(X[:model.n, k], X[model.n:, k])[0][2]) for k in range(ph.steps + 1)])
    t = np.linspace(0, ph.T, ph.steps + 1)
    gait_plots(path, ph.theta(), X[:model.n], model.coordinates, u, model.actuators, t, height,
               F[:, 2], np.hypot(F[:, 0], F[:, 1]) / F[:, 2])
