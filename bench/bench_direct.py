"""The BMI iteration (29) and the direct BFGS design (bmi/direct.py) side by side; prints its
figures and writes results/bench_direct.json.

    python bench/bench_direct.py            # matrix families and the 3D default plant (≈ 10 min)
    python bench/bench_direct.py --quick    # matrix families only
    python bench/bench_direct.py --reduced  # the BMI with reduced steps alone → bench_direct_reduced.json

Matrix families are built here (not with MatrixPlant.random): ρ(A0) = 1.7, A_k ~ N(0, 0.1²)
dense, a quadratic term 0.02 ξ_k² Q_k, start ξ⁰ = 0. For each method: seconds and plant
evaluations until ρ < 0.9 and < 0.65 (the BMI iteration with the Cholesky NLP steps and with
the reduced steps of bmi/nonsmooth.py: also its slowest step and the steps not solved), the
minimum ρ found, and the H2 reduction from the
same stable start under ρ ≤ 0.9. The 3D rows use the default study's plant (0.053 s per
evaluation) and, for H2, its shipped exp design as the start.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from bipedctl.bmi import design_exp, design_h2
from bipedctl.bmi.direct import design_direct
from bipedctl.bmi.linear import h2_norm, spectral_radius
from bipedctl.bmi.nonsmooth import ReducedExpStep, ReducedH2Step
from bipedctl.bmi.plants import MatrixPlant


class Counted:
    """A plant that records (seconds since start, evaluations, ρ) at every evaluation."""

    def __init__(self, plant) -> None:
        self.plant, self.free, self.trace, self.t0 = plant, plant.free, [], time.perf_counter()

    def __call__(self, xi):
        lin = self.plant(xi)
        self.trace.append((time.perf_counter() - self.t0, spectral_radius(lin.A)))
        return lin

    def first_below(self, target: float) -> dict:
        best = np.minimum.accumulate([r for _, r in self.trace])
        hit = np.flatnonzero(best < target)
        if not hit.size:
            return {"seconds": None, "evaluations": None}
        k = int(hit[0])
        return {"seconds": round(self.trace[k][0], 3), "evaluations": k + 1}


def _solved(status: str) -> bool:
    return status.startswith("Solve_Succeeded") or (status.startswith("BFGS") and "not at a minimum" not in status)


def family(n: int, p: int, seed: int) -> MatrixPlant:
    rng = np.random.default_rng(1000 + seed)
    A0 = rng.normal(size=(n, n))
    A0 *= 1.7 / np.max(np.abs(np.linalg.eigvals(A0)))
    return MatrixPlant(A0, 0.1 * rng.normal(size=(p, n, n)), 0.3 * rng.normal(size=(n, n)),
                       0.03 * rng.normal(size=(p, n, n)), rng.normal(size=(3, n)), np.arange(p),
                       qA=0.02 * rng.normal(size=(p, n, n)))


EXP_METHODS, H2_METHODS = ("bmi", "bmi_reduced", "bfgs"), ("bmi", "bmi_reduced", "bfgs", "bfgs_barrier")


def exp_runs(plant, xi0, scale=None, bmi_w: float = 5.0, min_iter: int = 1000, bfgs_iter: int = 2000,
             methods=EXP_METHODS) -> dict:
    out = {}
    for name in methods:
        c = Counted(plant)
        t0 = time.perf_counter()
        if name.startswith("bmi"):
            res = design_exp(c, xi0, w=bmi_w, max_iter=30, target_rho=0.65, scale=scale,
                             solver=ReducedExpStep(w=bmi_w) if name == "bmi_reduced" else None)
            steps = [r.bmi_seconds for r in res.iterations]
        else:
            res, _ = design_direct(c, xi0, "exp", target_rho=0.65, max_iter=bfgs_iter, scale=scale)
        out[name] = {"to_0.9": c.first_below(0.9), "to_0.65": c.first_below(0.65),
                     "final_rho": res.final.spectral_radius, "seconds": round(time.perf_counter() - t0, 3),
                     "evaluations": len(c.trace), "status": res.status}
        if name.startswith("bmi"):  # the slowest step, and the steps not solved (Ipopt's cap, or a gradient)
            out[name] |= {"slowest_step": round(max(steps, default=0.0), 3),
                          "unsolved_steps": sum(not _solved(r.solver_status) for r in res.iterations)}
    if "bfgs" not in methods:
        return out
    c = Counted(plant)
    t0 = time.perf_counter()
    res, cert = design_direct(c, xi0, "exp", max_iter=min_iter, scale=scale)
    out["bfgs_minimum"] = {"rho": res.final.spectral_radius, "evaluations": len(c.trace),
                           "seconds": round(time.perf_counter() - t0, 3), "status": cert["bfgs_status"]}
    return out


def h2_runs(plant, xi_stable, scale=None, bmi_iter: int = 8, bfgs_iter: int = 300, methods=H2_METHODS) -> dict:
    lin = plant(xi_stable)
    h0 = h2_norm(lin.A, lin.B, lin.C)
    out = {"start_h2": h0, "start_rho": spectral_radius(lin.A)}
    for name in methods:  # barrier: h2.barrier = 1e-3 (on ρ < 0.9)
        c = Counted(plant)
        t0 = time.perf_counter()
        if name.startswith("bmi"):
            res = design_h2(c, xi_stable, w=0.1, max_iter=bmi_iter, max_rho=0.9, scale=scale,
                            solver=ReducedH2Step(w=0.1, max_rho=0.9) if name == "bmi_reduced" else None)
        else:
            res, _ = design_direct(c, xi_stable, "h2", max_rho=0.9, max_iter=bfgs_iter, scale=scale,
                                   barrier=1e-3 if name == "bfgs_barrier" else 0.0)
        out[name] = {"h2": res.final.h2_norm, "reduction": 1 - res.final.h2_norm / h0,
                     "rho": res.final.spectral_radius, "seconds": round(time.perf_counter() - t0, 2),
                     "evaluations": len(c.trace)}
        if name.startswith("bmi"):  # accepted steps, and those not solved (Ipopt's cap, or a gradient)
            out[name] |= {"steps": len(res.iterations),
                          "unsolved_steps": sum(not _solved(r.solver_status) for r in res.iterations)}
    return out


# (n, p, families, BMI H2 iterations): at n = 27, p = 275 one Cholesky H2 step takes minutes
FAMILIES = ((8, 20, 5, 8), (17, 78, 3, 8), (27, 275, 1, 1))


def stable_start(plant, p: int) -> np.ndarray:
    """The H2 runs' common start: BFGS on ρ from ξ = 0 to ρ < 0.85."""
    return design_direct(plant, np.zeros(p), "exp", target_rho=0.85, max_iter=2000)[0].xi


