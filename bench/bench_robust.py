"""Benchmarks of the robustness work (issue 13): prints its figures and writes
results/bench_robust.json.

    python bench/bench_robust.py

* 100 MuJoCo steps of the 3D biped (the shipped exp design; 1 ms contact, where it walks,
  and the default 4 ms contact file, where it falls: seconds per step);
* one MuJoCo stride-map evaluation and a finite-difference Jacobian of it (34 strides on a
  pool of 2 processes), and the FD Jacobian's dominant eigenvalue against the FD step
  (MuJoCo starts a contact at a time step: the map has small jumps);
* the exponential step on random families (n = 17, p = 78, ρ(A0) = 1.7): the Cholesky NLP
  against BFGS on the step objective (nonsmooth), time and ρ(Â).

The robustness matrix's wall time is in results/robustness-biped3d/robustness.json
(``wall_seconds``, ``workers``), made by the command in results/README.md.
"""

from __future__ import annotations  # noqa: I001

import bipedctl  # noqa: F401  (first: it sets the BLAS thread count before numpy loads)
import json
import time
from pathlib import Path

import numpy as np

from bipedctl.bmi import ExpStepSolver, spectral_radius
from bipedctl.bmi.nonsmooth import NonsmoothExpStep
from bipedctl.bmi.plants import MatrixPlant
from bipedctl.cli.study import Study
from bipedctl.config.contact import MujocoContactSpec
from bipedctl.config.loader import config_path, load_spec
from bipedctl.poincare.measured import MeasuredPlant
from bipedctl.sim.mujoco_sim import MujocoSimulator, MujocoStrideMap
from bipedctl.sim.strides import ParallelStrides


def mujoco_walks(st, orbit) -> dict:
    out = {}
    for name, c in (("1ms", MujocoContactSpec(time_constant=0.001)),
                    ("default_file", load_spec(MujocoContactSpec, config_path("contact", "mujoco")))):
        sim = MujocoSimulator(st.model, orbit, st.layout, st.layout.xi0, c)
        t = time.perf_counter()
        r = sim.run(steps=100)
        dt = time.perf_counter() - t
        out[name] = {"contact": c.model_dump(), "seconds": dt, "steps": r.steps, "reason": r.reason,
                     "seconds_per_step": dt / max(r.steps, 1), "seconds_per_100_steps": 100 * dt / max(r.steps, 1)}
    return out


def stride_map(st, orbit) -> dict:
    c = MujocoContactSpec(time_constant=0.004)
    sm = MujocoStrideMap(MujocoSimulator(st.model, orbit, st.layout, st.layout.xi0, c))
    t = time.perf_counter()
    sm.stride(orbit.x_star)
    one = time.perf_counter() - t
    rigid = st.plant(orbit)
    rigid(st.layout.xi0)
    pool = ParallelStrides(st.model, orbit, st.layout, c)
    rows = {}
    try:
        for h in (1e-4, 1e-3, 1e-2):
            # the FD Jacobian at x* itself, however far one stride from x* lands (no search)
            mp = MeasuredPlant(rigid, pool, step=h, modes=None, newton=0, accept=np.inf, settle=0)
            t = time.perf_counter()
            lin = mp(st.layout.xi0)
            rows[f"{h:g}"] = {"seconds": time.perf_counter() - t, "spectral_radius": spectral_radius(lin.A),
                              "residual_at_x_star": mp.last.residual}
    finally:
        pool.close()
    return {"one_stride_seconds": one, "fd_jacobian_by_step": rows,
            "rigid_spectral_radius": spectral_radius(rigid(st.layout.xi0).A)}


def exp_steps(instances: int = 5) -> dict:
    out = {}
    cholesky = ExpStepSolver(17, 78, w=5.0)
    for name, solver in (("cholesky_nlp", cholesky), ("nonsmooth_bfgs", NonsmoothExpStep(w=5.0))):
        rows = []
        for seed in range(instances):
            lin = MatrixPlant.random(17, 78, rho=1.7, seed=seed)(np.zeros(78))
            s = solver.solve(lin, w=5.0)
            rows.append((s.seconds, s.rho_hat, s.objective))
        out[name] = {"mean_seconds": float(np.mean([r[0] for r in rows])),
                     "rho_hat": [float(r[1]) for r in rows], "step_objective": [float(r[2]) for r in rows]}
    return out


if __name__ == "__main__":
    st = Study.open(config_path("studies", "biped3d-exp"), Path("results/biped3d-exp/controller.yaml"))
    orbit = st.orbit()
    res = {"mujoco_3d": mujoco_walks(st, orbit), "mujoco_stride_map": stride_map(st, orbit),
           "exp_step_random_n17_p78": exp_steps()}
    print(json.dumps(res, indent=2))
    Path("results").mkdir(exist_ok=True)
    Path("results/bench_robust.json").write_text(json.dumps(res, indent=2) + "\n")
