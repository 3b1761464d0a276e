"""The typer application: the root options and one command per module of :mod:`vibrobox.cli`."""

from __future__ import annotations

from typing import Annotated

import typer

from vibrobox._version import __version__
from vibrobox.cli.bench import bench
from vibrobox.cli.common import OUT, Command, Group, unwrap
from vibrobox.cli.config import config
from vibrobox.cli.movie import movie
from vibrobox.cli.plot import plot
from vibrobox.cli.reproduce import reproduce
from vibrobox.cli.run import run
from vibrobox.cli.sweep import sweep

__all__ = ["app", "main"]

app = typer.Typer(
    name="vibrobox",
    cls=Group,
    help="Event-driven simulation of inelastic hard disks in a box shaken by a piston.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)


def _version_callback(value: bool) -> None:
    if value:
        OUT.print(f"vibrobox {__version__}")
        raise typer.Exit(0)


def _root(
    version: Annotated[
        bool,
        typer.Option("--version", help="Print the version and exit.", callback=_version_callback,
                     is_eager=True),
    ] = False,
) -> None:
    """Event-driven simulation of inelastic hard disks in a box shaken by a piston."""


app.callback()(_root)
for _command in (run, config, movie, plot, bench, sweep, reproduce):
    app.command(cls=Command, help=unwrap(_command.__doc__))(_command)


def main() -> None:
    """Entry point of the ``vibrobox`` script."""
    app()
