"""Entry point of the ``bipedctl`` command."""

from __future__ import annotations

import typer

from bipedctl import __version__
from bipedctl.cli import design, robot
from bipedctl.cli.analyze import analyze
from bipedctl.cli.batch import batch
from bipedctl.cli.gait import gait
from bipedctl.cli.report import report
from bipedctl.cli.robustness import robustness
from bipedctl.cli.schema import schema
from bipedctl.cli.simulate import simulate

app = typer.Typer(
    help="Design robust decentralized feedback controllers for bipedal walking "
    "(iterative BMI, Akbari Hamed & Gregg).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
app.add_typer(robot.app, name="robot")
app.add_typer(design.app, name="design")
app.command()(gait)
app.command()(analyze)
app.command()(simulate)
app.command()(batch)
app.command()(robustness)
app.command()(schema)
app.command()(report)


@app.command()
def version() -> None:
    """Print the version."""
    typer.echo(__version__)


if __name__ == "__main__":
    app()
