"""Resolve a study into the objects every command needs (the CLI's only glue)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import typer

from bipedctl.cli.common import console
from bipedctl.config.errors import ConfigError
from bipedctl.config.loader import spec_hash
from bipedctl.config.study import StudySpec, load_study
from bipedctl.control.guard import orbit_slack
from bipedctl.control.layout import ControllerLayout, load_controller
from bipedctl.gait import load_gait
from bipedctl.gait.orbit import Orbit
from bipedctl.gait.service import GaitFailed, obtain_orbit, refined_orbit
from bipedctl.model import build_model, load_robot
from bipedctl.model.robot import RobotModel
from bipedctl.poincare import PoincarePlant

RK4_REACH = 2.0  # the largest |hλ| a refinement aims at (RK4's real-axis limit is 2.785)
MAX_REFINE = 8  # beyond, the gains are out of the robot's scale (and Newton on the grid too slow)


@dataclass
class Study:
    spec: StudySpec
    paths: dict[str, Path]
    model: RobotModel
    layout: ControllerLayout

    @classmethod
    def open(cls, path: Path | None, controller: Path | None = None) -> Study:
        spec, root = load_study(path)
        paths = {"study": Path(path) if path else root / f"{spec.name}.yaml",
                 "robot": root / spec.robot, "gait": root / spec.gait,
                 "controller": Path(controller) if controller else root / spec.controller}
        model = build_model(load_robot(paths["robot"]))
        load_gait(paths["gait"])  # validate before any work
        ctrl = load_controller(paths["controller"])
        layout = ControllerLayout.build(model, ctrl, str(paths["controller"]))
        if spec.orbit:
            paths["orbit"] = root / spec.orbit
        return cls(spec, paths, model, layout)

    def with_law(self, **options) -> Study:
        """This study with other options of its law (ControllerLayout.with_options), ξ unchanged."""
        return replace(self, layout=self.layout.with_options(**options))

    def orbit(self, log=None) -> Orbit:
        """The study's orbit, on a grid fine enough for the controller's initial gains: when
        RK4 cannot follow their fastest closed-loop mode (|R(hλ)| > 1), the orbit is refined
        until |hλ| ≤ ``RK4_REACH`` (issue: high gains on a small robot)."""
        orbit = obtain_orbit(self.model, self.paths["robot"], self.paths["gait"],
                             self.paths.get("orbit"), log=log)
        self._check_guard(orbit)
        check = self.plant(orbit).grid_check(self.layout.xi0)
        if check["ok"]:
            return orbit
        factor = int(np.ceil(check["fastest"] / RK4_REACH))
        if factor > MAX_REFINE:  # gains far beyond the robot's scale: a typo or human-size gains
            kp, kd = self.layout.spec.kp, self.layout.spec.kd
            raise ConfigError(str(self.paths.get("controller", "controller")), "kp",
                              f"kp {kp:g} / kd {kd:g} make a closed-loop mode {check['fastest']:.3g}× faster "
                              f"than one RK4 step of the orbit can follow; the grid would need {factor}× "
                              f"more steps (at most {MAX_REFINE}×): lower the gains for this robot")
        if log:
            log(f"the gains' fastest mode needs |hλ| = {check['fastest']:.3g} (RK4 amplifies it "
                f"{check['amplification']:.3g}×): refining the orbit {factor}× finer")
        return refined_orbit(self.model, orbit, factor)

    def _check_guard(self, orbit: Orbit) -> None:
        """The contact guard must be inactive along the orbit, or the law would change it."""
        guard = self.layout.spec.contact_guard
        if guard is None:
            return
        slack, stance, where = orbit_slack(self.model, orbit, guard.normal_force, guard.friction)
        if slack <= 0:
            raise ConfigError(str(self.paths.get("controller", "controller")), "contact_guard",
                              f"the orbit itself breaks the guard's contact conditions (by {-slack:.3g} "
                              f"m g in stance {stance} at {where:.0%} of its θ range): lower normal_force "
                              "or raise friction")

    def orbit_or_exit(self) -> Orbit:
        """The orbit, or a clear message and exit status 1 when the gait cannot be designed."""
        try:
            return self.orbit(log=console.log)
        except GaitFailed as exc:
            console.print(f"[red]gait failed:[/] {exc}")
            raise typer.Exit(1) from None

    def plant(self, orbit: Orbit, layout: ControllerLayout | None = None) -> PoincarePlant:
        """The return map's linearizations with the study's H2 output (one per orbit);
        ``layout``: another law than the study's (e.g. with other law options), not cached."""
        if layout is not None:
            return self._build_plant(orbit, layout)
        if getattr(self, "_plant", (None, None))[0] is not orbit:
            self._plant = (orbit, self._build_plant(orbit, self.layout))
        return self._plant[1]

    def _build_plant(self, orbit: Orbit, layout: ControllerLayout, term=None) -> PoincarePlant:
        """The study's plant, or (``term``, an H2Term) that term's channels → output on the
        same law and orbit (white d[k], no start columns)."""
        own = term is None
        output = self.spec.output if own else term.output
        margins = output == "contact_margins"
        slow = self.spec.persistent_disturbance if own else None
        plant = PoincarePlant(self.model, orbit, layout, output="state" if margins else output,
                              disturbances=self.spec.disturbance_channels if own else term.disturbance_channels,
                              persistent=(slow.weight, slow.correlation) if slow else (0.0, 0.0),
                              start_weight=(self.spec.start_perturbation or 0.0) if own else 0.0)
        if margins:  # the rows at the study's starting ξ (see margin_output)
            from bipedctl.gait import load_gait
            from bipedctl.poincare.margins import margin_output

            friction = load_gait(self.paths["gait"]).friction
            plant.use_output(margin_output(plant, self.layout.xi0, friction), "contact_margins")
        return plant

    def model_strides(self, orbit: Orbit) -> list:
        """A stride-map evaluator (process pool) per design model; close each after use."""
        from bipedctl.config.contact import ContactSpec, MujocoContactSpec
        from bipedctl.sim.strides import ParallelStrides

        spec = {"compliant": ContactSpec, "mujoco": MujocoContactSpec}
        return [ParallelStrides(self.design_robot(m), orbit, self.layout,
                                spec[m.model].model_validate(m.contact) if m.model in spec else None,
                                law_model=self.model)
                for m in self.spec.design_models]

    def design_robot(self, m) -> RobotModel:
        """The robot design model ``m`` walks: the study's, or a sample of it with perturbed
        inertial data (``mass_error``, ``seed``)."""
        if not m.mass_error:
            return self.model
        from bipedctl.model.mismatch import perturbed_robot

        return build_model(perturbed_robot(self.model.spec, m.mass_error, np.random.default_rng(m.seed)))

    def fd_directions(self, m, rigid: PoincarePlant) -> np.ndarray | None:
        """The finite-difference axes of design model ``m`` (its ``fd_axes``): the section's
        physical axes (``fd_step`` in rad, rates over √(L/g); the rigid map's default) or the
        balanced chart's (None; the soft models' default: their steps were chosen against
        its scale)."""
        from bipedctl.model.legs import RobotScale

        if (m.fd_axes or ("physical" if m.model == "rigid" else "balanced")) == "balanced":
            return None
        return rigid.physical_directions(RobotScale.of(self.model.spec).time)

    def design_plant(self, orbit: Orbit, kind: str = "exp"):
        """The plant the BMI designs on, and what to close afterwards: the rigid return map,
        stacked with the measured stride maps of ``design_models`` when the stage's
        ``across_models`` is set; for H2 with ``h2.matched_channels``, the rigid map with the
        models' touchdown mismatches as channels (re-measured between rounds)."""
        rigid = self.plant(orbit)
        if kind == "h2" and self.spec.h2_terms:
            from bipedctl.bmi.plants import StackedPlant

            terms = self.spec.h2_terms
            plants = [rigid] + [self._build_plant(orbit, self.layout, t) for t in terms]
            names = [f"{self.spec.disturbance_channels}→{self.spec.output}",
                     *(f"{t.disturbance_channels}→{t.output}" for t in terms)]
            return StackedPlant(plants, names, [1.0, *(t.weight for t in terms)]), []
        if kind == "h2" and self.spec.h2.matched_channels:
            from bipedctl.poincare.measured import MatchedChannels

            n_s = rigid.balanced_chart()[0].shape[1]
            return MatchedChannels(rigid, np.zeros((n_s, 0))), self.model_strides(orbit)
        if not (self.spec.exp if kind == "exp" else self.spec.h2).across_models:
            return rigid, []
        from bipedctl.bmi.plants import StackedPlant
        from bipedctl.poincare.measured import MeasuredPlant

        rigid.balanced_chart()  # fixes the balanced chart every model shares
        pools = self.model_strides(orbit)
        plants = [rigid] + [MeasuredPlant(rigid, pool, step=m.fd_step, modes=m.modes, newton=m.newton,
                                          directions=self.fd_directions(m, rigid), secant=m.secant)
                            for m, pool in zip(self.spec.design_models, pools, strict=True)]
        return StackedPlant(plants, ["rigid", *(m.name for m in self.spec.design_models)]), pools

    def hashes(self) -> dict[str, str]:
        return {k: spec_hash(p) for k, p in self.paths.items() if p.suffix == ".yaml"}
