"""``bipedctl analyze``: eigenvalues, spectral radius and H2 norm of the return map."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from bipedctl.bmi.fragility import fragility
from bipedctl.bmi.iterate import Evaluation
from bipedctl.bmi.linear import peak_gain, spectral_radius
from bipedctl.cli.common import console, handles_bad_input, write_json, write_page
from bipedctl.cli.study import Study
from bipedctl.gait import load_gait
from bipedctl.poincare.margins import disturbance_tolerance, start_phase_sensitivity, within_step_margins
from bipedctl.report.meta import provenance
from bipedctl.report.plots import eigenvalue_plot

StudyArg = Annotated[Path | None, typer.Argument(help="Study YAML (default: the paper's 3D example).")]
OutOpt = Annotated[Path, typer.Option("--out", help="Output folder.")]


def eigen_table(title: str, ev: Evaluation) -> Table:
    t = Table(title=title)
    t.add_column("|λ|")
    t.add_column("λ")
    for re, im in ev.eigenvalues:
        t.add_row(f"{abs(complex(re, im)):.5f}", f"{re:+.5f} {im:+.5f}i")
    return t


def map_simulator_gap(st: Study, orbit, plant, lin, rtol: float = 1e-10) -> dict:
    """The production map P is RK4 on a fixed grid; the rigid simulator integrates the same
    closed loop adaptively. One stride from x* gives their difference g = P_sim(x*) − x*
    (P(x*) = x*), the RK4 truncation error, O(h⁴); a stable walk in the simulator settles
    at its own fixed point, (I − A)⁻¹ g from x* to first order: the floor of the
    simulator's distance to x*."""
    from bipedctl.sim import RigidSimulator

    t0 = time.perf_counter()
    walk = RigidSimulator(st.model, orbit, st.layout, st.layout.xi0, rtol=rtol).run(steps=2)
    out = {"one_stride": None, "fixed_point_offset": None, "simulator_rtol": rtol,
           "steps_per_phase": orbit.phase("R").steps, "seconds": None}
    if walk.fell or len(walk.samples) < 2:
        return out | {"reason": walk.reason}
    g = walk.samples[1] - orbit.x_star
    out["one_stride"] = float(np.abs(g).max())
    if spectral_radius(lin.A) < 1:
        offset = np.linalg.solve(np.eye(lin.n) - lin.A, plant.chart_coordinates(g))
        out["fixed_point_offset"] = float(np.linalg.norm(offset))
    return out | {"seconds": time.perf_counter() - t0}


def contact_models(st: Study, orbit, plant) -> dict:
    """For every design model of the study: the cycle it walks against the rigid orbit
    (bipedctl.poincare.measured.cycle_shift), by its measured stride map."""
    if not st.spec.design_models:
        return {}
    from bipedctl.poincare.measured import cycle_shift

    plant.balanced_chart()
    pools, out = st.model_strides(orbit), {}
    try:
        for m, pool in zip(st.spec.design_models, pools, strict=True):
            out[m.name] = {"model": m.model} | cycle_shift(plant, pool, st.layout.xi0, m.fd_step,
                                                           st.fd_directions(m, plant), m.newton)
    finally:
        for pool in pools:
            pool.close()
    return out


# the disturbance tolerance's wording by the study's channels (PoincarePlant.disturbances)
TOLERANCE_UNITS = {"velocities": ("impact-velocity disturbances", " rad/s"),
                   "impact_states": ("post-impact state disturbances (every component, both impacts)", ""),
                   "ground_height": ("touchdown-height disturbances", " m")}