def plant_3d():
    """The 3D default plant with the paper's H2 problem (post-impact velocities to the COM
    velocity; the default study's own H2 stage is on the touchdown heights), its parameter
    scale, ξ⁰ and the shipped exp design's ξ."""
    from bipedctl.cli.study import Study
    from bipedctl.config.loader import config_path

    st = Study.open(config_path("studies", "biped3d-h2-paper"))
    plant = st.plant(st.orbit())
    shipped = Study.open(config_path("studies", "biped3d-h2-paper"), Path("results/biped3d-exp/controller.yaml"))
    return plant, st.layout.parameter_scale[plant.free], st.layout.xi0, shipped.layout.xi0


def matrices() -> list[dict]:
    rows = []
    for n, p, k, h2_iter in FAMILIES:
        for seed in range(k):
            plant = family(n, p, seed)
            row = {"n": n, "p": p, "seed": seed, "exp": exp_runs(plant, np.zeros(p))}
            row["h2"] = h2_runs(plant, stable_start(plant, p), bmi_iter=h2_iter)
            rows.append(row)
            e, h = row["exp"], row["h2"]
            print(f"n {n:2d} p {p:3d} #{seed}: to 0.65 BMI {e['bmi']['to_0.65']} (slowest step "
                  f"{e['bmi']['slowest_step']} s), reduced steps {e['bmi_reduced']['to_0.65']} (slowest "
                  f"{e['bmi_reduced']['slowest_step']} s), BFGS {e['bfgs']['to_0.65']}; "
                  f"min ρ BFGS {e['bfgs_minimum']['rho']:.3f} (BMI stopped at {e['bmi']['final_rho']:.3f}); "
                  f"H2 −{100 * h['bmi']['reduction']:.0f}% BMI ({h['bmi']['seconds']} s), "
                  f"−{100 * h['bmi_reduced']['reduction']:.0f}% reduced steps ({h['bmi_reduced']['seconds']} s) vs "
                  f"−{100 * h['bfgs']['reduction']:.0f}% BFGS ({h['bfgs']['seconds']} s), "
                  f"−{100 * h['bfgs_barrier']['reduction']:.0f}% with the barrier ({h['bfgs_barrier']['seconds']} s)",
                  flush=True)
    return rows


