"""What a walk's summary reports (``simulate``'s summary.json, the robustness cells, batches)."""

from __future__ import annotations

import numpy as np

from bipedctl.model.robot import RobotModel
from bipedctl.sim.rigid import SimulationResult


def monte_carlo_summary(trials: list[dict]) -> dict:
    """Fall rate, mean steps and the COM-velocity deviation over all trials (a fallen trial
    counts with the strides it completed)."""
    return {"fall_rate": float(np.mean([t["fell"] for t in trials])),
            "mean_steps": float(np.mean([t["steps"] for t in trials])),
            "mean_com_velocity_deviation": float(np.mean([t["mean_com_velocity_deviation"] for t in trials])),
            "max_com_velocity_deviation": float(np.max([t["max_com_velocity_deviation"] for t in trials]))}


def walk_summary(model: RobotModel, r: SimulationResult) -> dict:
    """summary.json's entry of one walk: steps, fall, distance and COM-velocity deviation per
    stride, decay rate, the torso angles over the last 10 strides, contact figures."""
    out = {"steps_completed": r.steps, "fell": r.fell, "reason": r.reason,
           "distance_per_stride": r.distances, "decay_rate": r.decay_rate(),
           "com_velocity_deviation": {"per_stride": r.com_velocity_deviation,
                                      "mean": float(r.com_velocity_deviation.mean()),
                                      "max": float(r.com_velocity_deviation.max())}}
    tail = r.samples[-10:]  # last 20 steps = last 10 strides
    for angle, k in model.torso_angles().items():
        vals = tail[:, k]
        out[angle] = {"mean": float(vals.mean()), "max_abs": float(np.abs(vals).max())}
    if "stride_change" in r.extras:  # compliant ground
        change = r.extras["stride_change"]
        d = change[change > 1e-12]
        rate = float(np.exp(np.polyfit(np.arange(len(d)), np.log(d), 1)[0])) if len(d) >= 3 else float("nan")
        out["contact"] = {"max_penetration_mm": 1e3 * r.extras["max_penetration"],
                          "stride_change": change, "stride_change_decay_rate": rate}
    return out
