"""``bipedctl robustness``: the robustness matrix. Rows are conditions (contact models,
disturbances, model errors, saturation), columns controllers; every cell walks each
controller K times from perturbed starts under the same seeds. The (cell, controller, trial)
runs are independent and spread over processes."""

from __future__ import annotations

import os
import time
from collections import Counter
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from bipedctl.cli.analyze import StudyArg
from bipedctl.cli.common import console, handles_bad_input, is_terminal, write_atomic, write_json, write_page
from bipedctl.cli.simulate import check_model, make_simulator
from bipedctl.cli.study import Study
from bipedctl.config.errors import ConfigError
from bipedctl.config.robustness import Cell, RobustnessGrid, load_grid
from bipedctl.gait import load_gait
from bipedctl.gait.scales import GaitScale
from bipedctl.model import build_model
from bipedctl.model.mismatch import perturbed_robot
from bipedctl.model.robot import TORSO_ROLES
from bipedctl.parallel import completed
from bipedctl.report.meta import provenance
from bipedctl.report.plots import save_png
from bipedctl.sim.switching import TIMED_OUT

_OPEN: dict = {}  # per worker process: (study, controller) → (Study, orbit)


def _open(study: Path | None, controller: Path | None):
    key = (str(study), str(controller))
    if key not in _OPEN:
        st = Study.open(study, controller)
        _OPEN[key] = (st, st.orbit())
    return _OPEN[key]


def cell_trial(study: Path | None, controller: Path | None, cell: Cell, steps: int, perturb: float,
               seed: int, time_limit: float | None = None) -> dict:
    """One walk of one controller in one cell; the seed fixes the start, d[k] and the model
    error; ``time_limit`` [s] stops a walk that runs longer (see RobustnessGrid.trial_seconds)."""
    t0 = time.perf_counter()
    st, orbit = _open(study, controller)
    rng = np.random.default_rng(seed)
    n = st.model.n
    x0 = orbit.x_star.copy()
    x0[n:] += perturb * rng.normal(size=n)
    d = cell.disturbance * rng.normal(size=(steps, n)) if cell.disturbance else None
    robot = build_model(perturbed_robot(st.model.spec, cell.mass_error, rng)) if cell.mass_error else None
    limit = (GaitScale.of(st.model).resolved(load_gait(st.paths["gait"])).torque_limit
             if cell.torque_limit == "gait" else cell.torque_limit)
    ground = cell.ground(steps, rng)
    sim = make_simulator(st, orbit, st.layout.xi0, cell.model, cell.contact_spec(), steps, limit, robot,
                         uneven_ground=ground is not None)
    uneven = {} if ground is None else {"ground": ground}  # rigid or MuJoCo
    r = sim.run(x0, steps, d, time_limit=time_limit, **uneven)
    out = {"seed": seed, "fell": r.fell, "reason": r.reason, "steps": r.steps,
           "seconds": time.perf_counter() - t0,
           "mean_com_velocity_deviation": float(np.mean(r.com_velocity_deviation))
           if len(r.com_velocity_deviation) else float("nan")}
    tail = r.samples[-10:]  # the last 20 steps = 10 strides
    for angle, k in st.model.torso_angles().items():
        if not r.fell and len(tail):
            out[f"mean_{angle}"] = float(tail[:, k].mean())
    return out



def summarize(cell: Cell, trials: list[dict]) -> dict:
    """Fall rate, mean steps, fall reasons, COM-velocity deviation and the mean torso yaw and
    roll over the last 20 steps of the walks that did not fall. A walk stopped by the
    wall-clock limit did not complete its steps: it counts in the fall rate, and apart
    (``unfinished``)."""
    params = cell.model_dump(exclude={"name", "model"})
    spec = cell.contact_spec()  # the overrides as the contact spec read them (YAML's 1.0e8 is a string)
    params["contact"] = {k: getattr(spec, k) for k in cell.contact}
    out = {"model": cell.model, "parameters": params,
           "trials": len(trials), "fall_rate": float(np.mean([t["fell"] for t in trials])),
           "mean_steps": float(np.mean([t["steps"] for t in trials])),
           "fall_reasons": dict(Counter(t["reason"] for t in trials if t["fell"])),
           "unfinished": sum(t["reason"] == TIMED_OUT for t in trials),  # stopped by trial_seconds
           "mean_com_velocity_deviation": float(np.nanmean([t["mean_com_velocity_deviation"] for t in trials]))}
    for angle in (f"torso_{role}" for role, _ in TORSO_ROLES):
        vals = [t[f"mean_{angle}"] for t in trials if f"mean_{angle}" in t]
        out[f"mean_{angle}"] = float(np.mean(vals)) if vals else None
    out["seconds"] = float(sum(t.get("seconds", 0.0) for t in trials))  # CPU time of the cell's walks
    out["runs"] = trials
    return out


