"""``bipedctl design exp|h2|stride``: the iterative BMI algorithms on a study, and the
stride-feedback stage after them."""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Annotated, get_args

import numpy as np
import typer

from bipedctl.bmi.certify import certify_exp, certify_h2
from bipedctl.bmi.direct import design_direct
from bipedctl.bmi.iterate import (
    Evaluation,
    IterationRecord,
    design_exp,
    design_h2,
    design_h2_rounds,
)
from bipedctl.bmi.linear import eigenvalues, h2_norm, spectral_radius
from bipedctl.bmi.nonsmooth import NonsmoothExpStep, ReducedExpStep, ReducedH2Step
from bipedctl.bmi.stride import StrideNoise, StrideProblem, design_stride
from bipedctl.cli.analyze import OutOpt, StudyArg, eigen_table
from bipedctl.cli.common import console, handles_bad_input, write_atomic, write_json, write_page
from bipedctl.cli.study import Study
from bipedctl.config.errors import ConfigError
from bipedctl.config.loader import config_path
from bipedctl.config.study import ExpDesign, H2Design, load_study
from bipedctl.control.layout import controller_yaml
from bipedctl.model.legs import RobotScale
from bipedctl.poincare.measured import MatchedChannels, touchdown_mismatch
from bipedctl.poincare.stride import PoincarePlant
from bipedctl.report.meta import provenance
from bipedctl.report.plots import design_progress_plot, eigenvalue_plot, gains_plot

app = typer.Typer(help="Iterative BMI design (exponential or H2).", no_args_is_help=True)


def _certifier(kind: str, plant):
    """Theorem 2 (exp) or 3 (H2) at each iterate, printed as it is evaluated."""
    check = certify_exp if kind == "exp" else certify_h2

    def run(xi: np.ndarray, dxi: np.ndarray, mu: float) -> dict:
        t0 = time.perf_counter()
        c = check(plant, xi, dxi, mu)
        console.print(f"     Theorem {c.theorem}: condition ({'42' if kind == 'exp' else '44'}) "
                      f"{'holds' if c.holds else 'fails'} (max λ_max {max(c.max_eigenvalues):.3g}); "
                      f"next iterate {'reaches' if c.observed else 'misses'} its conclusion; "
                      f"{time.perf_counter() - t0:.1f} s", highlight=False)
        return c.to_dict()
    return run


def _row_printer(table_title: str):
    console.print(f"[bold]{table_title}[/]")
    console.print(f"{'iter':>4} {'ρ(A)':>9} {'H2':>10} {'‖Δξ‖':>8} {'scale':>6} {'w':>7} {'µ':>10} "
                  f"{'η':>9} {'status':<28} {'s':>6}")

    def show(r: IterationRecord, _xi) -> None:
        console.print(f"{r.iteration:>4} {r.spectral_radius:9.5f} {r.h2_norm:10.4g} "
                      f"{r.step_norm:8.4f} {r.step_scale:6.3f} {r.w:7.3g} {r.mu:10.4g} {r.eta:9.3g} "
                      f"{r.solver_status:<28} {r.seconds:6.2f}", highlight=False)
    return show


def run_design(kind: str, study: Path | None, out: Path, start: Path | None, overrides: dict,
               resume: bool, certify: bool = False, report_extra: dict | None = None) -> None:
    """One exp or H2 design of a study into ``out`` (report, controller, plot, checkpoint);
    raises typer.Exit(1) when it does not converge. ``report_extra`` joins the report."""
    st = Study.open(study, start)
    schedule = st.spec.h2.rate_gain_schedule
    if kind == "h2" and schedule is not None:  # the stage's own law option, before any plant
        st = st.with_law(rate_gain_schedule=schedule.model_dump())
    t0 = time.perf_counter()
    orbit = st.orbit_or_exit()
    plant, pools = st.design_plant(orbit, kind)
    try:
        _design(kind, st, orbit, plant, pools, out, overrides, resume, certify, t0, report_extra or {})
    finally:
        for pool in pools:
            pool.close()


