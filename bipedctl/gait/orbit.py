"""The orbit artifact: what later stages reload instead of redoing the gait."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bipedctl.gait.flow import FeedforwardLaw


@dataclass(frozen=True)
class PhaseOrbit:
    """One stance phase of O on the production RK4 grid: nodes x_k = x*(k h), h = T/N."""

    stance: str
    nodes: np.ndarray  # (2n, N+1)
    T: float
    law: FeedforwardLaw

    @property
    def steps(self) -> int:
        return self.nodes.shape[1] - 1

    @property
    def h(self) -> float:
        return self.T / self.steps

    def theta(self) -> np.ndarray:
        n = len(self.law.c)
        return self.law.c @ self.nodes[:n]


@dataclass
class StepSolution:
    """One stance phase of a solved gait on the production RK4 grid."""

    stance: str
    nodes: np.ndarray  # (2n, N+1)
    T: float
    alpha: np.ndarray  # u*(θ) Bézier coefficients
    c: np.ndarray  # θ = c·q in this stance
    theta_range: tuple[float, float]

    @property
    def law(self) -> FeedforwardLaw:
        return FeedforwardLaw(self.alpha, self.c, self.theta_range)


@dataclass(frozen=True)
class LeftStep:
    """The left step of a free (non-mirrored) gait."""

    nodes: np.ndarray  # (2n, N+1), starting at Δ_RL(x*)
    T: float
    alpha: np.ndarray
    c: np.ndarray
    theta_range: tuple[float, float]


@dataclass
class Orbit:
    """A period-one orbit: the right step and, for a symmetric gait, the left one as its
    mirror image, else the left step stored as its own (``left``)."""

    robot: str
    nodes: np.ndarray  # right stance (2n, N+1); nodes[:, -1] = x* on S_{R→L}
    T: float
    alpha: np.ndarray  # u*(θ) Bézier coefficients, right stance
    c: np.ndarray  # θ = c·q, right stance
    theta_range: tuple[float, float]
    mirror: np.ndarray  # S (n×n), q_left = S q_right
    actuator_mirror: np.ndarray  # (m×m)
    hashes: dict[str, str] = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    left: LeftStep | None = None

    @property
    def symmetric(self) -> bool:
        return self.left is None

    @property
    def x_star(self) -> np.ndarray:
        """The fixed point on S_{R→L}: the pre-impact state at the end of right stance."""
        return self.nodes[:, -1].copy()

    def phase(self, stance: str) -> PhaseOrbit:
        if stance == "R":
            return PhaseOrbit("R", self.nodes, self.T,
                              FeedforwardLaw(self.alpha, self.c, self.theta_range))
        if self.left is not None:
            lf = self.left
            return PhaseOrbit("L", lf.nodes, lf.T, FeedforwardLaw(lf.alpha, lf.c, lf.theta_range))
        S2 = np.kron(np.eye(2), self.mirror)
        return PhaseOrbit("L", S2 @ self.nodes, self.T,
                          FeedforwardLaw(self.actuator_mirror @ self.alpha, self.c @ self.mirror,
                                         self.theta_range))

    def save(self, path: Path) -> None:
        meta = {"robot": self.robot, "T": self.T, "theta_range": list(self.theta_range),
                "hashes": self.hashes, "metrics": self.metrics}
        extra = {}
        if self.left is not None:
            meta |= {"left_T": self.left.T, "left_theta_range": list(self.left.theta_range)}
            extra = {"left_nodes": self.left.nodes, "left_alpha": self.left.alpha, "left_c": self.left.c}
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp.npz")
        np.savez(tmp, nodes=self.nodes, alpha=self.alpha, c=self.c, mirror=self.mirror,
                 actuator_mirror=self.actuator_mirror, meta=json.dumps(meta), **extra)
        tmp.replace(path)

    @classmethod
    def load(cls, path: Path) -> Orbit:
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            left = None
            if "left_nodes" in z:
                left = LeftStep(z["left_nodes"], float(meta["left_T"]), z["left_alpha"], z["left_c"],
                                tuple(meta["left_theta_range"]))
            return cls(meta["robot"], z["nodes"], float(meta["T"]), z["alpha"], z["c"],
                       tuple(meta["theta_range"]), z["mirror"], z["actuator_mirror"],
                       meta["hashes"], meta["metrics"], left)
