"""``vibrobox sweep``: a parameter sweep, in this process, on a pool of worker processes or on
dask.distributed."""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table
from rich.text import Text

from vibrobox.cli.common import (
    ERR,
    EXIT_ENGINE,
    EXIT_INTERRUPTED,
    EXIT_USAGE,
    OUT,
    Executor,
    ExecutorOption,
    SchedulerOption,
    WorkersOption,
    WritePoints,
    WritePointsOption,
    fail,
)
from vibrobox.cli.progress import sweep_progress
from vibrobox.errors import ConfigError, OutputExistsError

__all__ = ["sweep"]


def _continue_command(sweep_file: Path, out: Path, scheduler: str | None, workers: int | None,
                      quiet: bool, executor: str = "auto", write_points: str = "auto") -> str:
    """The command that continues an interrupted sweep (``--force`` is not needed again: the
    directory now holds this sweep)."""
    words = ["vibrobox", "sweep", str(sweep_file), "--out", str(out)]
    if executor != "auto":
        words += ["--executor", executor]
    if write_points != "auto":
        words += ["--write-points", write_points]
    if scheduler:
        words += ["--scheduler", scheduler]
    if workers:
        words += ["--workers", str(workers)]
    if quiet:
        words.append("--quiet")
    return shlex.join(words)


def _say(message: str) -> None:
    ERR.print(Text(message, style="yellow"), soft_wrap=True)


def sweep(
    sweep_file: Annotated[Path, typer.Argument(help="Sweep file (TOML): base config and grid.")],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Sweep directory (created; reused on a rerun "
                                               "of the same sweep or a grown one).")
    ] = ...,  # type: ignore[assignment]
    executor: ExecutorOption = Executor.auto,
    scheduler: SchedulerOption = None,
    workers: WorkersOption = None,
    write_points: WritePointsOption = WritePoints.auto,
    force: Annotated[
        bool, typer.Option("--force", help="Run even if DIR holds another sweep or other "
                                           "files: its sweep.toml and results tables are "
                                           "replaced, nothing else is removed, and the finished "
                                           "points this sweep shares are not run again.")
    ] = False,
    dry_run: Annotated[
        bool, typer.Option("--dry-run", help="List the points and their state; run nothing.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
) -> None:
    """Run a parameter sweep: one directory per point under DIR/points, then
    DIR/results.parquet and DIR/results.csv. The points run in this process, on a pool of
    worker processes or on dask.distributed (--executor). A rerun skips the finished points
    and runs the failed, damaged and missing ones. Ctrl-C (or SIGTERM) stops it and prints the
    command that continues it."""
    from vibrobox import sweep as sw

    try:
        spec = sw.SweepSpec.from_toml(sweep_file)
        points = spec.points()
    except ConfigError as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    try:
        sw.check_sweep_dir(out, spec, points, force=force)
    except (OutputExistsError, NotADirectoryError) as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    if dry_run:
        table = Table(title=f"sweep {spec.name}: {len(points)} points")
        table.add_column("id")
        for key in spec.swept_keys:
            table.add_column(key, justify="right")
        table.add_column("state")
        for p in points:
            table.add_row(p.id[:12], *(str(p.overrides.get(k, "")) for k in spec.swept_keys),
                          sw.point_status(out / sw.POINTS, p.id))
        OUT.print(table)
        return
    if scheduler and executor not in (Executor.auto, Executor.dask):
        raise fail(f"--scheduler {scheduler} needs --executor dask (or auto), not "
                   f"{executor.value}", EXIT_USAGE)
    again = _continue_command(sweep_file, out, scheduler, workers, quiet, executor.value,
                              write_points.value)
    try:
        with sweep_progress(quiet, spec.name) as progress:
            report, _ = sw.run_sweep(spec, out, executor=executor.value, scheduler=scheduler,
                                     workers=workers, progress=progress, force=force, log=_say,
                                     write_points=write_points.value, points=points)
    except (OutputExistsError, NotADirectoryError) as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    except OSError as exc:
        raise fail(f"sweep failed: {exc}", EXIT_ENGINE) from None
    except KeyboardInterrupt:
        # Only when Ctrl-C came where the sweep could not take it as a flag.
        done = sum(sw.point_status(out / sw.POINTS, p.id) == "done" for p in points)
        ERR.print(Text(f"interrupted: {done} of {len(points)} points done; continue with: "
                       f"{again}"), soft_wrap=True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    for pid, message in report.errors.items():
        ERR.print(Text(f"failed {pid}: ", style="red") + Text(message), soft_wrap=True)
    if report.interrupted:
        failed = f" ({report.failed} failed)" if report.failed else ""
        ERR.print(Text(f"interrupted: {report.finished} of {report.total} points done{failed}; "
                       f"continue with: {again}"), soft_wrap=True)
        raise typer.Exit(EXIT_INTERRUPTED)
    if not quiet:
        damaged = f", {report.damaged} damaged and run again" if report.damaged else ""
        OUT.print(f"{report.total} points: {report.skipped} already done, {report.done} run, "
                  f"{report.failed} failed{damaged}; wall {report.wall_seconds:.1f} s, "
                  f"CPU {report.cpu_seconds:.1f} s; results in {out / sw.RESULTS_PARQUET}",
                  soft_wrap=True)
    if report.failed:
        raise typer.Exit(EXIT_ENGINE)
