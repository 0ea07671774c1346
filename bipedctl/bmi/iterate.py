"""The iteration (29): ξ^{ℓ+1} = ξ^ℓ + Δξ*, re-evaluating the real A(ξ), B(ξ) each time."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from typing import Protocol

import numpy as np

from bipedctl.bmi.linear import Linearization, dominant_eigenvalues, spectral_radius
from bipedctl.bmi.steps import ExpStepSolver, H2StepSolver, StepResult
from bipedctl.bmi.theory import lemma1_certificate


class Plant(Protocol):
    """ξ ↦ the linearized return map, with sensitivities for the free entries of ξ."""

    free: np.ndarray  # indices of the free parameters in ξ

    def __call__(self, xi: np.ndarray) -> Linearization: ...


@dataclass(frozen=True)
class Evaluation:
    spectral_radius: float
    eigenvalues: list[list[float]]  # dominant, as [re, im]
    h2_norm: float

    @classmethod
    def of(cls, lin: Linearization) -> Evaluation:
        if not np.all(np.isfinite(lin.A)):  # a measured model that fell or missed its fixed point
            return cls(float("inf"), [], float("inf"))
        return cls(spectral_radius(lin.A), cls.dominant(lin.A), lin.h2_norm())

    @staticmethod
    def dominant(A: np.ndarray) -> list[list[float]]:
        """The six dominant eigenvalues of A as [re, im], as reports list them."""
        return [[float(e.real), float(e.imag)] for e in dominant_eigenvalues(A, k=6)]


@dataclass(frozen=True)
class IterationRecord:
    iteration: int
    spectral_radius: float
    eigenvalues: list[list[float]]
    h2_norm: float
    step_norm: float
    mu: float
    eta: float
    rho_hat: float
    step_objective: float
    solver_status: str
    solver_iterations: int
    bmi_seconds: float
    seconds: float
    step_scale: float = 1.0  # fraction of Δξ* accepted by the real-ρ backtracking
    certificate: dict | None = None  # Theorem 2/3's conditions at the iterate (``certify``)
    w: float = 0.0  # the weight this step was solved with (the trust region, see _trust_step)
    retries: int = 0  # re-solves with w/10 before a fraction of the step helped
    # exp: Lemma 1's tight certificate of the step's Â(Δξ*), re-solved (bmi.theory.lemma1_certificate)
    lemma1: dict | None = None


SUCCESS = ("converged", "max_iterations")


@dataclass
class DesignResult:
    kind: str  # "exp" or "h2"
    status: str  # "converged", "max_iterations" (H2: stopped at the cap, the design is valid) or "not_converged"
    reason: str
    initial: Evaluation
    final: Evaluation
    xi: np.ndarray
    iterations: list[IterationRecord] = field(default_factory=list)
    step_mode: str = ""

    @property
    def ok(self) -> bool:
        """A usable design: converged, or an H2 design stopped at its iteration cap."""
        return self.status in SUCCESS

    def to_dict(self) -> dict:
        return {"kind": self.kind, "status": self.status, "reason": self.reason,
                "step_mode": self.step_mode, "initial": asdict(self.initial),
                "final": asdict(self.final), "iterations": [asdict(r) for r in self.iterations]}


Callback = Callable[[IterationRecord, np.ndarray], None]
Certifier = Callable[[np.ndarray, np.ndarray, float], dict]  # (ξ^ℓ, Δξ*, µ*) ↦ report


@dataclass(frozen=True)
class _Trial:
    """A step accepted by the real model: the new point, its fraction of Δξ*, how it was solved."""

    xi: np.ndarray
    lin: Linearization
    scale: float
    step: StepResult
    w: float
    retries: int
    certificate: dict | None


def _accept(records: list[IterationRecord], trial: _Trial, t0: float,
            on_iteration: Callback | None, lemma1: dict | None = None) -> IterationRecord:
    """Record an accepted iteration and report it (the checkpoint hook)."""
    ev, step = Evaluation.of(trial.lin), trial.step
    rec = IterationRecord(len(records) + 1, ev.spectral_radius, ev.eigenvalues, ev.h2_norm,
                          trial.scale * step.step_norm, step.mu, step.eta, step.rho_hat,
                          step.objective, step.solver_status, step.iterations, step.seconds,
                          time.perf_counter() - t0, trial.scale, trial.certificate, trial.w, trial.retries,
                          lemma1)
    records.append(rec)
    if on_iteration:
        on_iteration(rec, trial.xi.copy())
    return rec


def _scaled(lin: Linearization, scale: np.ndarray) -> Linearization:
    """The same model in the BMI's units Δz = Δξ / scale (scale > 0 per free parameter):
    gains of very different sizes (e.g. position and velocity gains) get comparable steps."""
    return replace(lin, dA=lin.dA * scale[:, None, None], dB=lin.dB * scale[:, None, None])


def _backtrack(plant: Plant, xi: np.ndarray, dxi: np.ndarray,
               better: Callable[[Linearization], bool]):
    """Accept a step by the real model: the first of Δξ, Δξ/2, …, Δξ/32 that is ``better``.
    Far from the optimum the first-order model (25) overshoots; a step so large that the
    closed-loop flow blows up (a non-finite A or B) is not better."""
    for scale in (1.0, 0.5, 0.25, 0.125, 0.0625, 0.03125):
        trial = xi.copy()
        trial[plant.free] += scale * dxi
        lin = plant(trial)
        if np.all(np.isfinite(lin.A)) and np.all(np.isfinite(lin.B)) and better(lin):
            return trial, lin, scale
    return None


@dataclass(frozen=True)
class _NoStep:
    """Why no step was accepted: a solve was unusable (``reason``, the latest such), or every
    solve was usable but no fraction of it helped the real model (``reason`` is None)."""

    reason: str | None


def _trust_step(solve: Callable[[float], StepResult], usable: Callable[[StepResult, float], str | None],
                plant: Plant, xi: np.ndarray, d: np.ndarray, better: Callable[[Linearization], bool],
                w: float, certify: Certifier | None, retries: int = 4) -> _Trial | _NoStep:
    """Solve the step with weight ``w`` and accept the first fraction of it that is ``better``
    for the real model (any finite step is tried, also one ``usable`` rejects: the reason is
    kept for the report); when none is, re-solve with w/10 (a smaller w is a shorter step: a
    trust region), up to ``retries`` times. Returns the accepted trial or why there is none."""
    why = None
    for k in range(retries + 1):
        step = solve(w)
        bad = usable(step, w)
        # the real model decides: a step Ipopt left short of improving the linearized model
        # (at its iteration cap) is still tried, since a fraction of it often helps (3D:
        # without this the design stopped at ρ 0.79 against its target 0.7)
        if np.all(np.isfinite(step.dxi)):
            found = _backtrack(plant, xi, d * step.dxi, better)
            if found is not None:
                cert = certify(xi, d * step.dxi, step.mu) if certify else None
                return _Trial(*found, step, w, k, cert)
        why = bad or why
        w /= 10
    return _NoStep(why)


W_FLOOR = 1e-6  # a trust region below this fraction of the user's w ends the design


def _collapsed(w_now: float, w: float) -> str:
    return (f"trust region collapsed: w = {w_now:.1e} < {W_FLOOR:.0e} × {w:g} (the steps Ipopt "
            "finds no longer help the real model)")


def _next_w(w: float, scale: float, w_max: float) -> float:
    """Trust-region update: widen after a full step (up to ``w_max``: the user's w times the
    design's ``w_growth``), shrink by the accepted fraction after a partial one, by at most
    4×: Ipopt solves small-w steps badly, and shrinking by a 1/32 fraction sent w to 1e-5
    within a few iterations (prosthesis-only 3D with roll feedback, stalled at ρ 2.9)."""
    return min(2 * w, w_max) if scale == 1.0 else w * max(scale, 0.25)


def _solver_per_size(given, build: Callable[[Linearization], object]) -> Callable[[Linearization], object]:
    """ln ↦ the step solver for ln's shape: ``given`` if the caller passed one, else one built
    per (n, p, nd, nc). A stacked plant's measured models keep their dominant modes
    (poincare/measured.dominant_part), k or k + 1 of them as a complex pair splits."""
    built: dict = {}

    def solver_for(ln: Linearization):
        if given is not None:
            return given
        key = (ln.n, ln.p, ln.B.shape[1], ln.C.shape[0])
        if key not in built:
            built[key] = build(ln)
        return built[key]
    return solver_for


def design_exp(plant: Plant, xi0: np.ndarray, *, w: float = 0.1, mode: str = "relaxed",
               max_iter: int = 10, target_rho: float = 1.0, solver: ExpStepSolver | None = None,
               on_iteration: Callback | None = None, history: list[IterationRecord] | None = None,
               scale: np.ndarray | None = None, certify: Certifier | None = None,
               step_iterations: int = 3000, w_growth: float = 1.0) -> DesignResult:
    """Exponential design (Section IV): iterate until ρ(A(ξ)) < target_rho.

    ``history`` resumes an interrupted run whose last iterate is ``xi0``; ``scale`` (one
    positive number per free parameter) sets the units of ‖Δξ‖ in the step (25);
    ``certify`` evaluates Theorem 2 at every iterate (see :mod:`bipedctl.bmi.certify`);
    ``step_iterations`` is Ipopt's cap per step (for the default solver); ``w_growth``: the
    trust region w may widen to w_growth × w after full steps. At 1 (the paper's fixed w)
    w = 0.1 reached ρ < 0.65 in 30 steps on 0 of 7 random families (n = 8, p = 20), from
    ρ 1.7; at 100, on 7 of 7 in 7–13 steps, and 5 of 5 at n = 17, p = 78.
    """
    xi = np.array(xi0, dtype=float)
    d = np.ones(len(plant.free)) if scale is None else np.asarray(scale, dtype=float)
    lin = plant(xi)
    solver_for = _solver_per_size(solver, lambda ln: ExpStepSolver(ln.n, ln.p, w=w, mode=mode,
                                                                   max_iter=step_iterations))
    records = list(history or [])
    initial = Evaluation.of(lin)  # of the resumed point when resuming; fixed below
    status, reason = "not_converged", f"maximum iterations ({max_iter}) reached"
    if not np.all(np.isfinite(lin.A)):  # a measured model whose strides fell at the start
        return DesignResult("exp", status, "the model at the starting ξ is not finite (a measured model's "
                            "robot fell or has no cycle there): start from a stabilizing design",
                            initial, initial, xi, records, mode)
    if spectral_radius(lin.A) < target_rho:
        status, reason = "converged", "initial design already meets the target"
    w_now = records[-1].w if records and records[-1].w > 0 else w
    while status != "converged" and len(records) < max_iter:
        if w_now < W_FLOOR * w:
            reason = _collapsed(w_now, w)
            break
        t0 = time.perf_counter()
        rho0 = spectral_radius(lin.A)
        scaled = _scaled(lin, d)

        def usable(step: StepResult, wk: float, r=rho0) -> str | None:
            if not np.all(np.isfinite(step.dxi)) or step.objective >= -wk * (1 - r**2) - 1e-12:
                return f"BMI step failed ({step.solver_status}): no improvement of the linearized model"
            return None

        # a retry (wk < w_now) also scales δ to the certificate, see ExpStepSolver.solve
        trial = _trust_step(lambda wk, ln=scaled, w0=w_now: solver_for(ln).solve(
                                ln, w=wk, scaled_regularization=wk < w0),
                            usable, plant, xi, d, lambda ln, r=rho0: spectral_radius(ln.A) < r, w_now,
                            certify)
        if isinstance(trial, _NoStep):
            reason = trial.reason or "no fraction of the BMI step decreases the real spectral radius"
            break
        xi, lin = trial.xi, trial.lin
        rec = _accept(records, trial, t0, on_iteration, lemma1_certificate(scaled.A_hat(trial.step.dxi)))
        w_now = _next_w(trial.w, trial.scale, w_growth * w)
        if rec.spectral_radius < target_rho:
            status, reason = "converged", f"ρ(A) = {rec.spectral_radius:.4f} < {target_rho}"
    return DesignResult("exp", status, reason, initial, Evaluation.of(lin), xi, records, mode)


def design_h2(plant: Plant, xi0: np.ndarray, *, w: float = 0.1, max_iter: int = 3,
              target_h2: float | None = None, rel_tol: float = 1e-3, max_rho: float = 1.0,
              solver: H2StepSolver | None = None, on_iteration: Callback | None = None,
              history: list[IterationRecord] | None = None, scale: np.ndarray | None = None,
              certify: Certifier | None = None, step_iterations: int = 300,
              w_growth: float = 1.0) -> DesignResult:
    """H2 design (Section V) from an exponentially stable ξ⁰: decrease ‖T_dc‖_H2 while the
    real model stays stable; stop at the target, on stagnation or after max_iter steps.
    A step is accepted only if the real H2 norm decreases and ρ(A) stays below
    max(``max_rho``, ρ of the start): the H2 step alone lets ρ creep towards 1, which
    keeps the linear H2 small but shrinks the nonlinear basin (measured on the 3D robot:
    ρ 0.66 → 0.98 and more falls under impact disturbances than the exp design).
    ``scale`` as in :func:`design_exp`; ``certify`` evaluates Theorem 3 at every iterate;
    ``step_iterations`` is Ipopt's cap per step (for the default solver); ``w_growth`` as in
    :func:`design_exp`."""
    xi = np.array(xi0, dtype=float)
    d = np.ones(len(plant.free)) if scale is None else np.asarray(scale, dtype=float)
    lin = plant(xi)
    initial = Evaluation.of(lin)
    if initial.spectral_radius >= 1:
        return DesignResult("h2", "not_converged", "the starting design is not exponentially "
                            f"stable (ρ = {initial.spectral_radius:.4f})", initial, initial, xi)
    solver_for = _solver_per_size(solver, lambda ln: H2StepSolver(ln.n, ln.p, ln.B.shape[1], ln.C.shape[0],
                                                                  w=w, max_iter=step_iterations))
    records = list(history or [])
    status, reason = "max_iterations", f"maximum iterations ({max_iter}) reached"
    w_now = records[-1].w if records and records[-1].w > 0 else w
    while len(records) < max_iter:
        if w_now < W_FLOOR * w:
            reason = _collapsed(w_now, w)
            status = "converged" if records else "not_converged"
            break
        if target_h2 is not None and lin.h2_norm() <= target_h2:
            status, reason = "converged", "H2 target met"
            break
        t0 = time.perf_counter()
        h_before = lin.h2_norm()
        scaled = _scaled(lin, d)

        def usable(step: StepResult, _wk: float) -> str | None:
            if not np.all(np.isfinite(step.dxi)) or step.rho_hat >= 1:
                return f"H2 step failed ({step.solver_status})"
            return None

        rho_cap = max(max_rho, initial.spectral_radius)

        def better(ln: Linearization, hb=h_before, cap=rho_cap) -> bool:
            return spectral_radius(ln.A) < cap and ln.h2_norm() < hb

        trial = _trust_step(lambda wk, ln=scaled: solver_for(ln).solve(ln, w=wk), usable, plant, xi, d,
                            better, w_now, certify)
        if isinstance(trial, _NoStep):
            if trial.reason:
                status, reason = "not_converged", trial.reason
                break
            reason = "no fraction of the H2 step decreases the real H2 norm; kept the last design"
            status = "converged" if records else "not_converged"
            break
        xi, lin = trial.xi, trial.lin
        rec = _accept(records, trial, t0, on_iteration)
        w_now = _next_w(trial.w, trial.scale, w_growth * w)
        if h_before - rec.h2_norm < rel_tol * h_before:
            status, reason = "converged", "H2 norm stagnated"
            break
    if target_h2 is not None and lin.h2_norm() > target_h2:
        status = "not_converged"
        reason = f"H2 target {target_h2} not met ({reason})"
    return DesignResult("h2", status, reason, initial, Evaluation.of(lin), xi, records, "h2")


def design_h2_rounds(plant: Plant, xi0: np.ndarray, *, rounds: int, update: Callable[[np.ndarray], dict],
                     max_iter: int = 3, on_round: Callable[[int, dict], None] | None = None,
                     **kw) -> tuple[DesignResult, list[dict]]:
    """:func:`design_h2` in rounds for a plant whose channels depend on ξ through data it
    cannot differentiate (e.g. measured touchdown mismatches of other contact models):
    ``update(ξ)`` re-measures them before each round and returns figures for the report.
    Each round runs up to ``max_iter`` iterations; the records accumulate."""
    xi, records, log, res = np.array(xi0, dtype=float), list(kw.pop("history", None) or []), [], None
    for k in range(rounds):
        info = update(xi)
        log.append(info)
        if on_round:
            on_round(k, info)
        before = len(records)
        res = design_h2(plant, xi, max_iter=before + max_iter, history=records, **kw)
        records, xi = res.iterations, res.xi
        if not res.ok or len(records) == before:
            break
    log.append(update(xi))
    return res, log
