"""``vibrobox run``: one simulation, with a progress bar, periodic checkpoints and resume."""

from __future__ import annotations

import signal
import time
import traceback
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from vibrobox.cli.common import (
    ERR,
    EXIT_ENGINE,
    EXIT_INTERRUPTED,
    EXIT_USAGE,
    OUT,
    fail,
    overrides,
)
from vibrobox.cli.progress import RateColumn, SimTimeColumn
from vibrobox.config import Config
from vibrobox.errors import ConfigError, EngineError, OutputExistsError
from vibrobox.io.atomic import make_dirs, write_text

__all__ = ["CHECKPOINT_NAME", "run"]


def run(
    config: Annotated[
        Path | None,
        typer.Argument(help="Config file (TOML). Without it the default config runs: the "
                            "paper's bed, n = 2, f = 20 Hz, r(v).",
                       show_default=False),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Output directory (must not exist or be empty).",
                     show_default=False),
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", "-s", help="Override a config key: section.key=value (the value "
                                         "is read as TOML; a bare word is a string). Repeatable.",
                     show_default=False),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Replace a non-empty output directory.")
    ] = False,
    checkpoint_every: Annotated[
        float | None,
        typer.Option("--checkpoint-every", help="Write a checkpoint into the output directory "
                                                "every this many seconds of wall time.",
                     show_default=False, min=0.0),
    ] = None,
    resume: Annotated[
        Path | None,
        typer.Option("--resume", help="Continue the interrupted run in this directory from its "
                                      "checkpoint (no config, --set or --out then).",
                     show_default=False),
    ] = None,
    check_every: Annotated[
        int | None,
        typer.Option("--check-every", help="Verify the engine's invariants (overlaps, "
                                           "containment, calendar) every this many events.",
                     show_default=False, min=1),
    ] = None,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="No progress bar or summary.")
    ] = False,
    debug: Annotated[
        bool, typer.Option("--debug", help="Show tracebacks of engine errors.")
    ] = False,
) -> None:
    """Run one simulation: warm-up, then measurement; write the results into --out.

    SIGINT (Ctrl-C) and SIGTERM (a cluster's walltime kill) stop the run between chunks of
    events: a checkpoint and the partial results (marked partial) are written into --out, and
    `vibrobox run --resume DIR` continues it, bit-identically to a run that never stopped.
    """
    from vibrobox.io.writers import check_output_dir
    from vibrobox.simulation import Simulation

    if resume is not None:
        if config is not None or set_ or out is not None:
            raise fail("--resume DIR continues the run in DIR: give no config, --set or --out",
                        EXIT_USAGE)
        out = resume
        state = resume / CHECKPOINT_NAME
        if not state.is_file():
            raise fail(f"nothing to resume in '{resume}': no {CHECKPOINT_NAME} there",
                        EXIT_USAGE)
        try:
            sim = Simulation.from_checkpoint(state)
        except EngineError as exc:
            raise fail(f"cannot resume from '{state}': {exc}", EXIT_USAGE) from None
    else:
        if out is None:
            raise fail("--out DIR is required (or --resume DIR)", EXIT_USAGE)
        try:
            cfg = Config.from_toml(config) if config is not None else Config.default()
            if set_:
                cfg = cfg.with_overrides(overrides(set_))
        except ConfigError as exc:
            raise fail(str(exc), EXIT_USAGE) from None
        try:
            check_output_dir(out, force=force)
        except (OutputExistsError, NotADirectoryError) as exc:
            raise fail(str(exc), EXIT_USAGE) from None
        try:
            sim = Simulation(cfg)
        except ConfigError as exc:
            raise fail(str(exc), EXIT_USAGE) from None
        except ImportError as exc:
            raise fail(str(exc), EXIT_ENGINE) from None

    # From here the output directory belongs to this run: checkpoints go into it, and the
    # results replace what an interrupted attempt left there.
    own_dir = resume is not None or checkpoint_every is not None
    checkpoint = out / CHECKPOINT_NAME
    if checkpoint_every is not None and resume is None:
        # With --force an old directory's files stay until the new results replace it whole.
        make_dirs(out)
        write_text(out / "config.toml", sim.config.to_toml())

    previous = signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        result = _run_with_progress(sim, quiet,
                                    checkpoint if checkpoint_every is not None else None,
                                    checkpoint_every, check_every)
    except EngineError as exc:
        if debug:
            ERR.print(traceback.format_exc(), markup=False)
        raise fail(f"engine error: {exc}", EXIT_ENGINE) from None
    finally:
        signal.signal(signal.SIGTERM, previous)

    try:
        path = result.write(out, force=force or own_dir or result.partial)
        if result.partial:
            sim.save_checkpoint(checkpoint)
    except (OutputExistsError, NotADirectoryError) as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    except OSError as exc:
        raise fail(f"cannot write results to '{out}': {exc}", EXIT_ENGINE) from None

    if not quiet:
        OUT.print(_summary_table(result.summary))
        OUT.print(f"results written to {path}")
    if result.partial:
        ERR.print(f"[yellow]interrupted at t = {sim.time:.4g} s of {sim.end_time:.4g} s; "
                   f"partial results and a checkpoint written to {path}; continue with: "
                   f"vibrobox run --resume {path}[/yellow]", soft_wrap=True)
        raise typer.Exit(EXIT_INTERRUPTED)


#: The checkpoint's file name inside a run directory.
CHECKPOINT_NAME = "checkpoint.vbx"


def _terminate(signum: int, frame: Any) -> None:
    """SIGTERM: stop like Ctrl-C, between chunks of events (the run then saves its state)."""
    raise KeyboardInterrupt


def _run_with_progress(sim: Any, quiet: bool, checkpoint: Path | None = None,
                       checkpoint_every: float | None = None,
                       check_every: int | None = None) -> Any:
    saver = _Checkpointer(sim, checkpoint, checkpoint_every)
    if quiet:
        return sim.run(progress=saver, check_every=check_every)
    warmup_end = sim.warmup_end
    columns = (
        TextColumn("{task.description:<10}"),
        BarColumn(),
        SimTimeColumn(),
        RateColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=ERR, transient=False) as bar:
        task = bar.add_task("warm-up", total=sim.end_time, events_per_second=0.0)

        def report(t: float, end: float, rate: float) -> None:
            saver(t, end, rate)
            bar.update(task, completed=t, events_per_second=rate,
                       description="warm-up" if t < warmup_end else "measuring")

        return sim.run(progress=report, check_every=check_every)


class _Checkpointer:
    """A progress callback that writes a checkpoint every ``every`` seconds of wall time."""

    def __init__(self, sim: Any, path: Path | None, every: float | None) -> None:
        self.sim, self.path, self.every = sim, path, every
        self.last = time.monotonic()

    def __call__(self, t: float, end: float, rate: float) -> None:
        if self.path is None or self.every is None:
            return
        now = time.monotonic()
        if now - self.last >= self.every:
            self.sim.save_checkpoint(self.path)
            self.last = now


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
