"""Stance switching for simulators whose touchdown takes time (compliant ground, MuJoCo).

The controller does not see an impact: it switches from the stance-s law to the other one
when the swing foot's normal force exceeds a fraction of the body weight, no sooner than
0.4 T after the last switch (the lifting foot's unloading is not a touchdown). A hip below
the limit is a fall; so are joint rates beyond ``RATE_FACTOR`` × the orbit's largest (a state
that has left the gait and is blowing up: caught before the integrator drowns in it, which
cost minutes of CVODES work per fall and read as "the integrator failed") and a step that
never ends (3 T). The Poincaré samples of these gaits are taken at mid left stance (θ_L at
the middle of its range): the touchdown is a fast transient, a poor place to sample.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from bipedctl.gait.orbit import Orbit
from bipedctl.model.robot import OTHER

HIP_TOO_LOW = "fell: hip too low"
NO_SWITCH = "fell: no stance switch within the time limit"
RATE_FACTOR = 4.0
DIVERGED = f"fell: joint rates beyond {RATE_FACTOR:g}× the orbit's (diverged)"
TIMED_OUT = "stopped: over the wall-clock limit"  # not a fall, but not a completed walk either


def deadline(time_limit: float | None) -> float:
    """The monotonic clock's reading at which a walk started now with ``time_limit`` seconds
    (None: no limit) stops; the rigid simulator checks it too, once per step."""
    return np.inf if time_limit is None else time.monotonic() + time_limit


def past(deadline_: float) -> bool:
    return time.monotonic() > deadline_


def rate_limit(orbit: Orbit) -> float:
    """``RATE_FACTOR`` × the largest |q̇_i| on the orbit (pinned coordinates)."""
    n = orbit.x_star.size // 2
    return RATE_FACTOR * float(max(np.abs(orbit.phase(s).nodes[n:]).max() for s in ("R", "L")))


@dataclass
class StanceSwitching:
    """The phase state of one walk: stance, time of the last switch, steps done."""

    step_time: float  # T of one step on the orbit
    switch_force: float  # [N]
    min_hip_height: float  # [m]
    theta_gain: np.ndarray  # c of θ_L = c·q
    theta_mid: float
    max_rate: float = np.inf  # [rad/s] a larger |q̇_i| is a fall (see rate_limit)
    stance: str = "R"
    t_switch: float = -np.inf  # the first switch is the touchdown at t = 0
    done: int = 0
    sampled: bool = True  # the current left stance has been sampled (none before the first)
    history: list[float] = field(default_factory=list)  # switch times
    deadline: float = np.inf  # monotonic clock [s] past which the walk stops (see deadline())

    @classmethod
    def for_orbit(cls, orbit: Orbit, weight: float, switch_fraction: float, min_hip_height: float):
        left = orbit.phase("L")
        return cls(orbit.T, switch_fraction * weight, min_hip_height, np.asarray(left.law.c, dtype=float),
                   float(np.mean(orbit.theta_range)), rate_limit(orbit))

    @property
    def swing_row(self) -> int:
        """The swing foot's row in the (right, left) normal forces."""
        return 1 if self.stance == "R" else 0

    def scan(self, times: np.ndarray, normal_forces: np.ndarray, hip_heights: np.ndarray,
             rates: np.ndarray | None = None) -> tuple[int, str | None]:
        """The first event among samples at ``times`` (normal forces (2, k): right, left;
        ``rates`` the largest |q̇_i| of each sample): (its index, "switch" or a fall reason),
        or (the last index, None). A fall wins over a switch at the same sample; a walk past
        its ``deadline`` stops at the last sample (TIMED_OUT)."""
        swing = normal_forces[self.swing_row]
        falls = []  # (first index, reason); a low hip is named first at a tie
        low = np.flatnonzero(hip_heights < self.min_hip_height)
        if low.size:
            falls.append((int(low[0]), HIP_TOO_LOW))
        fast = np.flatnonzero(rates > self.max_rate) if rates is not None else low[:0]
        if fast.size:
            falls.append((int(fast[0]), DIVERGED))
        ready = (times - self.t_switch > 0.4 * self.step_time) & (swing > self.switch_force)
        hit = np.flatnonzero(ready)
        first_fall = min(falls, key=lambda f: f[0], default=None)
        if first_fall and (not hit.size or first_fall[0] <= hit[0]):
            return first_fall
        if hit.size:
            return int(hit[0]), "switch"
        if times[-1] - max(self.t_switch, 0.0) > 3 * self.step_time:
            return len(times) - 1, NO_SWITCH
        if past(self.deadline):
            return len(times) - 1, TIMED_OUT
        return len(times) - 1, None

    def switch(self, t: float) -> str:
        """Change stance at time t; returns the new stance (a new left stance wants a sample)."""
        self.stance = OTHER[self.stance]
        self.t_switch, self.done = t, self.done + 1
        self.history.append(t)
        if self.stance == "L":
            self.sampled = False
        return self.stance

    def section_index(self, pinned_q: np.ndarray) -> int | None:
        """Index of the first column of q (n, k) at or past mid left stance, if one is due."""
        if self.sampled or self.stance != "L":
            return None
        past = np.flatnonzero(self.theta_gain @ pinned_q >= self.theta_mid)
        if not past.size:
            return None
        self.sampled = True
        return int(past[0])


