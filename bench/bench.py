"""Benchmarks (not timed tests): prints its figures and writes results/bench.json.

    python bench/bench.py            # 3D gait cold start, whole 3D exp design, BMI steps on
                                     # random families, 3D sensitivities, Theorem 2
                                     # certificate, simulators (rigid, compliant)

The simulator figures use the shipped 3D design results/biped3d-exp/controller.yaml and a
planar design made here (exp to ρ < 0.4).
"""

from __future__ import annotations  # noqa: I001

import bipedctl  # noqa: F401  (first: it sets the BLAS thread count before numpy loads)
import json
import time
from pathlib import Path

import numpy as np

from bipedctl.bmi import ExpStepSolver, H2StepSolver, design_exp, h2_norm, spectral_radius
from bipedctl.bmi.certify import certify_exp
from bipedctl.bmi.plants import MatrixPlant
from bipedctl.cli.study import Study
from bipedctl.config.loader import config_path
from bipedctl.poincare import PoincarePlant
from bipedctl.sim import CompliantSimulator, RigidSimulator


def bmi_steps(n=17, p=78, instances=10) -> dict:
    out = {}
    for rho in (1.7, 1.15):
        t = time.perf_counter()
        solver = ExpStepSolver(n, p, w=0.1)
        build = time.perf_counter() - t
        rows = []
        for seed in range(instances):
            lin = MatrixPlant.random(n, p, rho=rho, seed=seed)(np.zeros(p))
            s = solver.solve(lin)
            rows.append({"success": s.solver_success, "iterations": s.iterations, "seconds": s.seconds,
                         "rho_hat": s.rho_hat, "lemma1_gap": float(np.sqrt(1 - s.mu) - s.rho_hat)})
        out[f"exp_rho{rho}"] = {"build_seconds": build,
                                "success_rate": float(np.mean([r["success"] for r in rows])),
                                "mean_iterations": float(np.mean([r["iterations"] for r in rows])),
                                "mean_seconds": float(np.mean([r["seconds"] for r in rows])),
                                "max_lemma1_gap": float(max(r["lemma1_gap"] for r in rows))}
    t = time.perf_counter()
    h2 = H2StepSolver(n, p, n, 3, w=0.1)
    build = time.perf_counter() - t
    rows = []
    for seed in range(instances):
        lin = MatrixPlant.random(n, p, rho=0.8, seed=seed)(np.zeros(p))
        s = h2.solve(lin)
        Ah, Bh = lin.A_hat(s.dxi), lin.B_hat(s.dxi)
        rows.append((s.solver_success, s.seconds, abs(s.mu - h2_norm(Ah, Bh, lin.C) ** 2) / s.mu))
    out["h2"] = {"build_seconds": build, "success_rate": float(np.mean([r[0] for r in rows])),
                 "mean_seconds": float(np.mean([r[1] for r in rows])),
                 "max_rel_gap_mu_vs_lyapunov": float(max(r[2] for r in rows))}
    return out


def sensitivities_3d() -> dict:
    st = Study.open(config_path("studies", "biped3d-exp"))
    orbit = st.orbit()
    t = time.perf_counter()
    plant = PoincarePlant(st.model, orbit, st.layout)
    build = time.perf_counter() - t
    t = time.perf_counter()
    reps = 5
    for _ in range(reps):
        lin = plant(st.layout.xi0)
    per = (time.perf_counter() - t) / reps
    out = {"stage_data_seconds": build, "A_B_and_78_sensitivities_seconds": per,
           "steps_per_phase": orbit.phase("R").steps, "rho_xi0": spectral_radius(lin.A)}
    sf = Study.open(config_path("studies", "biped3d-state-feedback"))
    plant_sf = PoincarePlant(sf.model, orbit, sf.layout)
    t = time.perf_counter()
    plant_sf(sf.layout.xi0)
    out["state_feedback_A_B_and_156_sensitivities_seconds"] = time.perf_counter() - t
    # Theorem 2's condition (42) at ξ⁰ for the first exponential step (the study's w)
    step = ExpStepSolver(lin.n, lin.p, w=st.spec.exp.w).solve(lin)
    t = time.perf_counter()
    cert = certify_exp(plant, st.layout.xi0, step.dxi, step.mu)
    out["certify_theorem2"] = {"seconds": time.perf_counter() - t, "holds": cert.holds,
                               "max_eigenvalue": max(cert.max_eigenvalues), "gamma": cert.gamma}
    return out


