"""Simulators that check a design beyond its linearization (independent of the Poincaré code)."""

from bipedctl.sim.compliant import CompliantSimulator
from bipedctl.sim.rigid import RigidSimulator, SimulationResult

__all__ = ["CompliantSimulator", "RigidSimulator", "SimulationResult"]
