"""The ``vibrobox`` command line.

``vibrobox run [CONFIG.toml] --out DIR [--set section.key=value ...]`` runs one simulation and
writes its results into DIR; ``vibrobox bench`` times the engine. Exit codes: 0 success, 1 engine
failure, 2 invalid config or command line (or an output directory that would be overwritten),
130 interrupted by Ctrl-C (partial results are still written).
"""

from __future__ import annotations

import json
import sys
import traceback
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    Progress,
    ProgressColumn,
    Task,
    TextColumn,
    TimeRemainingColumn,
)
from rich.table import Table
from rich.text import Text

from vibrobox._compat import tomllib
from vibrobox._version import __version__
from vibrobox.config import Config
from vibrobox.errors import ConfigError, EngineError, OutputExistsError

__all__ = ["app", "main", "parse_set"]

EXIT_ENGINE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

app = typer.Typer(
    name="vibrobox",
    help="Event-driven simulation of inelastic hard disks in a box shaken by a piston.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)

_err = Console(stderr=True, highlight=False)
_out = Console(highlight=False)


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


def _overrides(items: list[str]) -> dict[str, Any]:
    return dict(parse_set(item) for item in items)


def _fail(message: str, code: int) -> typer.Exit:
    # soft_wrap: long messages stay on one line in logs, where they can be searched.
    _err.print(Text("error: ", style="bold red") + Text(message), soft_wrap=True)
    return typer.Exit(code)


class _RateColumn(ProgressColumn):
    """Engine events per wall-clock second."""

    def render(self, task: Task) -> Text:
        rate = task.fields.get("events_per_second", 0.0)
        return Text(f"{rate / 1e6:6.2f} M events/s", style="cyan")


class _SimTimeColumn(ProgressColumn):
    """Simulated time, done and total."""

    def render(self, task: Task) -> Text:
        total = task.total or 0.0
        return Text(f"t = {task.completed:.4g} / {total:.4g} s", style="green")


def _version_callback(value: bool) -> None:
    if value:
        _out.print(f"vibrobox {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", help="Print the version and exit.", callback=_version_callback,
                     is_eager=True),
    ] = False,
) -> None:
    """Event-driven simulation of inelastic hard disks in a box shaken by a piston."""


def _summary_table(summary: dict[str, Any]) -> Table:
    table = Table(title="summary", show_header=True, header_style="bold")
    table.add_column("observable")
    table.add_column("mean", justify="right")
    table.add_column("std. error", justify="right")
    for key, unit in (
        ("lid_pressure", "N/m"), ("lid_collision_rate", "1/s"), ("lid_impulse", "kg m/s"),
        ("piston_pressure", "N/m"), ("piston_collision_rate", "1/s"),
        ("piston_impulse", "kg m/s"), ("temperature", "J"), ("rotational_temperature", "J"),
        ("power_injected", "W"), ("power_dissipated", "W"), ("virial_pressure", "N/m"),
    ):
        if key in summary:
            err = summary.get(f"{key}_err")
            table.add_row(escape(f"{key} [{unit}]"), f"{summary[key]:.5g}",
                          f"{err:.2g}" if isinstance(err, (int, float)) else "")
    for key in ("particles", "collisions", "pair_collisions", "tc_elastic_collisions", "events",
                "simulated_seconds", "measured_seconds", "wall_seconds",
                "collisions_per_second"):
        if key in summary:
            value = summary[key]
            table.add_row(key, f"{value:.5g}" if isinstance(value, float) else str(value), "")
    return table


