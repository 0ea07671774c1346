"""Fragility of a design: how far ρ(A(ξ)) moves when ξ itself is a little off.

A controller is fragile (Keel & Bhattacharyya, "Robust, fragile, or optimal?", 1997) when
small changes of its own parameters destroy what it was designed for. For every eigenvalue
λ_i of A(ξ), ∂|λ_i|/∂ξ_k = Re(λ̄_i/|λ_i| · u_iᴴ A_k v_i / u_iᴴ v_i) (bmi/direct.modulus_gradients,
which radius_gradient uses too), so to first order a change δ of the free entries with
‖δ‖ = ε moves |λ_i| by at most ε‖∇|λ_i|‖, along ∇|λ_i|. This module evaluates the plant
there, at the few eigenvalues whose first-order worst case is largest, and reports what ρ
really is at those points.

On the 3D soft-landing exp design (ρ 0.689) a 1% change of ξ along those directions gives
ρ 13.1 and 3.69 (the shipped paper-gait exp design: 4.96, 2.80), and six random 1% changes
gave 0.67–3.3: the design's stability is a cancellation of a ~100× growth within each step
by the next impact, and other contact models or masses break it as a change of ξ does.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from bipedctl.bmi.direct import modulus_gradients
from bipedctl.bmi.iterate import Plant
from bipedctl.bmi.linear import spectral_radius


@dataclass
class Fragility:
    relative_step: float  # ε as a fraction of ‖ξ_free‖ (in the design's parameter units)
    step: float  # ε itself
    spectral_radius: float  # ρ at ξ
    radius_gradient_norm: float  # ‖∇ρ‖ at ξ
    predicted_worst: float  # max_i |λ_i| + ε‖∇|λ_i|‖ (first order)
    measured: list[float]  # ρ at ξ + ε ∇|λ_i|/‖∇|λ_i|‖ for the top eigenvalues by that bound
    worst: float  # max of measured and ρ

    def as_dict(self) -> dict:
        return asdict(self)


def fragility(plant: Plant, xi: np.ndarray, relative_step: float = 0.01, modes: int = 4,
              scale: np.ndarray | None = None) -> Fragility:
    """ρ of the plant at ξ moved by ε = relative_step·‖ξ_free/scale‖ along the first-order
    worst directions of the ``modes`` eigenvalues with the largest bound |λ_i| + ε‖∇|λ_i|‖
    (the units z = ξ_free/scale of the design, as bmi/direct)."""
    xi = np.asarray(xi, dtype=float)
    free = plant.free
    d = np.ones(len(free)) if scale is None else np.asarray(scale, dtype=float)
    lin = plant(xi)
    rho = spectral_radius(lin.A)
    if not np.isfinite(rho):
        return Fragility(relative_step, float("nan"), rho, float("nan"), float("nan"), [], rho)
    eps = relative_step * float(np.linalg.norm(xi[free] / d))
    mod, grad = modulus_gradients(lin.A, lin.dA)
    grad = grad * d  # in the units z
    norms = np.linalg.norm(grad, axis=1)
    bound = mod + eps * norms
    measured = []
    for i in np.argsort(-bound)[:modes]:
        if norms[i] == 0:
            continue
        moved = xi.copy()
        moved[free] += d * eps * grad[i] / norms[i]
        measured.append(spectral_radius(plant(moved).A))
    top = int(np.argmax(mod))
    return Fragility(relative_step, eps, rho, float(norms[top]), float(bound.max()), measured,
                     float(max([rho, *measured])))
