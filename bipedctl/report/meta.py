"""Provenance recorded in every report."""

from __future__ import annotations

import platform
import sys
from importlib.metadata import version

import casadi
import numpy
import scipy

from bipedctl import __version__


def provenance(inputs: dict[str, str]) -> dict:
    return {"bipedctl": __version__, "python": platform.python_version(),
            "command": ["bipedctl", *sys.argv[1:]],
            "packages": {"casadi": casadi.__version__, "numpy": numpy.__version__,
                         "scipy": scipy.__version__, "pydantic": version("pydantic")},
            "inputs": inputs}
