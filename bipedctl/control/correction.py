"""The post-impact correction of the output-zeroing law (beyond the paper's (17)-(18)).

A phase starts with the raw output errors e₀ = e(x₀) and rates ė₀ that the impact (or, on
soft ground, the stance switch) left. The paper's law tracks them at once, a torque spike
kp·H e₀ + kd·H ė₀ right where the friction cone is tightest. The correction subtracts

    e_c(θ) = (e₀ + (ė₀/θ̇₀)(θ − θ₀)) · b(σ),   σ = (θ − θ₀) / (f (θ_end − θ_start)),

from e, and its rate de_c/dθ · θ̇ from ė, so the corrected output and its rate start at zero
and the law takes over the whole error only after the fraction f of the phase. b is the
quintic 1 − 10σ³ + 15σ⁴ − 6σ⁵ on [0, 1] (1 before, 0 after; C² at both ends). On the orbit
e₀ = ė₀ = 0, so the correction vanishes and the orbit stays invariant for every ξ
(Assumption 4). Each subsystem corrects only its own errors, with θ₀, θ̇₀ it measures too,
so the law stays decentralized.
"""

from __future__ import annotations

import numpy as np


def blend(sigma, clip=np.clip):
    """(b(σ), b'(σ)) of the quintic blend, σ clipped to [0, 1] (``clip`` as np.clip, or a
    CasADi equivalent for symbolic σ)."""
    s = clip(sigma, 0.0, 1.0)
    return 1 - s**3 * (10 - 15 * s + 6 * s**2), -30 * s**2 * (1 - s) ** 2


def correction_span(fraction: float, theta_range: tuple[float, float]) -> float:
    """f (θ_end − θ_start): the signed width in θ over which the correction is blended out."""
    return fraction * (theta_range[1] - theta_range[0])


def offsets(e0, ed0, dtheta, theta_dot, theta_dot0, span: float, clip=np.clip):
    """(e_c, ė_c) at θ = θ₀ + dtheta, θ̇, for a phase that started with errors e₀, rates ė₀
    and θ̇₀: e_c = (e₀ + (ė₀/θ̇₀) dθ) b(dθ/span), ė_c = de_c/dθ · θ̇ (numpy or CasADi)."""
    b, db = blend(dtheta / span, clip)
    slope0 = ed0 / theta_dot0
    base = e0 + slope0 * dtheta
    return base * b, (slope0 * b + base * db / span) * theta_dot