def _models_report(plant, xi: np.ndarray) -> dict | None:
    """ρ of every model of a stacked plant at ξ (None for the rigid map alone)."""
    if not hasattr(plant, "models"):
        return None
    out = {}
    for name, p, lin in zip(plant.names, plant.plants, plant.models(xi), strict=True):
        out[name] = {"spectral_radius": spectral_radius(lin.A), "h2_norm": lin.h2_norm()}
        if hasattr(p, "report"):  # a measured model: its fixed point at this ξ
            out[name]["fixed_point"] = p.report(xi).__dict__
    return out


def _mismatch_updater(st: Study, plant, pools, weight: float):
    """ξ ↦ re-measure every design model's touchdown mismatch into the plant's channels."""

    def update(xi: np.ndarray) -> dict:
        cols = [touchdown_mismatch(plant.rigid, pool, xi) for pool in pools]
        plant.E = weight * np.column_stack(cols)
        norms = {m.name: float(np.linalg.norm(c)) for m, c in zip(st.spec.design_models, cols, strict=True)}
        lin = plant(xi)
        h2 = h2_norm(lin.A, lin.B[:, -len(cols):], lin.C)
        console.print("touchdown mismatch (balanced chart): " + ", ".join(f"{k} {v:.4f}" for k, v in norms.items())
                      + f"; H2 from the mismatch channels {h2:.4g}", highlight=False)
        return {"mismatch": norms, "mismatch_h2": h2}
    return update


def _robust_stage(st: Study, plant, stable, first: dict | None, cfg, scale: np.ndarray, on_iteration):
    """From the stable exp design (BMI steps, or BFGS on ρ with its certificate ``first``),
    BFGS on 1/r, r the stability radius of A in the state chart (velocities over the robot's
    time √(L/g))."""
    chart = plant.state_chart(RobotScale.of(st.model.spec).time) if hasattr(plant, "state_chart") else None
    console.log(f"ρ {stable.final.spectral_radius:.4f} reached; maximizing the stability radius")
    res, cert = design_direct(plant, stable.xi, "robust", max_iter=cfg.bfgs_iterations, scale=scale,
                              chart=chart, on_iteration=on_iteration)
    if first is not None:  # BFGS on ρ before: one count of the evaluations and the time
        cert["plant_evaluations"] += first["plant_evaluations"]
        cert["seconds"] += first["seconds"]
        cert["stable_stage"] = {k: first[k] for k in ("bfgs_status", "plant_evaluations")}
    return res, cert


def _direct_h2(st: Study, plant, pools: list, xi0: np.ndarray, cfg, scale: np.ndarray, on_iteration):
    """BFGS on the H2 norm (bmi/direct.py); with matched channels, in ``cfg.rounds`` rounds,
    re-measuring the touchdown mismatches before each. Returns (result, certificate, rounds)."""
    if not isinstance(plant, MatchedChannels):
        res, cert = design_direct(plant, xi0, "h2", max_iter=cfg.bfgs_iterations, max_rho=cfg.max_rho,
                                  scale=scale, barrier=cfg.barrier, target_h2=cfg.target_h2,
                                  on_iteration=on_iteration)
        return res, cert, None
    update, rounds, xi = _mismatch_updater(st, plant, pools, cfg.mismatch_weight), [], xi0
    for _ in range(cfg.rounds):  # the records reach the report through on_iteration
        rounds.append(update(xi))
        res, cert = design_direct(plant, xi, "h2", max_iter=cfg.bfgs_iterations, max_rho=cfg.max_rho,
                                  scale=scale, barrier=cfg.barrier, target_h2=cfg.target_h2,
                                  on_iteration=on_iteration)
        xi = res.xi
    rounds.append(update(xi))
    return res, cert, rounds


