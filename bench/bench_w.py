"""The paper's weights w with the fixed trust region and with one that may widen
(``w_growth``), on bench_direct.py's random families; prints its figures and writes
results/bench_w.json.

    python bench/bench_w.py      # n = 8, p = 20 (7 families) and n = 17, p = 78 (5): ≈ 3 min

Each run starts at ξ⁰ = 0 (ρ(A0) = 1.7) with at most 30 BMI steps to ρ < 0.65. Per run: the
status, final ρ, steps, seconds, steps at Ipopt's cap and the largest Lemma 1 gap
|√(1 − µ) − ρ(Â)| of the accepted steps (the δ·trace W bias shows there).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from bench_direct import family

from bipedctl.bmi import design_exp

CASES = [(8, 20, 7, w, g) for w in (0.05, 0.1, 0.5) for g in (1.0, 100.0)] + [(17, 78, 5, 0.1, g) for g in (1.0, 100.0)]


def run(n: int, p: int, seed: int, w: float, growth: float) -> dict:
    t0 = time.perf_counter()
    res = design_exp(family(n, p, seed), np.zeros(p), w=w, max_iter=30, target_rho=0.65, w_growth=growth)
    gaps = [abs(np.sqrt(1 - r.mu) - r.rho_hat) for r in res.iterations if r.mu < 1]
    return {"seed": seed, "status": res.status, "rho": res.final.spectral_radius, "steps": len(res.iterations),
            "seconds": round(time.perf_counter() - t0, 3),
            "at_cap": sum(r.solver_status == "Maximum_Iterations_Exceeded" for r in res.iterations),
            "max_lemma1_gap": max(gaps, default=0.0)}


def main() -> None:
    rows = []
    for n, p, k, w, g in CASES:
        runs = [run(n, p, s, w, g) for s in range(k)]
        done = sum(r["status"] == "converged" for r in runs)
        steps = [r["steps"] for r in runs if r["status"] == "converged"]
        rows.append({"n": n, "p": p, "w": w, "w_growth": g, "converged": done, "families": k, "runs": runs})
        print(f"n {n:2d} p {p:2d} w {w:<4g} growth {g:<5g}: {done}/{k} reach ρ < 0.65"
              + (f" in {min(steps)}–{max(steps)} steps" if steps else "")
              + f"; {sum(r['at_cap'] for r in runs)} steps at the cap; largest Lemma 1 gap "
              f"{max(r['max_lemma1_gap'] for r in runs):.2g}", flush=True)
    out = Path("results/bench_w.json")
    out.write_text(json.dumps({"cases": rows}, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
