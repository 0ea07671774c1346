"""Figures of merit of an orbit: the signals at its nodes, step length, period, speed, CMT,
peak torque, normal force and friction ratio."""

from __future__ import annotations

import numpy as np

from bipedctl.gait.orbit import Orbit
from bipedctl.model.robot import RobotModel


def node_signals(model: RobotModel, orbit: Orbit, stance: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u (nodes, actuators), q̈ (nodes, n) and the ground reaction force (nodes, 3) at the
    nodes of one stance phase of the orbit."""
    ph, n = orbit.phase(stance), model.n
    X = ph.nodes
    u = np.array([np.array(ph.law(X[:n, k])).ravel() for k in range(ph.steps + 1)])
    qdd = np.array([np.array(model.pinned(stance).forward_dynamics(X[:n, k], X[n:, k], u[k])).ravel()
                    for k in range(ph.steps + 1)])
    F = np.array([np.array(model.pinned(stance).grf(X[:n, k], X[n:, k], qdd[k])).ravel()
                  for k in range(ph.steps + 1)])
    return u, qdd, F


def gait_metrics(model: RobotModel, orbit: Orbit) -> dict:
    """Step length, period, speed, CMT, peak torque, normal force and friction ratio at
    the nodes of both steps (per step as well for a free gait)."""
    weight = model.weight
    n, act = model.n, model.index(model.actuators)
    per = {}
    for s in ("R", "L"):
        ph = orbit.phase(s)
        X = ph.nodes
        u, _, F = node_signals(model, orbit, s)
        power = np.abs(u * X[n:][act].T).sum(axis=1)
        landing = model.pinned(s).swing_foot(X[:n, -1], X[n:, -1])[0]
        per[s] = {"step_length": float(np.array(landing)[1, 0]), "step_duration": ph.T,
                  "work": float(np.trapezoid(power, dx=ph.h)), "peak_torque": float(np.abs(u).max()),
                  "min_normal_force": float(F[:, 2].min()),
                  "max_friction_ratio": float((np.hypot(F[:, 0], F[:, 1]) / F[:, 2]).max())}
    R, L = per["R"], per["L"]
    length, period = R["step_length"] + L["step_length"], R["step_duration"] + L["step_duration"]
    out = {"step_length": length / 2, "period": period, "step_duration": period / 2,
           "speed": length / period, "cmt": (R["work"] + L["work"]) / (weight * length),
           "peak_torque": max(R["peak_torque"], L["peak_torque"]),
           "min_normal_force": min(R["min_normal_force"], L["min_normal_force"]),
           "max_friction_ratio": max(R["max_friction_ratio"], L["max_friction_ratio"]),
           "symmetric": orbit.symmetric}
    if not orbit.symmetric:
        out["steps"] = per
    return out