def _design(kind: str, st: Study, orbit, plant, pools: list, out: Path, overrides: dict, resume: bool, certify: bool,
            t0: float, report_extra: dict) -> None:
    xi0, history = st.layout.xi0.copy(), []
    ckpt = out / "checkpoint.json"
    if resume and ckpt.is_file():
        data = json.loads(ckpt.read_text())
        if data.get("kind") == kind:
            xi0 = np.array(data["xi"])
            # strict JSON wrote a non-finite number (an unstable iterate's H2 norm) as null
            history = [IterationRecord(**{k: math.inf if v is None and k != "certificate" else v
                                          for k, v in r.items()}) for r in data["iterations"]]
            console.log(f"resuming after iteration {len(history)}")
    show = _row_printer(f"{kind} design: {st.spec.name}, {len(plant.free)} free parameters")

    def on_iteration(rec: IterationRecord, xi: np.ndarray) -> None:
        show(rec, xi)
        history.append(rec)
        write_json(ckpt, {"kind": kind, "xi": xi, "iterations": [r.__dict__ for r in history]})

    initial = plant(st.layout.xi0)
    scale = st.layout.parameter_scale[plant.free]
    matched = direct = None
    certifier = _certifier(kind, plant) if certify else None
    if kind == "exp":
        cfg = st.spec.exp.model_copy(update={k: v for k, v in overrides.items() if v is not None})
        if cfg.method == "bfgs":
            res, direct = design_direct(plant, xi0, "exp", max_iter=cfg.bfgs_iterations, target_rho=cfg.target_rho,
                                        scale=scale, on_iteration=on_iteration)
        else:
            step_solver = {"nonsmooth": NonsmoothExpStep, "reduced": ReducedExpStep}.get(cfg.step)
            solver = step_solver(w=cfg.w) if step_solver else None
            res = design_exp(plant, xi0, w=cfg.w, mode="relaxed" if solver else cfg.step,
                             max_iter=cfg.max_iter, target_rho=cfg.target_rho, on_iteration=on_iteration,
                             history=list(history), scale=scale, certify=certifier, solver=solver,
                             step_iterations=cfg.step_iterations, w_growth=cfg.w_growth)
        if cfg.objective == "stability_radius" and res.final.spectral_radius < 1:
            res, direct = _robust_stage(st, plant, res, direct, cfg, scale, on_iteration)
    else:
        cfg = st.spec.h2.model_copy(update={k: v for k, v in overrides.items() if v is not None})
        if cfg.target_reduction is not None:  # as an absolute target, the lower of the two
            reduced = (1 - cfg.target_reduction) * Evaluation.of(initial).h2_norm
            cfg = cfg.model_copy(update={"target_h2": min(reduced, cfg.target_h2 or reduced)})
        opts = dict(w=cfg.w, target_h2=cfg.target_h2, max_rho=cfg.max_rho, on_iteration=on_iteration,
                    history=list(history), scale=scale, certify=certifier, step_iterations=cfg.step_iterations,
                    w_growth=cfg.w_growth,
                    solver=ReducedH2Step(w=cfg.w, max_rho=cfg.max_rho) if cfg.step == "reduced" else None)
        if cfg.method == "bfgs":
            res, direct, rounds = _direct_h2(st, plant, pools, xi0, cfg, scale, on_iteration)
            if rounds is not None:
                matched = {"weight": cfg.mismatch_weight, "models": [m.name for m in st.spec.design_models],
                           "rounds": rounds}
        elif isinstance(plant, MatchedChannels):
            res, rounds = design_h2_rounds(plant, xi0, rounds=cfg.rounds, max_iter=cfg.max_iter,
                                           update=_mismatch_updater(st, plant, pools, cfg.mismatch_weight), **opts)
            matched = {"weight": cfg.mismatch_weight, "models": [m.name for m in st.spec.design_models],
                       "rounds": rounds}
        else:
            res = design_h2(plant, xi0, max_iter=cfg.max_iter, **opts)
    if matched is not None:  # the standard figures are the rigid map's, with the velocity channels
        plant = plant.rigid
        initial = plant(st.layout.xi0)
        res.final = Evaluation.of(plant(res.xi))
    res.initial = Evaluation.of(initial)
    res.iterations = history
    final = plant(res.xi)
    spectra = {"initial": initial.A, "designed": final.A}
    if kind == "h2" and st.spec.h2_terms:  # every term is one stride map: the stack's first block, once
        spectra = {k: plant.model_block(A, 0) for k, A in spectra.items()}
        res.initial, res.final = (replace(e, eigenvalues=Evaluation.dominant(A))
                                  for e, A in ((res.initial, spectra["initial"]), (res.final, spectra["designed"])))
    console.print(eigen_table("final dominant eigenvalues", res.final))
    console.print(f"[bold]{res.status}[/]: {res.reason}; ρ {res.initial.spectral_radius:.4f} → "
                  f"{res.final.spectral_radius:.4f}, H2 {res.initial.h2_norm:.4g} → {res.final.h2_norm:.4g}")
    out.mkdir(parents=True, exist_ok=True)
    target = getattr(cfg, "target_rho", None)
    eigenvalue_plot(out / "eigenvalues.png", {k: eigenvalues(A) for k, A in spectra.items()}, target=target)
    design_progress_plot(out / "progress.png", [r.__dict__ for r in history], target=target,
                         initial={"spectral_radius": res.initial.spectral_radius, "h2_norm": res.initial.h2_norm})
    gains_plot(out / "gains.png", [(f"{b.phase} stance, {b.subsystem}: {b.kind}", m0, m1, rows, cols, b.free)
                                   for (b, m0, rows, cols), (_, m1, _, _) in zip(
                                       st.layout.block_matrices(st.layout.xi0), st.layout.block_matrices(res.xi),
                                       strict=True)])
    write_atomic(out / "controller.yaml", controller_yaml(st.layout, res.xi))
    models = {"initial": _models_report(plant, st.layout.xi0), "final": _models_report(plant, res.xi)}
    if models["final"]:
        console.print("models: " + ", ".join(f"{k} ρ {v['spectral_radius']:.4f} H2 {v['h2_norm']:.4g}"
                                             for k, v in models["final"].items()))
    report = res.to_dict() | {"study": st.spec.name, "settings": cfg.model_dump(),
                              ("h2_terms" if kind == "h2" and st.spec.h2_terms else "design_models"):
                                  models if models["final"] else None,
                              "matched_channels": matched, "direct": direct,
                              "xi": st.layout.named(res.xi), "free": [st.layout.names[k] for k in plant.free],
                              "seconds": time.perf_counter() - t0,
                              "provenance": provenance(st.hashes())} | report_extra
    write_json(out / "report.json", report)
    write_page(out)
    if not res.ok:
        raise typer.Exit(1)


