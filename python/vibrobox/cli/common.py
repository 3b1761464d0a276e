"""What the commands share: exit codes, the consoles, ``--set`` parsing, failing with a
message, and the options that say where sweep points run."""

from __future__ import annotations

import inspect
from enum import Enum
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.text import Text
from typer.core import TyperArgument, TyperCommand, TyperGroup, TyperOption

from vibrobox._compat import tomllib
from vibrobox.errors import ConfigError

__all__ = ["ERR", "EXIT_ENGINE", "EXIT_INTERRUPTED", "EXIT_USAGE", "OUT", "Command", "Group",
           "ExecutorOption", "SchedulerOption", "SetOption", "WorkersOption",
           "WritePointsOption", "fail", "hms", "overrides", "parse_set", "unwrap"]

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


#: ``--set KEY=VALUE``, repeatable: overrides of config keys (``run`` and ``config``).
SetOption = Annotated[
    list[str] | None,
    typer.Option("--set", "-s", metavar="KEY=VALUE",
                 help="Override a config key: section.key=value (the value is read as TOML; a "
                      "bare word is a string). Repeatable.", show_default=False),
]

#: Where the points of `sweep` and `reproduce` run.
SchedulerOption = Annotated[
    str | None,
    typer.Option("--scheduler", help="Address of a running dask scheduler (tcp://host:port) or "
                                     "its scheduler file: the points run on its cluster; "
                                     "default: this machine.", show_default=False),
]
WorkersOption = Annotated[
    int | None,
    typer.Option("--workers", "-w", min=1, help="Worker processes of the process pool or the "
                                                "LocalCluster (default: one per core).",
                 show_default=False),
]


class Executor(str, Enum):
    """The executors of ``vibrobox sweep`` (:mod:`vibrobox.sweep.executor`)."""

    auto = "auto"
    inline = "inline"
    processes = "processes"
    dask = "dask"


class WritePoints(str, Enum):
    """Who writes a sweep point's directory."""

    auto = "auto"
    worker = "worker"
    client = "client"


ExecutorOption = Annotated[
    Executor,
    typer.Option("--executor", "-e", help="Where the points run: inline (in this process, one "
                                          "after another), processes (a pool of worker "
                                          "processes on this machine), dask (a LocalCluster, "
                                          "or the --scheduler's cluster), auto (inline for one "
                                          "point or a tiny sweep, dask with --scheduler, else "
                                          "processes).", case_sensitive=False),
]
WritePointsOption = Annotated[
    WritePoints,
    typer.Option("--write-points", help="Who writes each point's directory: worker (the "
                                        "worker that ran it), client (the results travel back "
                                        "to this process: dask workers without a shared file "
                                        "system), auto (worker, unless the dask workers do "
                                        "not see DIR).", case_sensitive=False),
]


def hms(seconds: float) -> str:
    """``H:MM:SS``."""
    seconds = round(seconds)
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


def unwrap(doc: str | None) -> str:
    """A docstring as help text: each paragraph on one line (typer keeps the line breaks of
    every paragraph but the first, so the help would break mid-sentence), paragraphs apart."""
    paragraphs = inspect.cleandoc(doc or "").split("\n\n")
    return "\n\n".join(" ".join(line.strip() for line in p.splitlines()) for p in paragraphs)


def _plain(params: list[Any]) -> list[Any]:
    """Flags show no value type (typer writes ``--quiet <bool>``); arguments show their name in
    capitals (``SWEEP_FILE``, ``TARGETS...``)."""
    for p in params:
        if isinstance(p, TyperOption) and p.is_flag and p.metavar is None:
            p.metavar = ""
        elif isinstance(p, TyperArgument) and p.metavar is None and p.name:
            p.metavar = p.name.upper() + ("..." if p.nargs != 1 else "")
    return params


def _usage(params: list[Any], options_metavar: str | None) -> list[str]:
    """The usage line: ``[OPTIONS] SWEEP_FILE``, optional arguments in brackets (typer writes
    required ones in braces, ``{sweep_file}``)."""
    pieces = [options_metavar] if options_metavar else []
    for p in params:
        if isinstance(p, TyperArgument):
            name = p.metavar or (p.name or "").upper()
            pieces.append(name if p.required else f"[{name}]")
    return pieces


class Command(TyperCommand):
    """A command whose help shows plain flags and capitalised arguments (see :func:`_plain`)."""

    def get_params(self, ctx: Any) -> list[Any]:
        return _plain(super().get_params(ctx))

    def collect_usage_pieces(self, ctx: Any) -> list[str]:
        return _usage(self.get_params(ctx), self.options_metavar)


class Group(TyperGroup):
    """The root group, with the same help conventions as :class:`Command`."""

    def get_params(self, ctx: Any) -> list[Any]:
        return _plain(super().get_params(ctx))
