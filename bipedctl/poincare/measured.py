"""The stride map of another contact model (a soft-contact simulator) as a plant of the BMI.

The gait was designed on rigid impacts, so on soft ground its orbit is not invariant in ξ:
the simulator walks a nearby cycle whose fixed point x*_j(ξ) moves with ξ (DESIGN.md §3,
"Robust design across models"). This module uses the first implementation DESIGN.md
allows: finite differences of the simulator's own stride map around its own fixed point.

* A_j(ξ) = ∂P_j/∂x at x*_j(ξ), by central differences in the rigid plant's balanced chart
  of S (x = x_ref + U D z; the result projected along the rigid orbit's end velocity, as
  the rigid A is), so that A_j and the rigid A are blocks of one stacked plant.
* x*_j(ξ) by a damped Newton iteration on z ↦ P_j(z) − z with that Jacobian, warm-started
  from the previous ξ's fixed point; the first time, from x* and, where that fails, from
  where a walk of ``settle`` strides from x* ends (a stable cycle far from x*).
* The sensitivities are the rigid plant's: ∂A_j/∂ξ_k ≈ ∂A/∂ξ_k (the soft map differs from
  the rigid one mostly at the touchdown, which ξ hardly affects; the single-support flows
  that ξ acts on are the same). The BMI judges every step by the *measured* A_j at the new
  ξ, so this approximation can slow a step down but not let a bad one through. Where the
  cycle sits far from x* it slows it to a halt (MuJoCo 20 ms, its cycle 1.37 from x*: the
  trust region collapsed from w 5 to 2.5e-5 in five steps); ``secant`` then corrects them
  by Broyden's update from every pair of measured models (see :meth:`MeasuredPlant._secant`).
* A ξ at which Newton does not reach the fixed point (residual above ``accept``) gives a NaN
  model, as a fall does: A_j off the cycle is not the Jacobian of the walk the design is for.
  (Accepting it once let a design "converge" at ρ_j 0.87 on a linearization 0.06 off its
  cycle; measured afresh there, ρ_j was 1.4–1.7 and the walk diverged within 5 strides.)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import schur, solve_sylvester

from bipedctl.bmi.linear import Linearization, spectral_radius
from bipedctl.poincare.stride import PoincarePlant

Strides = Callable[[np.ndarray, list[np.ndarray]], list[np.ndarray | None]]


@dataclass
class FixedPointReport:
    residual: float  # ‖P_j(x) − x‖ in the balanced chart at the returned point
    distance: float  # ‖x*_j − x*‖ in the balanced chart (how far the soft cycle sits)
    newton_iterations: int
    strides: int  # simulated strides this evaluation
    spectral_radius: float


@dataclass
class MeasuredPlant:
    """ξ ↦ Linearization(A_j, B, C, ∂A/∂ξ, ∂B/∂ξ) of a simulator's stride map ``strides``
    (ξ, [x⁻] ↦ [next x⁻ or None when the robot fell]), B, C and the sensitivities the
    rigid plant's. A stride that falls makes A_j NaN: the BMI's backtracking rejects it."""

    rigid: PoincarePlant
    strides: Strides
    step: float = 1e-3  # finite-difference step in the balanced chart (or along ``directions``)
    # the finite differences' axes (full-state columns, one per coordinate of S); None: the
    # balanced chart's, U diag(d), which the first design evaluated fixes (so the same step
    # is another perturbation from another starting ξ); PoincarePlant.physical_directions
    # makes ``step`` a size in radians (and rates over the robot's time) whatever the start
    directions: np.ndarray | None = None
    modes: int | None = 6  # keep the dominant invariant subspace of A_j (None: all of A_j)
    newton: int = 6
    tol: float = 1e-6
    accept: float = 2e-2  # largest fixed-point residual (balanced chart) whose A_j is used
    # where the first search from x* fails: walk this many strides from x* and search again
    # from where the walk is (0: never)
    settle: int = 12
    secant: bool = False  # correct the borrowed sensitivities by Broyden's update (_secant)
    last: FixedPointReport | None = None
    _x_ref: np.ndarray | None = None
    _cache: dict = field(default_factory=dict)
    _correction: np.ndarray | None = None  # E: ∂A_j/∂ξ ≈ ∂A/∂ξ + E (secant)
    _previous: tuple | None = None  # (ξ_free, A_j, ∂A/∂ξ) of the last measured model

    @property
    def free(self) -> np.ndarray:
        return self.rigid.free


    def _jacobian(self, xi, x_ref, z, U, d):
        """g(z) and ∂g/∂z by central differences along the axes V (``directions``, default
        U D); g(z) = D⁻¹Uᵀ P_v (P_j(x_ref + U D z) − x_ref), and with S = D⁻¹Uᵀ P V the axes
        in the chart, ∂g/∂z = [(g(x + hv_k) − g(x − hv_k)) / 2h]_k S⁻¹."""
        m = len(z)
        V = U * d[None, :] if self.directions is None else self.directions
        x0 = x_ref + U @ (d * z)
        pts = [x0] + [x0 + self.step * v for v in V.T] + [x0 - self.step * v for v in V.T]
        ys = self.strides(xi, pts)
        if any(y is None for y in ys):
            return None, None
        g = [self.rigid.chart_coordinates(y - x_ref) for y in ys]
        J = np.column_stack([(g[1 + k] - g[1 + m + k]) / (2 * self.step) for k in range(m)])
        if self.directions is not None:
            J = np.linalg.solve(np.column_stack([self.rigid.chart_coordinates(v) for v in V.T]).T, J.T).T
        return g[0], J

    def __call__(self, xi: np.ndarray) -> Linearization:
        key = np.asarray(xi).tobytes()
        if key in self._cache:
            return self._cache[key][0]
        lin = self.rigid(xi)
        first = self._x_ref is None
        x_ref, J, rep = self._search(xi, self.rigid.x_star if first else self._x_ref)
        if first and rep.residual > self.accept and self.settle:
            # a cycle far from x* (3.8° of yaw and −3.4° of roll on compliant ground at k = 1e8)
            # is beyond the chord iteration from x*, but a stable one is where the walk settles
            x, walked = self.rigid.x_star, 0
            for _ in range(self.settle):
                (y,) = self.strides(xi, [x])
                if y is None:
                    break
                x, walked = y, walked + 1
            if walked == self.settle:
                x2, J2, rep2 = self._search(xi, x)
                rep2.strides += rep.strides + walked
                if rep2.residual < rep.residual:
                    x_ref, J, rep = x2, J2, rep2
        if J is not None:
            self._x_ref = x_ref
        J = J if rep.residual <= self.accept else None
        if self.secant and J is not None:
            lin = self._secant(np.asarray(xi, dtype=float)[self.free], J, lin)
        return self._store(key, lin, J, rep)

    def _secant(self, xi_free: np.ndarray, J: np.ndarray, lin: Linearization) -> Linearization:
        """lin with ∂A/∂ξ + E, E corrected by Broyden's rank-one update so that the model at the
        last measured ξ predicts this one: with s = ξ − ξ_prev and the residual
        R = A_j − A_j,prev − Σ_k s_k (∂A/∂ξ_k + E_k) at ξ_prev, E_k += s_k R / ‖s‖². Along every
        step the BMI tried, the first-order model then matches what was measured; across
        others it keeps the rigid plant's sensitivities."""
        E = np.zeros_like(lin.dA) if self._correction is None else self._correction
        if self._previous is not None:
            x0, J0, dA0 = self._previous
            step = xi_free - x0
            ss = float(step @ step)
            if ss > 0:  # the same ξ again (a cache miss after clearing) teaches nothing
                R = J - J0 - np.tensordot(step, dA0 + E, axes=1)
                E = E + np.einsum("p,ij->pij", step / ss, R)
        self._correction = E
        self._previous = (xi_free, J, lin.dA)  # fresh arrays of this call, never modified
        return Linearization(lin.A, lin.B, lin.C, lin.dA + E, lin.dB)

    def _search(self, xi: np.ndarray, x_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, FixedPointReport]:
        """The damped chord-Newton search for P_j(x) = x from ``x_ref``: (the point reached,
        the FD Jacobian there, the report)."""
        U, d, _ = self.rigid.balanced_chart()
        x_ref = x_ref.copy()
        z = np.zeros(U.shape[1])
        g, J = self._jacobian(xi, x_ref, z, U, d)
        strides, it = 2 * len(z) + 1, 0
        if g is None:
            return x_ref, None, FixedPointReport(np.inf, np.nan, 0, strides, np.inf)
        r = g - z
        for it in range(1, self.newton + 1):  # noqa: B007  damped Newton (chord: the Jacobian is kept)
            if np.linalg.norm(r) < self.tol:
                break
            dz = -np.linalg.solve(J - np.eye(len(z)), r)
            for frac in (1.0, 0.5, 0.25):
                zn = z + frac * dz
                (y,) = self.strides(xi, [x_ref + U @ (d * zn)])
                strides += 1
                if y is not None:
                    rn = self.rigid.chart_coordinates(y - x_ref) - zn
                    if np.linalg.norm(rn) < np.linalg.norm(r):
                        z, r = zn, rn
                        break
            else:
                break
        if np.linalg.norm(z) > 10 * self.step:  # moved: the Jacobian at the fixed point itself
            x_ref = x_ref + U @ (d * z)
            z = np.zeros_like(z)
            g, J2 = self._jacobian(xi, x_ref, z, U, d)
            strides += 2 * len(z) + 1
            if g is not None:
                J, r = J2, g - z
        x_ref = x_ref + U @ (d * z)
        dist = float(np.linalg.norm(self.rigid.chart_coordinates(x_ref - self.rigid.x_star)))
        return x_ref, J, FixedPointReport(float(np.linalg.norm(r)), dist, it, strides, spectral_radius(J))

    @property
    def fixed_point(self) -> np.ndarray | None:
        """The last fixed point x*_j found (full coordinates), None before the first call."""
        return None if self._x_ref is None else self._x_ref.copy()

    def report(self, xi: np.ndarray) -> FixedPointReport:
        """The fixed-point search behind the model at ξ."""
        key = np.asarray(xi).tobytes()
        if key not in self._cache:
            self(xi)
        return self._cache[key][1]

    def _store(self, key, lin: Linearization, J, rep: FixedPointReport) -> Linearization:
        if J is None:
            k = self.modes or lin.n
            nan = np.full((k, k), np.nan)
            out = Linearization(nan, np.full((k, lin.B.shape[1]), np.nan), np.zeros((lin.C.shape[0], k)),
                                np.zeros((lin.p, k, k)), np.zeros((lin.p, k, lin.B.shape[1])))
        elif self.modes is None:
            out = Linearization(J, lin.B, lin.C, lin.dA, lin.dB)
        else:
            out = dominant_part(Linearization(J, lin.B, lin.C, lin.dA, lin.dB), self.modes)
        self.last = rep
        if len(self._cache) > 8:
            self._cache.clear()
        self._cache[key] = (out, rep)
        return out