MethodOpt = Annotated[str | None, typer.Option(
    help="'bmi' (the iteration of BMI steps) or 'bfgs' (BFGS on the real ρ or H2 norm).")]


def _check_step(step: str | None, design: type) -> None:
    """--step must be one of the study schema's step solvers (``design.step``)."""
    choices = get_args(design.model_fields["step"].annotation)
    if step is not None and step not in choices:
        quoted = [f"'{c}'" for c in choices]
        raise ConfigError("--step", "", f"expected {', '.join(quoted[:-1])} or {quoted[-1]}")


def _check_method(method: str | None) -> None:
    if method not in (None, "bmi", "bfgs"):
        raise ConfigError("--method", "", "expected 'bmi' or 'bfgs'")


@app.command("exp")
@handles_bad_input
def exp(study: StudyArg = None, out: OutOpt = Path("out/design-exp"),
        w: Annotated[float | None, typer.Option(help="Weight w of µ in (25).")] = None,
        max_iter: Annotated[int | None, typer.Option("--max-iter")] = None,
        target_rho: Annotated[float | None, typer.Option("--target-rho")] = None,
        step: Annotated[str | None, typer.Option(help="'relaxed' (µ free), 'paper' (µ > 0), 'nonsmooth' "
                                                     "(BFGS on the step objective) or 'reduced' (BFGS on "
                                                     "the smooth step with W a Lyapunov solution).")] = None,
        method: MethodOpt = None,
        controller: Annotated[Path | None, typer.Option(help="Start from this controller.")] = None,
        resume: Annotated[bool, typer.Option(help="Continue from DIR/checkpoint.json.")] = False,
        certify: Annotated[bool, typer.Option(help="Evaluate Theorem 2's condition (42) at each iterate.")] = False,
) -> None:
    """Exponential stabilization (Section IV): iterate until ρ(A(ξ)) < target."""
    _check_step(step, ExpDesign)
    _check_method(method)
    run_design("exp", study, out, controller, {"w": w, "max_iter": max_iter, "target_rho": target_rho,
                                         "step": step, "method": method}, resume, certify)


