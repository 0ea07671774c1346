"""The stride map of a simulator over a pool of processes: ξ, [x⁻] ↦ [the next touchdown
state, or None where the robot fell]: MuJoCo, compliant ground, or the adaptive rigid
simulator (``contact`` None; its map measured at the walk's scale, see DesignModel). The
columns of a finite-difference Jacobian are independent strides, so they run in parallel;
each process holds its own simulator and rebuilds it only when ξ changes."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np

from bipedctl.config.contact import ContactSpec, MujocoContactSpec
from bipedctl.control.layout import ControllerLayout
from bipedctl.gait.orbit import Orbit
from bipedctl.model.robot import RobotModel

_WORKER: dict = {}


def _stride_function(model, orbit, layout, contact, law_model, xi):
    """x ↦ next touchdown or None, for the contact spec's simulator at ξ (None: rigid), the
    law built on ``law_model`` (None: ``model`` itself)."""
    if contact is None:
        from bipedctl.sim.rigid import RigidSimulator

        # compiled: a measured Jacobian is 35 strides at one ξ (3D), worth the 6 s build
        return RigidSimulator(model, orbit, layout, np.asarray(xi, dtype=float), compile=True,
                              law_model=law_model).next_touchdown
    if isinstance(contact, MujocoContactSpec):
        from bipedctl.sim.mujoco_sim import Fell, MujocoSimulator, MujocoStrideMap

        stride_map = MujocoStrideMap(MujocoSimulator(model, orbit, layout, xi, contact, law_model=law_model))

        def stride(x):
            try:
                return stride_map.stride(x)
            except Fell:
                return None
        return stride
    from bipedctl.sim.compliant import CompliantSimulator

    return CompliantSimulator(model, orbit, layout, np.asarray(xi, dtype=float), contact,
                              law_model=law_model).next_touchdown


def _init_worker(model, orbit, layout, contact, law_model) -> None:
    _WORKER.update(args=(model, orbit, layout, contact, law_model), key=None, stride=None)


def _worker_strides(args) -> list[np.ndarray | None]:
    xi, states = args
    key = np.asarray(xi).tobytes()
    if _WORKER["key"] != key:  # a new controller: rebuild the simulator's laws
        _WORKER.update(key=key, stride=_stride_function(*_WORKER["args"], xi))
    return [_WORKER["stride"](x) for x in states]


class ParallelStrides:
    """ξ, [x] ↦ [P_j(x) or None (fell)] of the MuJoCo, compliant or (``contact`` None)
    rigid closed loop, by the type of ``contact``, over ``workers`` processes; ``law_model``
    is the robot the law is built on where ``model`` is another (a perturbed sample robot)."""

    def __init__(self, model: RobotModel, orbit: Orbit, layout: ControllerLayout,
                 contact: MujocoContactSpec | ContactSpec | None, workers: int = 2,
                 law_model: RobotModel | None = None) -> None:
        if isinstance(contact, MujocoContactSpec):
            from bipedctl.sim.mujoco_sim import import_mujoco

            import_mujoco()  # a clear message here rather than in a worker
        self.workers = workers
        self.pool = ProcessPoolExecutor(workers, initializer=_init_worker,
                                        initargs=(model, orbit, layout, contact, law_model))

    def __call__(self, xi: np.ndarray, states: list[np.ndarray]) -> list[np.ndarray | None]:
        chunks = [states[k:: self.workers] for k in range(self.workers)]
        parts = list(self.pool.map(_worker_strides, [(xi, c) for c in chunks]))
        out: list = [None] * len(states)
        for k, part in enumerate(parts):
            out[k:: self.workers] = part
        return out

    def close(self) -> None:
        self.pool.shutdown(cancel_futures=True)
