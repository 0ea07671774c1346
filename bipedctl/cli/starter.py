"""Starter files beside an imported robot: a gait, a controller and a study scaled from the
shipped 3D biped's to the robot's leg length L, weight m g and time √(L/g)."""

from __future__ import annotations

import numpy as np

from bipedctl.config.controller import ControllerSpec
from bipedctl.config.gait import GaitSpec
from bipedctl.config.loader import config_path, load_spec
from bipedctl.config.robot import RobotSpec
from bipedctl.gait.scales import GaitScale
from bipedctl.model import build_model, load_robot
from bipedctl.model.legs import leg


def _human() -> RobotSpec:
    return load_robot(config_path("robots", "biped3d"))


def _reference() -> tuple[RobotSpec, GaitScale, GaitSpec, ControllerSpec]:
    spec = _human()
    human = GaitScale.of(build_model(spec))
    return (spec, human, human.resolved(load_spec(GaitSpec, config_path("gaits", "biped3d-0.6-soft-landing"))),
            load_spec(ControllerSpec, config_path("controllers", "biped3d")))


def starter_files(spec: RobotSpec) -> dict[str, dict]:
    """{"gait": …, "controller": …, "study": …}: the shipped soft-landing gait and the default
    controller at the same Froude number, step length / L, torques / (m g L) and times / √(L/g)."""
    human, ref, gait, ctrl = _reference()
    sc = GaitScale.of(build_model(spec))
    length, torque, time = sc.leg_length / ref.leg_length, (sc.weight * sc.leg_length) / (
        ref.weight * ref.leg_length), sc.time / ref.time
    speed = length / time  # the same Froude number v²/(g L)
    hip, hip_ref = (abs(float(leg(s, "right").hip[0])) for s in (spec, human))
    three_d = len(spec.base.translation) == 3
    g = {"robot": "robot.yaml", "speed": gait.speed * speed, "step_length": gait.length * length,
         "friction": gait.friction, "clearance": gait.clearance * length,
         "torque_limit": gait.torque_limit * torque, "intervals": gait.intervals, "substeps": gait.substeps,
         "expand": gait.expand, "objective": gait.objective, "landing_velocity": gait.landing_velocity * speed,
         "landing_acceleration": gait.landing_acceleration / time**2}
    if three_d:
        g["step_width"] = gait.step_width * hip / hip_ref  # the feet as far inside the hips
    c = {"family": "output_pd", "kp": ctrl.kp * torque, "kd": ctrl.kd * torque * time,
         "reference_extension": ctrl.reference_extension,  # past the step's end: scale-free
         "subsystems": {name: {"free": ["H"]} for name in spec.subsystems}}
    study = {"name": spec.name, "robot": "robot.yaml", "gait": "gait.yaml", "controller": "controller.yaml",
             "exp": {"w": 5.0, "max_iter": 20, "target_rho": 0.7}, "h2": {"w": 0.1, "max_iter": 8, "method": "bfgs"}}
    return {"gait": {k: _round(v) for k, v in g.items()}, "controller": {k: _round(v) for k, v in c.items()},
            "study": study}


def _round(v):
    return float(f"{v:.6g}") if isinstance(v, float | np.floating) else v