@app.command("h2")
@handles_bad_input
def h2(study: StudyArg = None, out: OutOpt = Path("out/design-h2"),
       from_: Annotated[Path, typer.Option("--from", help="An exp design's output folder (with the study's "
                                          "h2.first_stage, that stage's start).")] = Path("out/design-exp"),
       w: Annotated[float | None, typer.Option()] = None,
       max_iter: Annotated[int | None, typer.Option("--max-iter")] = None,
       method: MethodOpt = None,
       max_rho: Annotated[float | None, typer.Option("--max-rho", help="Stability margin kept: ρ(A) below.")] = None,
       step: Annotated[str | None, typer.Option(help="'reduced' (BFGS on the exact linearized H2²; the "
                                                    "study default) or 'cholesky' (the NLP of (32)-(36)).")] = None,
       resume: Annotated[bool, typer.Option()] = False,
       certify: Annotated[bool, typer.Option(help="Evaluate Theorem 3's condition (44) at each iterate.")] = False,
       ) -> None:
    """Robust H2 design (Section V) starting from an exponentially stable controller; a study
    with ``h2.first_stage`` runs that study's H2 stage first, into DIR/first-stage (the options
    here are this stage's)."""
    ctrl = from_ / "controller.yaml"
    if not ctrl.is_file():
        raise ConfigError(str(ctrl), "", "no designed controller here (run `bipedctl design exp` first)")
    _check_method(method)
    if max_rho is not None and not 0 < max_rho <= 1:
        raise ConfigError("--max-rho", "", "expected a number in (0, 1]")
    _check_step(step, H2Design)
    stages = first_stages(study)
    for path in [*stages[1:], study] if stages else []:  # every later stage's files, before any writes
        Study.open(path, ctrl)
    for k, first in enumerate(stages):  # the first-most into the deepest DIR/first-stage/…
        folder = out.joinpath(*[FIRST_STAGE] * (len(stages) - k))
        if resume and _finished(folder):
            console.log(f"first stage {first.name}: done in {folder}")
        else:
            run_design("h2", first, folder, ctrl, {}, resume, report_extra=_first_stage_entry(stages[:k]))
        ctrl = folder / "controller.yaml"
    run_design("h2", study, out, ctrl, {"w": w, "max_iter": max_iter, "method": method, "max_rho": max_rho,
                                        "step": step}, resume, certify, report_extra=_first_stage_entry(stages))


FIRST_STAGE = "first-stage"


def first_stages(study: Path | None) -> list[Path]:
    """The studies whose H2 stages run before this one's (``h2.first_stage``, followed back),
    the first to run first; a missing file or a cycle is a config error before anything runs."""
    path = (Path(study) if study else config_path("studies", "biped3d-exp")).resolve()
    chain, seen = [], {path}
    spec, root = load_study(path)
    while spec.h2.first_stage is not None:
        first = (root / spec.h2.first_stage).resolve()
        if not first.is_file():
            raise ConfigError(str(path), "h2.first_stage", f"no study file {first}")
        if first in seen:
            raise ConfigError(str(path), "h2.first_stage", f"{first.name} is already a stage of this chain (a cycle)")
        seen.add(first)
        chain.append(first)
        path, (spec, root) = first, load_study(first)
    return chain[::-1]


def _first_stage_entry(stages: list[Path]) -> dict:
    """The report's record of the stage this one started from (none: the `--from` design)."""
    if not stages:
        return {}
    return {"first_stage": {"study": stages[-1].name, "folder": FIRST_STAGE}}