def dominant_part(lin: Linearization, k: int) -> Linearization:
    """The model restricted to the invariant subspace of A's k largest eigenvalues (k + 1 if
    the k-th is one of a complex pair): with the sorted real Schur form A = Z T Zᵀ and
    T11 X − X T22 = −T12, the right basis is Z1 and the left one Z1 − Z2 Xᵀ, so the reduced
    A is T11 (the same dominant eigenvalues) and the reduced ∂A/∂ξ_k gives them their
    first-order perturbation. Keeps the stacked BMI small (a step at n = 34 took minutes)."""
    ev = np.linalg.eigvals(lin.A)
    mags = np.sort(np.abs(ev))[::-1]
    if k >= len(ev):
        return lin
    cut = 0.5 * (mags[k - 1] + mags[k]) if mags[k - 1] > mags[k] * (1 + 1e-9) else mags[k] * (1 - 1e-9)
    T, Z, m = schur(lin.A, output="real", sort=lambda re, im: np.hypot(re, im) > cut)
    X = solve_sylvester(T[:m, :m], -T[m:, m:], -T[:m, m:])
    right, left = Z[:, :m], Z[:, :m] - Z[:, m:] @ X.T
    return Linearization(T[:m, :m], left.T @ lin.B, lin.C @ right, np.einsum("xi,pxy,yj->pij", left, lin.dA, right),
                         np.einsum("xi,pxd->pid", left, lin.dB))