@app.command()
def run(
    config: Annotated[
        Path | None,
        typer.Argument(help="Config file (TOML). Without it the default config runs: the "
                            "paper's bed, n = 2, f = 20 Hz, r(v).",
                       show_default=False),
    ] = None,
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Output directory (must not exist or be empty).")
    ] = ...,  # type: ignore[assignment]
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", "-s", help="Override a config key: section.key=value (the value "
                                         "is read as TOML; a bare word is a string). Repeatable.",
                     show_default=False),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Replace a non-empty output directory.")
    ] = False,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="No progress bar or summary.")
    ] = False,
    debug: Annotated[
        bool, typer.Option("--debug", help="Show tracebacks of engine errors.")
    ] = False,
) -> None:
    """Run one simulation: warm-up, then measurement; write the results into --out."""
    try:
        cfg = Config.from_toml(config) if config is not None else Config.default()
        if set_:
            cfg = cfg.with_overrides(_overrides(set_))
    except ConfigError as exc:
        raise _fail(str(exc), EXIT_USAGE) from None

    from vibrobox.writers import check_output_dir

    try:
        check_output_dir(out, force=force)
    except (OutputExistsError, NotADirectoryError) as exc:
        raise _fail(str(exc), EXIT_USAGE) from None

    from vibrobox.simulation import Simulation

    try:
        sim = Simulation(cfg)
        result = _run_with_progress(sim, quiet)
    except ConfigError as exc:
        raise _fail(str(exc), EXIT_USAGE) from None
    except EngineError as exc:
        if debug:
            _err.print(traceback.format_exc(), markup=False)
        raise _fail(f"engine error: {exc}", EXIT_ENGINE) from None
    except ImportError as exc:
        raise _fail(str(exc), EXIT_ENGINE) from None

    try:
        path = result.write(out, force=force)
    except (OutputExistsError, NotADirectoryError) as exc:
        raise _fail(str(exc), EXIT_USAGE) from None
    except OSError as exc:
        raise _fail(f"cannot write results to '{out}': {exc}", EXIT_ENGINE) from None

    if not quiet:
        _out.print(_summary_table(result.summary))
        _out.print(f"results written to {path}")
    if result.partial:
        _err.print(f"[yellow]interrupted at t = {sim.time:.4g} s of {sim.end_time:.4g} s; "
                   f"partial results written to {path}[/yellow]", soft_wrap=True)
        raise typer.Exit(EXIT_INTERRUPTED)


def _run_with_progress(sim: Any, quiet: bool) -> Any:
    if quiet:
        return sim.run()
    warmup_end = sim.warmup_end
    columns = (
        TextColumn("{task.description:<10}"),
        BarColumn(),
        _SimTimeColumn(),
        _RateColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=_err, transient=False) as bar:
        task = bar.add_task("warm-up", total=sim.end_time, events_per_second=0.0)

        def report(t: float, end: float, rate: float) -> None:
            bar.update(task, completed=t, events_per_second=rate,
                       description="warm-up" if t < warmup_end else "measuring")

        return sim.run(progress=report)


@app.command()
def bench(
    as_json: Annotated[bool, typer.Option("--json", help="Print the results as JSON.")] = False,
    quick: Annotated[
        bool, typer.Option("--quick", help="Small collision budgets (smoke test).")
    ] = False,
    case: Annotated[
        list[str] | None,
        typer.Option("--case", help="Run only this case (repeatable).", show_default=False),
    ] = None,
) -> None:
    """Time the engine: elastic-periodic (10 000 elastic disks) and paper-bed (n = 4, r(v))."""
    from vibrobox import bench as cases

    try:
        names = case or list(cases.CASES)
        unknown = [n for n in names if n not in cases.CASES]
        if unknown:
            raise _fail(f"unknown bench case {', '.join(unknown)} "
                        f"(known: {', '.join(cases.CASES)})", EXIT_USAGE)
        results = []
        for name in names:
            if not as_json:
                _err.print(f"running {name} ...")
            results.append(cases.run_case(cases.CASES[name], quick))
    except EngineError as exc:
        raise _fail(f"engine error: {exc}", EXIT_ENGINE) from None
    except ImportError as exc:
        raise _fail(str(exc), EXIT_ENGINE) from None
    if as_json:
        sys.stdout.write(json.dumps(results, indent=2) + "\n")
        return
    table = Table(title=f"vibrobox {__version__} bench" + (" (quick)" if quick else ""))
    for col in ("case", "N", "collisions", "coll/s", "events/s", "sim s/s", "B/disk"):
        table.add_column(col, justify="left" if col == "case" else "right")
    for r in results:
        table.add_row(r["name"], str(r["particles"]), f"{r['collisions']:,}",
                      f"{r['collisions_per_second']:.3g}", f"{r['events_per_second']:.3g}",
                      f"{r['simulated_seconds_per_wall_second']:.3g}",
                      f"{r['bytes_per_particle']:.0f}")
    _out.print(table)


def main() -> None:
    """Entry point of the ``vibrobox`` script."""
    app()


if __name__ == "__main__":
    main()