def _finished(folder: Path) -> bool:
    """A stage's folder holds a converged design (``--resume`` does not redo it)."""
    report = folder / "report.json"
    return report.is_file() and json.loads(report.read_text()).get("status") == "converged"


def run_stride(study: Path | None, start: Path, out: Path, overrides: dict) -> None:
    """The stride-feedback stage (bipedctl.bmi.stride) of a designed controller into ``out``."""
    t0 = time.perf_counter()
    st = Study.open(study, start)
    orbit = st.orbit_or_exit()
    xi = st.layout.xi0
    cfg = st.spec.stride.model_copy(update={k: v for k, v in overrides.items() if v is not None})
    if cfg.impact_correction is not None:  # the correction changes the map the stage starts from
        st = st.with_law(impact_correction=cfg.impact_correction)
    layout, plant = st.layout, st.plant(orbit)
    scale = RobotScale.of(st.model.spec)
    rate, length = 1 / scale.ratio("t"), scale.ratio("L")
    noise = StrideNoise(impact=(cfg.impact_noise[0], cfg.impact_noise[1] * rate), ground=cfg.ground_noise * length,
                        signals=(cfg.signal_noise[0], cfg.signal_noise[1] * rate))
    problem = StrideProblem(plant, xi, noise, scale.time)
    console.print(f"[bold]stride design: {st.spec.name}, {problem.size} free entries of M[/]")
    console.print(f"{'iter':>4} {'H2':>10} {'ρ':>9} {'max |M|':>9}")

    def show(rec: dict) -> None:
        console.print(f"{rec['iteration']:>4} {rec['h2_norm']:10.4g} {rec['spectral_radius']:9.5f} "
                      f"{rec['max_entry']:9.4g}", highlight=False)

    try:
        res = design_stride(problem, max_rho=cfg.max_rho, iterations=cfg.iterations, on_iteration=show)
    except ValueError as err:  # a design M cannot stabilize: not bad input, a failed design
        console.print(f"[bold red]{err}[/]")
        raise typer.Exit(1) from None
    layout = layout.with_stride(res.stride)
    # the production map with M in the law (not the stage's affine model): the design's own check
    check = PoincarePlant(st.model, orbit, layout)
    before, after = plant(xi), check(xi)
    rho = spectral_radius(after.A)
    console.print(f"[bold]{res.status}[/] H2 {np.sqrt(res.cost[0]):.4g} → {np.sqrt(res.cost[1]):.4g}; ρ "
                  f"{res.spectral_radius[0]:.4f} → {res.spectral_radius[1]:.4f} (the return map with M: {rho:.4f})")
    out.mkdir(parents=True, exist_ok=True)
    eigenvalue_plot(out / "eigenvalues.png", {"without stride feedback": eigenvalues(before.A),
                                              "with stride feedback": eigenvalues(after.A)}, initial=None)
    write_atomic(out / "controller.yaml", controller_yaml(layout, xi))
    write_json(out / "report.json", {"study": st.spec.name, "kind": "stride", "settings": cfg.model_dump(),
                                     "noise": noise.__dict__, "time_scale": scale.time, **res.to_dict(),
                                     "return_map_spectral_radius": rho, "max_entry": max(
                                         float(np.abs(M).max()) for M in res.stride.values()),
                                     "seconds": time.perf_counter() - t0, "provenance": provenance(st.hashes())})
    write_page(out)
    if not rho < 1:
        raise typer.Exit(1)


