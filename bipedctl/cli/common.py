"""Shared CLI plumbing: bad input → one clear line and exit 2, atomic writes."""

from __future__ import annotations

import functools
import json
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.markup import escape

from bipedctl.config.errors import ConfigError
from bipedctl.poincare.stride import FlowDiverged

console = Console()
err_console = Console(stderr=True)


def handles_bad_input(func):
    """Run a command; a ConfigError prints ``error: file: key: message`` (a line per problem)
    and exits 2; a diverged production map (FlowDiverged) prints what diverged and exits 1."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except ConfigError as exc:
            for line in str(exc).splitlines():  # every problem of the file, one line each
                err_console.print(f"[bold red]error:[/] {escape(line)}", highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None
        except FlowDiverged as exc:  # a numerical failure is not bad input: exit 1, no traceback
            err_console.print(f"[bold red]numerical failure:[/] {escape(str(exc))}", highlight=False, soft_wrap=True)
            raise typer.Exit(1) from None

    return wrapper


def write_atomic(path: Path, text: str | bytes) -> None:
    """Write through a temporary file in the same folder, then rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "wb") as fh:
        fh.write(text.encode() if isinstance(text, str) else text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def write_json(path: Path, data: Any) -> None:
    """Strict JSON (RFC 8259 has no NaN or Infinity): a non-finite number becomes null."""
    text = json.dumps(_finite(json.loads(json.dumps(data, default=_jsonable))), indent=2, allow_nan=False)
    write_atomic(path, text + "\n")


def _finite(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj


def _jsonable(obj):
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serializable: {type(obj)}")


def is_terminal() -> bool:
    return sys.stdout.isatty()


def write_page(out: Path) -> Path:
    """``out/report.html``: the folder's self-contained page (figures, summary, inputs)."""
    from bipedctl.report.html import report_page

    write_atomic(out / "report.html", report_page(out))
    return out / "report.html"
