"""Shipped specs as dictionaries to edit and write elsewhere in a test."""

import yaml

from bipedctl.config.loader import config_path


def study_spec(name: str) -> dict:
    """The shipped study ``name`` with its file references made absolute."""
    src = config_path("studies", name)
    spec = yaml.safe_load(src.read_text())
    for key in ("robot", "gait", "controller", "orbit"):
        if key in spec:
            spec[key] = str((src.parent / spec[key]).resolve())
    return spec