def touchdown_mismatch(rigid: PoincarePlant, strides: Strides, xi: np.ndarray) -> np.ndarray:
    """r_j = P_j(x*) − P(x*) in the rigid plant's balanced chart: where one stride of another
    contact model, started on the rigid orbit, lands compared with the rigid map (the orbit is
    invariant in the rigid model, so P(x*) = x* up to the fixed-point residual). NaN if the
    stride fell."""
    (y,) = strides(xi, [rigid.x_star])
    if y is None:
        return np.full(rigid.balanced_chart()[0].shape[1], np.nan)
    return rigid.chart_coordinates(y - rigid.stride(rigid.x_star, xi))


def cycle_shift(rigid: PoincarePlant, strides: Strides, xi: np.ndarray, fd_step: float = 1e-2,
                directions: np.ndarray | None = None, newton: int = 6) -> dict:
    """How another contact model's cycle sits against the rigid orbit at ξ (balanced chart):
    the one-stride mismatch r_j from x*, the shift of the fixed point it predicts to first
    order, (I − A)⁻¹ r_j, and what the measured plant finds: the fixed point x*_j, its
    distance, the residual and ρ(A_j) there, and the cosine between the predicted and the
    measured shift. On the 3D soft-landing exp design and the default compliant ground the
    prediction held (0.48 against 0.52, cosine 0.96) while ρ(A_j) was 1.36 against the rigid
    0.69: that ground's stride map differs in its Jacobian, not mainly in where its cycle is."""
    r = touchdown_mismatch(rigid, strides, xi)
    A = rigid(xi).A
    out = {"mismatch": float(np.linalg.norm(r)), "predicted_shift": None, "shift_cosine": None}
    if np.all(np.isfinite(r)) and spectral_radius(A) < 1:
        pred = np.linalg.solve(np.eye(len(A)) - A, r)
        out["predicted_shift"] = float(np.linalg.norm(pred))
    mp = MeasuredPlant(rigid, strides, step=fd_step, modes=None, directions=directions, newton=newton)
    mp(xi)
    rep = mp.report(xi)
    out["measured"] = rep.__dict__
    if out["predicted_shift"] is not None and np.isfinite(rep.residual) and mp.fixed_point is not None:
        z = rigid.chart_coordinates(mp.fixed_point - rigid.x_star)
        if np.linalg.norm(z) > 0:
            out["shift_cosine"] = float(pred @ z / (np.linalg.norm(pred) * np.linalg.norm(z)))
    return out


@dataclass
class MatchedChannels:
    """The rigid plant with extra disturbance channels E (columns: measured touchdown
    mismatches r_j, weighted): B = [B_rigid, E], ∂E/∂ξ taken as 0 (E is re-measured
    between H2 rounds). The H2 step then also shrinks Σ_k ‖C A^k r_j‖², the accumulated
    effect of a mismatch that recurs at every touchdown (DESIGN.md §3, Problem 2's d[k]
    matched to what the other contact models do)."""

    rigid: PoincarePlant
    E: np.ndarray

    @property
    def free(self) -> np.ndarray:
        return self.rigid.free

    def __call__(self, xi: np.ndarray) -> Linearization:
        lin = self.rigid(xi)
        dE = np.zeros((lin.p, *self.E.shape))
        return Linearization(lin.A, np.hstack([lin.B, self.E]), lin.C, lin.dA, np.concatenate([lin.dB, dE], axis=2))