def gait_3d() -> dict:
    """Cold start of the default 3D gait (no cache), as `bipedctl gait` runs it."""
    from bipedctl.gait import load_gait
    from bipedctl.gait.optimize import solve_gait, to_orbit
    from bipedctl.model import build_model, load_robot

    t = time.perf_counter()
    model = build_model(load_robot(config_path("robots", "biped3d")))
    sol = solve_gait(model, load_gait(config_path("gaits", "biped3d-0.6")))
    seconds = time.perf_counter() - t
    m = to_orbit(model, sol).metrics
    return {"seconds": seconds, "cmt": m["cmt"], "speed": m["speed"], "step_length": m["step_length"],
            "ipopt_iterations": sol.solver_iterations, "fixed_point_residual": sol.constraint_violation,
            "stages": sol.stages}


def design_3d() -> dict:
    """The whole default `design exp` once the orbit exists (solver build included)."""
    st = Study.open(config_path("studies", "biped3d-exp"))
    orbit = st.orbit()
    t = time.perf_counter()
    plant = PoincarePlant(st.model, orbit, st.layout)
    cfg = st.spec.exp
    res = design_exp(plant, st.layout.xi0, w=cfg.w, max_iter=cfg.max_iter, target_rho=cfg.target_rho,
                     scale=st.layout.parameter_scale[plant.free])
    return {"seconds": time.perf_counter() - t, "status": res.status, "iterations": len(res.iterations),
            "rho_initial": res.initial.spectral_radius, "rho_final": res.final.spectral_radius,
            "h2_final": res.final.h2_norm,
            "bmi_seconds": sum(r.bmi_seconds for r in res.iterations),
            "ipopt_iterations": [r.solver_iterations for r in res.iterations]}


def simulators() -> dict:
    out = {}
    st = Study.open(config_path("studies", "biped3d-exp"), Path("results/biped3d-exp/controller.yaml"))
    orbit = st.orbit()
    t = time.perf_counter()
    sim = RigidSimulator(st.model, orbit, st.layout, st.layout.xi0, compile=True)
    compile_s = time.perf_counter() - t
    t = time.perf_counter()
    r = sim.run(steps=100)
    out["rigid_3d_100_steps"] = {"compile_seconds": compile_s, "seconds": time.perf_counter() - t,
                                 "completed": r.steps, "reason": r.reason}
    sim = RigidSimulator(st.model, orbit, st.layout, st.layout.xi0)
    t = time.perf_counter()
    sim.run(steps=10)
    out["rigid_3d_interpreted_seconds_per_step"] = (time.perf_counter() - t) / 10
    comp = CompliantSimulator(st.model, orbit, st.layout, st.layout.xi0)
    t = time.perf_counter()
    r = comp.run(steps=100)
    out["compliant_3d"] = {"seconds": time.perf_counter() - t, "completed": r.steps, "reason": r.reason,
                           "max_penetration_mm": 1e3 * r.extras["max_penetration"]}
    p2 = Study.open(config_path("studies", "biped2d-exp"))
    orbit2 = p2.orbit()
    res = design_exp(PoincarePlant(p2.model, orbit2, p2.layout), p2.layout.xi0, w=0.1, max_iter=15,
                     target_rho=0.4)
    comp = CompliantSimulator(p2.model, orbit2, p2.layout, res.xi)
    t = time.perf_counter()
    r = comp.run(steps=100)
    out["compliant_planar"] = {"design_rho": res.final.spectral_radius, "seconds": time.perf_counter() - t,
                               "completed": r.steps, "reason": r.reason,
                               "max_penetration_mm": 1e3 * r.extras["max_penetration"]}
    return out


if __name__ == "__main__":
    res = {"gait_3d": gait_3d(), "design_3d": design_3d(), "bmi": bmi_steps(),
           "poincare_3d": sensitivities_3d(), "simulators": simulators()}
    print(json.dumps(res, indent=2))
    Path("results").mkdir(exist_ok=True)
    Path("results/bench.json").write_text(json.dumps(res, indent=2) + "\n")
