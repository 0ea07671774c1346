"""Read a YAML file into a pydantic model, turning every failure into a ConfigError."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from bipedctl.config.errors import ConfigError

T = TypeVar("T", bound=BaseModel)

# bipedctl/configs: a link to the repository's configs/ in a checkout, package data in a wheel
CONFIG_ROOT = Path(__file__).resolve().parents[1] / "configs"


def config_path(kind: str, name: str) -> Path:
    """Path of a shipped spec, e.g. ``config_path("robots", "biped3d")``."""
    return CONFIG_ROOT / kind / f"{name}.yaml"


def _key_path(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def validate(model: type[T], data: object, file: str) -> T:
    """Validate already-parsed data; errors name the file and the key path."""
    try:
        obj = model.model_validate(data)
    except ValidationError as exc:
        found = [(_key_path(tuple(e["loc"])), "unknown key" if e["type"] == "extra_forbidden" else e["msg"])
                 for e in exc.errors()]
        raise ConfigError(file, *found[0], more=found[1:]) from None
    # Cross-field rules (tree structure, subsystem ownership) report their own key path.
    problems = obj.semantic_errors() if hasattr(obj, "semantic_errors") else []
    if problems:
        raise ConfigError(file, *problems[0], more=problems[1:])
    return obj


def read_yaml(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(str(path), "", "file not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(str(path), where, f"invalid YAML: {getattr(exc, 'problem', exc)}") from None
    if not isinstance(data, dict):
        raise ConfigError(str(path), "", "expected a mapping at the top level")
    return data


def load_spec(model: type[T], path: str | Path) -> T:
    """Load and validate one spec file."""
    return validate(model, read_yaml(path), str(path))


def spec_hash(path: str | Path) -> str:
    """Content hash recorded in reports and used as a cache key."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