def _label(path: Path | None, used: set[str]) -> str:
    """A column name: the design folder of a controller.yaml, else the file's stem."""
    if path is None:
        name = "study default"
    else:
        name = path.parent.name if path.name == "controller.yaml" and path.parent.name else path.stem
    base, k = name, 2
    while name in used:
        name, k = f"{base}-{k}", k + 1
    used.add(name)
    return name


def run_matrix(study: Path | None, controllers: list[Path | None], grid: RobustnessGrid, workers: int,
               log=None) -> dict[str, dict[str, dict]]:
    """{cell: {controller label: summary}} of the whole grid."""
    used: set[str] = set()
    labels = [_label(c, used) for c in controllers]
    cost = {"compliant": 0, "mujoco": 1, "rigid": 2}  # slowest first: the pool ends together
    tasks = [(cell, label, ctrl, grid.seed + k) for cell in sorted(grid.cells, key=lambda c: cost[c.model])
             for label, ctrl in zip(labels, controllers, strict=True) for k in range(grid.trials)]
    results: dict[tuple[str, str], list[dict]] = {}
    args = [(study, ctrl, cell, grid.steps, grid.perturb, seed, grid.trial_seconds) for cell, _, ctrl, seed in tasks]
    for done, (i, trial, exc) in enumerate(completed(cell_trial, args, workers), 1):
        if exc is not None:  # a crashed run is a failed trial, reported with its error
            trial = {"seed": None, "fell": True, "reason": f"error: {type(exc).__name__}: {exc}"[:200],
                     "steps": 0, "mean_com_velocity_deviation": float("nan")}
        key = (tasks[i][0].name, tasks[i][1])
        results.setdefault(key, []).append(trial)
        if log:
            log(done, len(tasks), key, trial)
    return {cell.name: {label: summarize(cell, sorted(results[(cell.name, label)], key=lambda t: t["seed"] or 0))
                        for label in labels} for cell in grid.cells}