@dataclass
class TouchdownWatch:
    """x⁻ of the current step: the pinned state where the swing foot last came down through
    its ground (extrapolated from the two samples above it), after ``min_interval`` from the
    last switch.

    The soft simulators start each phase at the rigid impact (45) of x⁻ (sim.law.switch_starts):
    x⁻ is the state the hybrid model's impact sees, and on rigid ground the two agree. By the
    stance switch, with half the weight on the new foot, the contact has already changed the
    rates and the trailing foot still bears the rest of the weight. From x* with the shipped
    H2 design, x₀ lies this far from the orbit's post-impact start (mean over steps 2–10),
    from x⁻ against from the switch state: MuJoCo 1 ms 0.33 / 1.51, near-rigid 0.14 / 0.60,
    4 ms 0.82 / 0.99, the compliant ground 0.80 / 0.59. From x* the first x₀ is the orbit's
    own start (results/README.md, session 32)."""

    min_interval: float  # [s] a foot coming down sooner after a switch is not a touchdown
    touchdown: np.ndarray | None = None
    t_switch: float = -np.inf
    _last: tuple[float, np.ndarray] | None = None  # (height, state) of the previous sample
    _before: tuple[float, np.ndarray] | None = None  # and of the one before it

    def see(self, t: float, height: float, x: np.ndarray) -> None:
        """One sample: time, the swing foot's height above its ground [m], the pinned state.
        At a crossing, x⁻ is extrapolated from the last two samples above the ground: the
        sample below it already carries the contact's first impulse (on MuJoCo 1 ms, taking
        it into a linear interpolation doubles the offset of x₀ from the orbit's start)."""
        x = np.array(x, dtype=float)
        if self._last is not None and t - self.t_switch > self.min_interval and self._last[0] >= 0 > height:
            h1, x1 = self._last
            h0, x0 = self._before if self._before is not None else self._last
            beta = h1 / (h0 - h1) if h0 > h1 else 0.0  # samples beyond the last one above
            self.touchdown = x1 + beta * (x1 - x0)
        self._before, self._last = self._last, (float(height), x)

    def switch(self, t: float, x: np.ndarray) -> np.ndarray:
        """At a stance switch at time t in state x: x⁻ (x itself if no touchdown was seen);
        the other foot's step begins."""
        pre = np.array(x, dtype=float) if self.touchdown is None else self.touchdown
        self.touchdown, self._last, self._before, self.t_switch = None, None, None, t
        return pre


def section_state(orbit: Orbit) -> np.ndarray:
    """The orbit's state at mid left stance (θ_L at the middle of its range)."""
    left = orbit.phase("L")
    th, mid = left.theta(), float(np.mean(orbit.theta_range))
    return np.array([np.interp(mid, th, row) for row in left.nodes])


class PhaseLog:
    """Per-phase trajectories (times, pinned states, world base translations) of a walk
    sampled on a fixed grid; a no-op unless ``keep``."""

    def __init__(self, keep: bool) -> None:
        self.keep = keep
        self.times: list[np.ndarray] = []
        self.states: list[np.ndarray] = []
        self.bases: list[np.ndarray] = []
        self.stances: list[str] = []
        self._t: list[float] = []
        self._x: list[np.ndarray] = []
        self._b: list[np.ndarray] = []

    def start(self, t: float, x: np.ndarray, base: np.ndarray) -> None:
        if self.keep:
            self._t, self._x, self._b = [t], [x], [base]

    def extend(self, times, states, bases) -> None:
        if self.keep:
            self._t.extend(times)
            self._x.extend(states)
            self._b.extend(bases)

    def close(self, stance: str, final: bool = False) -> None:
        """End the current phase (``final``: the one the run ended in, kept if it moved)."""
        if self.keep and (not final or len(self._t) > 1):
            self.times.append(np.array(self._t))
            self.states.append(np.array(self._x).T)
            self.bases.append(np.array(self._b).T)
            self.stances.append(stance)