@handles_bad_input
def analyze(study: StudyArg = None,
            controller: Annotated[Path | None, typer.Option(help="Controller YAML (e.g. a design's).")] = None,
            out: OutOpt = Path("out/analyze")) -> None:
    """Dominant eigenvalues of A(ξ), ρ, ‖T_dc‖_H2 and the fixed-point residual."""
    st = Study.open(study, controller)
    t0 = time.perf_counter()
    orbit = st.orbit_or_exit()
    t1 = time.perf_counter()
    plant = st.plant(orbit)
    lin = plant(st.layout.xi0)
    t2 = time.perf_counter()
    residual = float(np.abs(plant.stride(orbit.x_star, st.layout.xi0) - orbit.x_star).max())
    ev = Evaluation.of(lin)
    gain, k_gain = peak_gain(plant.in_section_chart(lin.A))
    gap = map_simulator_gap(st, orbit, plant, lin)
    friction = load_gait(st.paths["gait"]).friction
    margins = within_step_margins(plant, st.layout.xi0, friction)
    phase_rows = start_phase_sensitivity(plant, st.layout.xi0)
    tolerance = disturbance_tolerance(plant, st.layout.xi0, friction, lin=lin)
    contact = contact_models(st, orbit, plant)
    fragile = fragility(plant, st.layout.xi0, scale=st.layout.parameter_scale[plant.free])
    console.print(eigen_table(f"{st.spec.name}: dominant eigenvalues of A(ξ)", ev))
    console.print(f"ρ(A) = {ev.spectral_radius:.5f}, ‖T_dc‖_H2 = {ev.h2_norm:.5g}, "
                  f"fixed-point residual ‖P(x*) − x*‖∞ = {residual:.2e}, "
                  f"peak gain max_k ‖A^k‖ = {gain:.4g} (k = {k_gain}, state units), "
                  f"A: {lin.A.shape}, {lin.p} free parameters; "
                  f"sensitivities in {t2 - t1:.2f} s")
    if gap["one_stride"] is None:
        console.print(f"map against the adaptive rigid simulator: not measured ({gap['reason']})")
    else:
        console.print(f"map against the adaptive rigid simulator: one stride from x* differs by "
                      f"{gap['one_stride']:.2e} (∞-norm), the continuous loop's fixed point is "
                      + (f"{gap['fixed_point_offset']:.2e} from x* (balanced chart)"
                         if gap["fixed_point_offset"] is not None else "not attracting (ρ ≥ 1)")
                      + f": the RK4 error of the {gap['steps_per_phase']}-step grid")
    for m in margins:
        console.print(f"{m.stance} stance, to first order: the friction cone closes at a post-impact velocity "
                      f"error of {m.friction_closing:.3g} rad/s ({m.friction_closing_time:.3f} s into the step) "
                      f"or a post-impact state error of {m.friction_closing_state:.3g} "
                      f"({m.friction_closing_state_time:.3f} s); the foot unloads at {m.normal_closing:.3g} rad/s "
                      f"or {m.normal_closing_state:.3g}")
    for ph in phase_rows:
        console.print(f"{ph.stance} stance, at its start: ∂F_n/∂q {ph.position_gradient:,.0f} N/rad, ∂F_n/∂q̇ "
                      f"{ph.rate_gradient:,.0f} N s/rad; along the phase θ, ∂F_n/∂θ = {ph.phase_gradient:,.0f} N/rad "
                      f"(cos {ph.phase_alignment:.3f} with it): a phase error of {ph.unloading_phase_error:.3g} rad "
                      f"unloads the foot ({ph.normal_force:.0f} N)", highlight=False)
    if tolerance is not None:
        what, unit = TOLERANCE_UNITS[tolerance.disturbances]
        console.print(f"{what} d\\[k] ~ N(0, σ²) per stride: to first order the worst margin's "
                      f"standard deviation equals the margin at σ = {tolerance.sigma:.3g}{unit} ({tolerance.stance} "
                      f"stance, {tolerance.margin}, {tolerance.time:.3f} s into the step); a 100-step walk reaches "
                      f"it at about σ/2.5 = {tolerance.sigma / 2.5:.2g}", highlight=False)
    if fragile.measured:
        console.print(f"fragility: ξ moved by {100 * fragile.relative_step:g}% (ε = {fragile.step:.3g}) along the "
                      f"first-order worst directions of {len(fragile.measured)} eigenvalues gives ρ "
                      + ", ".join(f"{r:.3g}" for r in fragile.measured)
                      + f" (‖∇ρ‖ = {fragile.radius_gradient_norm:.3g})", highlight=False)
    for name, c in contact.items():
        meas = c["measured"]
        console.print(f"{name}: one stride from x* lands {c['mismatch']:.3g} from the rigid map's (balanced chart); "
                      + (f"predicted cycle shift {c['predicted_shift']:.3g}, " if c["predicted_shift"] is not None
                         else "")
                      + f"measured {meas['distance']:.3g} (residual {meas['residual']:.2g}"
                      + (f", cosine {c['shift_cosine']:.2f}" if c["shift_cosine"] is not None else "")
                      + f"), ρ of its stride map there {meas['spectral_radius']:.4g}", highlight=False)
    out.mkdir(parents=True, exist_ok=True)
    eigenvalue_plot(out / "eigenvalues.png", {"A(ξ)": np.linalg.eigvals(lin.A)})
    write_json(out / "report.json", {
        "study": st.spec.name, "initial": ev.__dict__, "fixed_point_residual": residual,
        "peak_gain": {"value": gain, "stride": k_gain, "chart": "orthonormal basis of S, state units"},
        "dimension": lin.A.shape[0], "free_parameters": int(lin.p), "map_simulator_gap": gap,
        "within_step_margins": [m.as_dict() for m in margins],
        "start_phase_sensitivity": [r.as_dict() for r in phase_rows],
        "disturbance_tolerance": tolerance.as_dict() if tolerance is not None else None,
        "contact_models": contact or None,
        "fragility": fragile.as_dict(),
        "grid": plant.grid_check(st.layout.xi0) | {"refined": orbit.metrics.get("refined", 1),
                                                   "steps_per_phase": orbit.phase("R").steps},
        "all_eigenvalues": [[float(z.real), float(z.imag)]  # every eigenvalue of A, by decreasing |λ|
                            for z in sorted(np.linalg.eigvals(lin.A), key=abs, reverse=True)],
        "timings": {"orbit_seconds": t1 - t0, "jacobians_seconds": t2 - t1},
        "provenance": provenance(st.hashes())})
    write_page(out)