@handles_bad_input
def robustness(study: StudyArg = None,
               controller: Annotated[Path | None, typer.Option(help="Controller YAML (a design's).")] = None,
               compare: Annotated[list[Path] | None, typer.Option(help="More controllers (columns).")] = None,
               grid: Annotated[Path | None, typer.Option(help="Grid YAML (default: the shipped one).")] = None,
               trials: Annotated[int | None, typer.Option(min=1, help="Override the grid's trials.")] = None,
               steps: Annotated[int | None, typer.Option(min=2, help="Override the grid's steps.")] = None,
               cells: Annotated[str | None, typer.Option(help="Only these cells of the grid (comma-separated names).")]
               = None,
               trial_seconds: Annotated[float | None, typer.Option(
                   min=1, help="Wall-clock limit per walk [s] (overrides the grid's trial_seconds).")] = None,
               max_fall_rate: Annotated[float, typer.Option(help="Exit 1 when a cell falls more often.")] = 0.0,
               workers: Annotated[int, typer.Option(min=1, help="Parallel processes.")] = os.cpu_count() or 1,
               out: Annotated[Path, typer.Option("--out")] = Path("out/robustness")) -> None:
    """The robustness matrix: DIR/robustness.json and DIR/robustness.png (fall rate per cell
    and controller). Exit 1 when any cell's fall rate exceeds --max-fall-rate."""
    g = load_grid(grid)
    overrides = (("trials", trials), ("steps", steps), ("trial_seconds", trial_seconds))
    g = g.model_copy(update={k: v for k, v in overrides if v is not None})
    if cells is not None:
        g = g.model_copy(update={"cells": _chosen_cells(g, cells)})
    for i, cell in enumerate(g.cells):
        try:
            check_model(cell.model, None)
        except ConfigError as exc:
            raise ConfigError(str(grid or "default grid"), f"cells[{i}].model", exc.message) from None
    controllers = [controller, *(compare or [])]
    opened = [Study.open(study, c) for c in controllers]  # bad input before any work
    # the inputs' hashes as the walks read them: a long run's files may be edited meanwhile
    inputs = opened[0].hashes()
    console.print(f"robustness: {len(g.cells)} cells × {len(controllers)} controllers × {g.trials} trials "
                  f"of {g.steps} steps on {workers} processes")
    terminal = is_terminal()

    def log(done, total, key, trial):
        if not terminal or done == total or trial["fell"]:
            console.print(f"[{done}/{total}] {key[0]} / {key[1]} seed {trial['seed']}: "
                          f"{trial['reason']} after {trial['steps']} steps", highlight=False)

    t0 = time.perf_counter()
    matrix = run_matrix(study, controllers, g, workers, log)
    wall = time.perf_counter() - t0
    labels = list(next(iter(matrix.values())))
    report = {"grid": g.model_dump(), "controllers": {lb: str(c) if c else "study default"
                                                       for lb, c in zip(labels, controllers, strict=True)},
              "cells": matrix, "max_fall_rate": max_fall_rate, "workers": workers, "wall_seconds": wall,
              "worst_fall_rate": {lb: max(matrix[c][lb]["fall_rate"] for c in matrix) for lb in labels},
              "provenance": provenance(inputs)}
    out.mkdir(parents=True, exist_ok=True)
    _heat_map(matrix, labels, out / "robustness.png")
    write_json(out / "robustness.json", report)
    write_page(out)
    write_atomic(out / "README.txt", "robustness.png: fall rate per cell (rows) and controller (columns), "
                 "annotated with the fall rate and the mean number of steps walked.\n")
    _print_table(matrix, labels)
    if any(matrix[c][lb]["fall_rate"] > max_fall_rate for c in matrix for lb in labels):
        raise typer.Exit(1)


def _chosen_cells(grid: RobustnessGrid, names: str) -> list:
    """The grid's cells named in ``names`` (comma-separated), in the grid's order."""
    wanted = [n.strip() for n in names.split(",") if n.strip()]
    known = [c.name for c in grid.cells]
    unknown = [n for n in wanted if n not in known]
    if unknown or not wanted:
        raise ConfigError("--cells", "", f"unknown cells {unknown} (the grid has {known})" if unknown
                          else "no cell named")
    return [c for c in grid.cells if c.name in wanted]


def _print_table(matrix: dict, labels: list[str]) -> None:
    from rich.table import Table

    table = Table(title="fall rate (mean steps)")
    table.add_column("cell")
    for lb in labels:
        table.add_column(lb)
    for cell, row in matrix.items():
        table.add_row(cell, *(f"{row[lb]['fall_rate']:.2f} ({row[lb]['mean_steps']:.0f})" for lb in labels))
    console.print(table)


def _heat_map(matrix: dict, labels: list[str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = list(matrix)
    rate = np.array([[matrix[c][lb]["fall_rate"] for lb in labels] for c in cells])
    fig, ax = plt.subplots(figsize=(2.2 + 1.8 * len(labels), 0.9 + 0.38 * len(cells)))
    im = ax.imshow(rate, cmap="RdYlGn_r", vmin=0, vmax=1, aspect="auto")
    for i, c in enumerate(cells):
        for j, lb in enumerate(labels):
            ax.text(j, i, f"{rate[i, j]:.1f} ({matrix[c][lb]['mean_steps']:.0f})", ha="center", va="center",
                    fontsize=8, color="white" if rate[i, j] > 0.75 else "black")
    ax.set_xticks(range(len(labels)), labels, fontsize=8)
    ax.set_yticks(range(len(cells)), cells, fontsize=8)
    ax.xaxis.tick_top()
    fig.colorbar(im, ax=ax, label="fall rate")
    fig.tight_layout()
    save_png(fig, path, 110)
    plt.close(fig)
