"""A rate-gain schedule (beyond the paper's (17)-(18)): K_v lowered at the start of each phase.

Right after an impact the references move fastest (the default gait's stance knee
accelerates at −71 rad/s² there), so the rate error ė = q̇ − (dq_d/dθ) θ̇ carries the phase
error δθ as (d²q_d/dθ²) θ̇ δθ, and K_v turns it into torque: on the default H2 design this
term is 29,700 of the 33,000 N/rad by which the stance foot's normal force falls per radian
of phase error, and a post-impact state error of 0.015 unloads the foot (results/README.md,
session 29). The schedule scales K_v by

    g(σ) = g₀ + (1 − g₀) s(σ / f),   σ = (θ − θ_start) / (θ_end − θ_start),

s the C² ramp from 0 to 1 of bipedctl.control.stride. On the orbit the errors vanish, so
it stays invariant (Assumption 4); g depends on θ alone, which every subsystem measures, so
the law stays decentralized, and u stays linear in ξ.
"""

from __future__ import annotations

import numpy as np

from bipedctl.config.controller import RateGainSchedule
from bipedctl.control.stride import ramp


def rate_gain(sigma, schedule: RateGainSchedule | None, clip=np.clip):
    """g(σ) (numpy, or CasADi with a CasADi ``clip``); 1 without a schedule."""
    if schedule is None:
        return 1.0
    s, _ = ramp(sigma / schedule.fraction, clip)
    return schedule.start + (1 - schedule.start) * s