def robot_3d() -> dict:
    plant, scale, xi0, xi_shipped = plant_3d()
    exp = exp_runs(plant, xi0, scale, min_iter=300, bfgs_iter=300)
    print(f"3D exp: to 0.65 BMI {exp['bmi']['to_0.65']}, reduced steps {exp['bmi_reduced']['to_0.65']}, "
          f"BFGS {exp['bfgs']['to_0.65']}; "
          f"to 0.9 BMI {exp['bmi']['to_0.9']}, BFGS {exp['bfgs']['to_0.9']}; BFGS min ρ "
          f"{exp['bfgs_minimum']['rho']:.3f} in {exp['bfgs_minimum']['seconds']} s", flush=True)
    h2 = h2_runs(plant, xi_shipped, scale)
    # the reduced steps (every one solved, the cap a barrier) up to 30 iterations: the paper's
    # −57% is reached, but that design falls in MuJoCo and on rigid ground (results/README.md)
    c, t0 = Counted(plant), time.perf_counter()
    res = design_h2(c, xi_shipped, w=0.1, max_iter=30, max_rho=0.9, scale=scale,
                    solver=ReducedH2Step(w=0.1, max_rho=0.9))
    h2["bmi_reduced_30"] = {"h2": res.final.h2_norm, "reduction": 1 - res.final.h2_norm / h2["start_h2"],
                            "rho": res.final.spectral_radius, "seconds": round(time.perf_counter() - t0, 2),
                            "evaluations": len(c.trace), "steps": len(res.iterations),
                            "unsolved_steps": sum(not _solved(r.solver_status) for r in res.iterations),
                            "slowest_step": round(max(r.bmi_seconds for r in res.iterations), 3)}
    print(f"3D H2 from the shipped exp design ({h2['start_h2']:.3f}): BMI −{100 * h2['bmi']['reduction']:.0f}% "
          f"in {h2['bmi']['seconds']} s (ρ {h2['bmi']['rho']:.3f}), reduced steps "
          f"−{100 * h2['bmi_reduced']['reduction']:.0f}% in {h2['bmi_reduced']['seconds']} s "
          f"(ρ {h2['bmi_reduced']['rho']:.3f}), BFGS −{100 * h2['bfgs']['reduction']:.0f}% "
          f"in {h2['bfgs']['seconds']} s (ρ {h2['bfgs']['rho']:.3f}), with the barrier "
          f"−{100 * h2['bfgs_barrier']['reduction']:.0f}% in {h2['bfgs_barrier']['seconds']} s "
          f"(ρ {h2['bfgs_barrier']['rho']:.3f}); reduced steps, 30 iterations "
          f"−{100 * h2['bmi_reduced_30']['reduction']:.0f}% in {h2['bmi_reduced_30']['seconds']} s "
          f"(ρ {h2['bmi_reduced_30']['rho']:.3f}, {h2['bmi_reduced_30']['unsolved_steps']} of "
          f"{h2['bmi_reduced_30']['steps']} steps unsolved)", flush=True)
    return {"exp": exp, "h2": h2}


def reduced_only() -> dict:
    """The BMI iteration with the reduced steps alone (bmi/nonsmooth.py, each ending with
    Newton's decrement test), on the same families and the 3D default plant: minutes, where
    the Cholesky H2 steps at n = 27 take half an hour."""
    rows = []
    for n, p, k, _ in FAMILIES:
        for seed in range(k):
            plant = family(n, p, seed)
            row = {"n": n, "p": p, "seed": seed,
                   "exp": exp_runs(plant, np.zeros(p), methods=("bmi_reduced",))["bmi_reduced"],
                   "h2": h2_runs(plant, stable_start(plant, p), methods=("bmi_reduced",))}
            rows.append(row)
            print(f"n {n:2d} p {p:3d} #{seed}: exp {row['exp']}; H2 {row['h2']}", flush=True)
    plant, scale, xi0, xi_shipped = plant_3d()
    robot = {"exp": exp_runs(plant, xi0, scale, methods=("bmi_reduced",))["bmi_reduced"],
             "h2": h2_runs(plant, xi_shipped, scale, methods=("bmi_reduced",)),
             "h2_30": h2_runs(plant, xi_shipped, scale, bmi_iter=30, methods=("bmi_reduced",))}
    print(f"3D: exp {robot['exp']}; H2 {robot['h2']}; H2, 30 iterations {robot['h2_30']}", flush=True)
    return {"matrices": rows, "biped3d": robot}


def main() -> None:
    if "--reduced" in sys.argv:
        out = Path("results/bench_direct_reduced.json")
        out.write_text(json.dumps(reduced_only(), indent=2) + "\n")
        print(f"wrote {out}")
        return
    quick = "--quick" in sys.argv
    out = Path("results/bench_direct.json")
    res = {"matrices": matrices()}
    out.write_text(json.dumps(res, indent=2) + "\n")  # the matrix rows survive a stopped 3D part
    if not quick:
        res["biped3d"] = robot_3d()
        out.write_text(json.dumps(res, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
