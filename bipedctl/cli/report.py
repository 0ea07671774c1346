"""``bipedctl report DIR``: rebuild an output folder's self-contained report.html."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from bipedctl.cli.common import console, write_page
from bipedctl.report.html import REPORTS


def report(folder: Annotated[Path, typer.Argument(help="An output folder of gait, analyze, design, "
                                                       "simulate, robustness or batch.")]) -> None:
    """Rebuild DIR/report.html from the folder's files (figures embedded, no network)."""
    if not folder.is_dir() or not any((folder / n).is_file() for n in REPORTS):
        typer.echo(f"error: {folder}: not an output folder (no {', '.join(REPORTS)})", err=True)
        raise typer.Exit(2)
    console.print(f"wrote {write_page(folder)}")
