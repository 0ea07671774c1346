"""Periodic gait design and the orbit artifact."""

from __future__ import annotations

import hashlib
from pathlib import Path

from bipedctl.codegen import cache_dir
from bipedctl.config.gait import GaitSpec
from bipedctl.config.loader import load_spec
from bipedctl.gait.orbit import Orbit, PhaseOrbit

__all__ = ["Orbit", "PhaseOrbit", "cache_dir", "load_gait", "orbit_key"]


def load_gait(path: str | Path) -> GaitSpec:
    return load_spec(GaitSpec, path)


ORBIT_FORMAT = b"orbit-v3"  # bump when the gait transcription changes what an orbit is


def orbit_key(robot_path: Path, gait_path: Path) -> str:
    """Content hash of what an orbit is built from (the cache key)."""
    h = hashlib.sha256(ORBIT_FORMAT + Path(robot_path).read_bytes() + b"\0" + Path(gait_path).read_bytes())
    return h.hexdigest()[:16]
