"""``bipedctl simulate``: walk the designed controller in the rigid hybrid model, on
compliant (Hunt–Crossley + LuGre) ground, or in MuJoCo."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from pydantic import ValidationError
from rich.progress import Progress

from bipedctl.cli.analyze import StudyArg
from bipedctl.cli.common import console, handles_bad_input, write_atomic, write_json, write_page
from bipedctl.cli.study import Study
from bipedctl.config.contact import CONTACT_SPECS, MujocoContactSpec
from bipedctl.config.errors import ConfigError
from bipedctl.config.loader import load_spec
from bipedctl.config.robustness import Ground
from bipedctl.gait import load_gait
from bipedctl.model.legs import RobotScale
from bipedctl.model.units import in_robot_units
from bipedctl.parallel import parallel_map
from bipedctl.report.animation import stick_figure_gif
from bipedctl.report.meta import provenance
from bipedctl.report.plots import simulation_plot
from bipedctl.sim import CompliantSimulator, RigidSimulator
from bipedctl.sim.mujoco_sim import MujocoMissing, MujocoSimulator, import_mujoco
from bipedctl.sim.summary import monte_carlo_summary, walk_summary

MODELS = ("rigid", "compliant", "mujoco")


def contact_spec(model: str, contact: Path | None):
    """The contact spec of a soft-contact model (the file's, or the default); None for rigid."""
    if model not in CONTACT_SPECS:
        return None
    kind = CONTACT_SPECS[model]
    return load_spec(kind, contact) if contact else kind()


def check_model(model: str, contact: Path | None) -> None:
    """Bad model choices are bad input (exit 2): unknown name, a contact file for the rigid
    model, MuJoCo not installed."""
    if model not in MODELS:
        raise ConfigError("--model", "", f"unknown contact model {model!r} (available: {', '.join(MODELS)})")
    if contact and model == "rigid":
        raise ConfigError("--contact", "", "a contact file needs --model compliant or mujoco")
    if model == "mujoco":
        try:
            import_mujoco()
        except MujocoMissing as exc:
            raise ConfigError("--model mujoco", "", str(exc)) from None


def ground_of(model: str, step: float, roughness: float) -> Ground:
    """The ground of ``--ground-step`` / ``--ground-roughness``: out-of-range values, or uneven
    ground under the compliant model (whose contact has one floor), are bad input (exit 2)."""
    try:
        ground = Ground(step=step, roughness=roughness)
    except ValidationError as exc:
        err = exc.errors()[0]
        raise ConfigError(f"--ground-{err['loc'][0]}", "", err["msg"]) from None
    if not ground.flat and model == "compliant":
        option = "--ground-step" if ground.step else "--ground-roughness"
        raise ConfigError(option, "", "uneven ground is a rigid or MuJoCo condition")
    return ground


def make_simulator(st: Study, orbit, xi, model: str = "rigid", contact=None, steps: int = 0,
                   torque_limit: float | None = None, robot=None, uneven_ground: bool = False):
    """A simulator of the study's closed loop; ``contact`` a spec object; ``robot`` (a model)
    replaces the study's robot in the simulated plant (model mismatch: the law and orbit
    stay the design's); ``uneven_ground``: MuJoCo with a plane per foot, for a ``ground``
    profile in its run (the rigid simulator takes one as it is)."""
    plant = robot or st.model
    if model == "compliant":
        return CompliantSimulator(plant, orbit, st.layout, xi, contact, torque_limit=torque_limit, law_model=st.model)
    if model == "mujoco":
        if torque_limit is not None:
            contact = (contact or MujocoContactSpec()).model_copy(update={"torque_limit": torque_limit})
        return MujocoSimulator(plant, orbit, st.layout, xi, contact, law_model=st.model, uneven_ground=uneven_ground)
    friction = load_gait(st.paths["gait"]).friction
    return RigidSimulator(plant, orbit, st.layout, xi, friction=friction, torque_limit=torque_limit,
                          compile=steps >= 40 and robot is None,  # compiling pays off from ~40 steps
                          law_model=st.model)


def _setup(study: Path | None, controller: Path | None, model: str = "rigid", contact: Path | None = None,
           steps: int = 0, uneven_ground: bool = False):
    st = Study.open(study, controller)
    orbit = st.orbit_or_exit()
    return st, orbit, make_simulator(st, orbit, st.layout.xi0, model, contact_spec(model, contact), steps,
                                     uneven_ground=uneven_ground)


def _initial_state(st, orbit, perturb: float, rng) -> np.ndarray:
    x0 = orbit.x_star.copy()
    x0[st.model.n:] += perturb * rng.normal(size=st.model.n)  # stays on S: positions unchanged
    return x0


def _draws(st, orbit, perturb: float, disturbance: float, ground: Ground, steps: int, rng):
    """A walk's random inputs, in the seed's order: the start, d[k], the touchdown heights
    (as keyword arguments of the simulator's run: none on flat ground)."""
    x0 = _initial_state(st, orbit, perturb, rng)
    d = disturbance * rng.normal(size=(steps, st.model.n))
    heights = ground.heights(steps, rng)
    return x0, d, {} if heights is None else {"ground": heights}


def _trial(args) -> dict:
    study, controller, model, contact, steps, perturb, disturbance, ground, seed = args
    st, orbit, sim = _setup(study, controller, model, contact, steps, uneven_ground=not ground.flat)
    x0, d, uneven = _draws(st, orbit, perturb, disturbance, ground, steps, np.random.default_rng(seed))
    r = sim.run(x0, steps, d, **uneven)
    return {"seed": seed, "fell": r.fell, "reason": r.reason, "steps": r.steps,
            "max_com_velocity_deviation": float(r.com_velocity_deviation.max()),
            "mean_com_velocity_deviation": float(r.com_velocity_deviation.mean())}


@handles_bad_input
def simulate(study: StudyArg = None,
             controller: Annotated[Path | None, typer.Option(help="Controller YAML (a design's).")] = None,
             compare: Annotated[Path | None, typer.Option(help="Second controller, same disturbances.")] = None,
             model: Annotated[str, typer.Option(help="rigid (impacts), compliant (LuGre ground) or mujoco.")] = "rigid",
             contact: Annotated[Path | None, typer.Option(help="Contact YAML for --model compliant/mujoco.")] = None,
             steps: Annotated[int, typer.Option(min=2)] = 100,
             perturb: Annotated[float | None, typer.Option(
                 help="Std of the initial velocity perturbation [rad/s] (default: 0.01 for the shipped "
                      "human, in the robot's own √(g/L)).")] = None,
             disturbance: Annotated[float, typer.Option(help="Std of d[k] on post-impact velocities.")] = 0.0,
             ground_step: Annotated[float, typer.Option(
                 help="Stairs [m]: every touchdown this much above the stance foot (rigid, mujoco).")] = 0.0,
             ground_roughness: Annotated[float, typer.Option(
                 help="Footholds [m]: the std of each touchdown's random height (rigid, mujoco).")] = 0.0,
             seed: int = 0,
             trials: Annotated[int, typer.Option(min=1, help="Monte Carlo seeds (parallel).")] = 1,
             max_fall_rate: Annotated[float, typer.Option(
                 min=0, max=1, help="With --trials: exit 1 when a controller falls more often.")] = 0.0,
             out: Annotated[Path, typer.Option("--out")] = Path("out/simulate")) -> None:
    """Walk N steps from off the orbit; fall detection, per-stride distance and decay rate."""
    check_model(model, contact)
    spec = contact_spec(model, contact)  # validated before any work
    ground = ground_of(model, ground_step, ground_roughness)
    uneven = not ground.flat  # MuJoCo then builds a plane per foot
    st, orbit, sim = _setup(study, controller, model, contact, steps, uneven_ground=uneven)
    if perturb is None:
        perturb = 0.01 / RobotScale.of(st.model.spec).exact_ratio("t")  # 0.01 for the human
    x0, d, heights = _draws(st, orbit, perturb, disturbance, ground, steps, np.random.default_rng(seed))
    runs = {"controller": (controller, sim)}
    if compare:
        runs["compare"] = (compare, _setup(study, compare, model, contact, steps, uneven_ground=uneven)[2])
    used = in_robot_units(spec, st.model.spec).model_dump() if spec else None  # the values simulated
    report: dict = {"model": model, "contact": used, "steps": steps,
                    "perturb": perturb, "disturbance": disturbance, "seed": seed,
                    "ground": ground.model_dump()}
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    with Progress(console=console) as bar:  # one bar per controller, advanced per step
        for label, (path, s) in runs.items():
            task = bar.add_task(f"{label} ({model})", total=steps)
            r = s.run(x0, steps, d, keep_trajectories=True,
                      progress=lambda k, task=task: bar.update(task, completed=k), **heights)
            results[label] = r
            report[label] = {"file": str(path) if path else "study default"} | walk_summary(st.model, r)
    for label, r in results.items():
        console.print(f"{label}: {r.reason} after {r.steps} steps; decay rate {r.decay_rate():.4f}; "
                      f"COM-velocity deviation mean {r.com_velocity_deviation.mean():.3e}")
    if trials > 1:  # every controller under the same K seeds (initial state and disturbances)
        report["monte_carlo"] = {}
        for label, (path, _) in runs.items():
            args = [((study, path, model, contact, steps, perturb, disturbance, ground, seed + k),)
                    for k in range(trials)]
            mc = parallel_map(_trial, args, workers=2)
            mcs = report["monte_carlo"][label] = {"trials": mc} | monte_carlo_summary(mc)
            console.print(f"Monte Carlo ({label}): fall rate {mcs['fall_rate']:.2f}, {mcs['mean_steps']:.1f} "
                          f"steps on average over {trials} trials; COM-velocity deviation mean "
                          f"{mcs['mean_com_velocity_deviation']:.3e}, max {mcs['max_com_velocity_deviation']:.3e}")
    r = results["controller"]
    report["fall_rate"] = report["monte_carlo"]["controller"]["fall_rate"] if trials > 1 else float(r.fell)
    np.savez(out / "trajectories.npz", samples=r.samples,
             **{f"t_{k}": t for k, t in enumerate(r.times)}, **{f"x_{k}": x for k, x in enumerate(r.states)})
    simulation_plot(out / "simulation.png", st.model, results,
                    {label: design_name(path, st) for label, (path, _) in runs.items()})
    write_atomic(out / "README.txt", "simulation.png: phase portraits per step (Figs. 4, 6, 7) and the "
                 "COM-velocity deviation per stride (Fig. 5).\nwalk.gif: stick figure of the first "
                 "8 s of the first controller's walk.\n")
    stick_figure_gif(out / "walk.gif", st.model, r)
    report["provenance"] = provenance(st.hashes())
    write_json(out / "summary.json", report)
    write_page(out)
    if trials > 1:  # the fall rate decides (the first walk is trial 0 of the K)
        if any(m["fall_rate"] > max_fall_rate for m in report["monte_carlo"].values()):
            raise typer.Exit(1)
    elif r.fell:
        raise typer.Exit(1)


def design_name(path: Path | None, st: Study) -> str:
    """How a figure names a controller: its design folder, else the study's name."""
    if path is None:
        return f"{st.spec.name} (initial ξ)"
    return Path(path).resolve().parent.name if Path(path).name == "controller.yaml" else Path(path).stem