@app.command("stride")
@handles_bad_input
def stride(study: StudyArg = None, out: OutOpt = Path("out/design-stride"),
           from_: Annotated[Path, typer.Option("--from", help="A design's output folder (exp or H2).")]
           = Path("out/design-h2"),
           iterations: Annotated[int | None, typer.Option(min=1, help="BFGS iterations.")] = None,
           max_rho: Annotated[float | None, typer.Option("--max-rho", help="Stability margin kept: ρ(A) below.")]
           = None,
           impact_correction: Annotated[float | None, typer.Option(
               "--impact-correction", help="Add the post-impact correction f to the law first.")] = None) -> None:
    """Stride feedback for a designed controller: M of each subsystem and phase, by an H2
    problem whose noise includes the start signals' error on soft ground (bipedctl.bmi.stride)."""
    ctrl = from_ / "controller.yaml"
    if not ctrl.is_file():
        raise ConfigError(str(ctrl), "", "no designed controller here (run `bipedctl design exp` or `h2` first)")
    if max_rho is not None and not 0 < max_rho <= 1:
        raise ConfigError("--max-rho", "", "expected a number in (0, 1]")
    if impact_correction is not None and not 0 < impact_correction <= 0.8:
        raise ConfigError("--impact-correction", "", "expected a number in (0, 0.8]")
    run_stride(study, ctrl, out, {"iterations": iterations, "max_rho": max_rho,
                                  "impact_correction": impact_correction})


@app.command("law")
@handles_bad_input
def law(study: StudyArg = None, out: OutOpt = Path("out/design-law"),
        from_: Annotated[Path, typer.Option("--from", help="A design's output folder.")] = Path("out/design-h2"),
        rate_gain_start: Annotated[float | None, typer.Option(
            help="Rate-gain schedule: the share g₀ of K_v at each impact.")] = None,
        rate_gain_fraction: Annotated[float | None, typer.Option(
            help="Rate-gain schedule: the share of the phase over which g rises to 1.")] = None,
        impact_correction: Annotated[float | None, typer.Option(
            "--impact-correction", help="The post-impact correction f.")] = None) -> None:
    """A designed ξ under other options of the law (beyond the paper): the rate-gain schedule
    (bipedctl.control.schedule) or the post-impact correction, ξ unchanged. Writes the
    controller and the return map's ρ and H2 with and without them; exit 1 if ρ ≥ 1."""
    ctrl = from_ / "controller.yaml"
    if not ctrl.is_file():
        raise ConfigError(str(ctrl), "", "no designed controller here (run a `bipedctl design` stage first)")
    options: dict = {}
    if (rate_gain_start is None) != (rate_gain_fraction is None):
        raise ConfigError("--rate-gain-start", "", "the schedule needs both --rate-gain-start and --rate-gain-fraction")
    if rate_gain_start is not None:
        options["rate_gain_schedule"] = {"start": rate_gain_start, "fraction": rate_gain_fraction}
    if impact_correction is not None:
        options["impact_correction"] = impact_correction
    if not options:
        raise ConfigError("--rate-gain-start", "", "no law option given (--rate-gain-start/--rate-gain-fraction "
                                                   "or --impact-correction)")
    t0 = time.perf_counter()
    st = Study.open(study, ctrl)
    layout = st.layout.with_options(**options)
    orbit = st.orbit_or_exit()
    xi = st.layout.xi0
    figures, eig = {}, {}
    for label, lay in (("given", st.layout), ("new", layout)):
        lin = st.plant(orbit, None if lay is st.layout else lay)(xi)
        rho = spectral_radius(lin.A)
        figures[label] = {"spectral_radius": rho, "h2_norm": lin.h2_norm() if rho < 1 else None}
        eig[label] = eigenvalues(lin.A)
    h2 = [figures[k]["h2_norm"] for k in ("given", "new")]
    console.print(f"[bold]{st.spec.name}[/]: ρ {figures['given']['spectral_radius']:.4f} → "
                  f"{figures['new']['spectral_radius']:.4f}, H2 "
                  + " → ".join("∞" if v is None else f"{v:.4g}" for v in h2), highlight=False)
    out.mkdir(parents=True, exist_ok=True)
    eigenvalue_plot(out / "eigenvalues.png", {"the given law": eig["given"], "with the new options": eig["new"]},
                    initial=None)
    write_atomic(out / "controller.yaml", controller_yaml(layout, xi))
    write_json(out / "report.json", {"study": st.spec.name, "kind": "law", "options": options, **figures,
                                     "seconds": time.perf_counter() - t0, "provenance": provenance(st.hashes())})
    write_page(out)
    if not figures["new"]["spectral_radius"] < 1:
        raise typer.Exit(1)
