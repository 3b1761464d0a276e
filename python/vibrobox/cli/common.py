"""What the commands share: exit codes, the consoles, ``--set`` parsing, failing with a
message, and the options that say where sweep points run."""

from __future__ import annotations

from typing import Annotated, Any

import typer
from rich.console import Console
from rich.text import Text

from vibrobox._compat import tomllib
from vibrobox.errors import ConfigError

__all__ = ["ERR", "EXIT_ENGINE", "EXIT_INTERRUPTED", "EXIT_USAGE", "OUT", "SchedulerOption",
           "WorkersOption", "fail", "hms", "overrides", "parse_set"]

EXIT_ENGINE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

#: Messages, progress bars and errors go to stderr; results to stdout.
ERR = Console(stderr=True, highlight=False)
OUT = Console(highlight=False)


def parse_set(item: str) -> tuple[str, Any]:
    """Parse one ``--set section.key=value``; the value is read as a TOML value.

    ``system.layers=3`` gives the integer 3, ``run.sample_interval=1e-3`` a float,
    ``output.snapshots=4``, ``collisions.law="constant"`` a string, and a bare word that is not a
    TOML value (``collisions.law=constant``) is taken as a string.

    Raises:
        ConfigError: no ``=``, or an empty key or value.
    """
    key, sep, raw = item.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key:
        message = f"--set {item!r}: expected section.key=value, e.g. system.layers=3"
        raise ConfigError(message, [(key, message)])
    if not raw:
        message = f"--set {item!r}: no value after '='"
        raise ConfigError(message, [(key, message)])
    try:
        value = tomllib.loads(f"value = {raw}")["value"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def overrides(items: list[str]) -> dict[str, Any]:
    """``--set`` items as a dict of dotted keys."""
    return dict(parse_set(item) for item in items)


def fail(message: str, code: int) -> typer.Exit:
    """Print ``error: message`` and return the Exit to raise."""
    # soft_wrap: long messages stay on one line in logs, where they can be searched.
    ERR.print(Text("error: ", style="bold red") + Text(message), soft_wrap=True)
    return typer.Exit(code)


#: Where the points of `sweep` and `reproduce` run.
SchedulerOption = Annotated[
    str | None,
    typer.Option("--scheduler", help="Address of a running dask scheduler (tcp://host:port) or "
                                     "its scheduler file; default: a LocalCluster on this "
                                     "machine.", show_default=False),
]
WorkersOption = Annotated[
    int | None,
    typer.Option("--workers", "-w", min=1, help="LocalCluster worker processes (default: one "
                                                "per core).", show_default=False),
]


def hms(seconds: float) -> str:
    """``H:MM:SS``."""
    seconds = round(seconds)
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"
