"""The ``vibrobox`` command line.

``vibrobox run [CONFIG.toml] --out DIR [--set section.key=value ...]`` runs one simulation and
writes its results into DIR; ``vibrobox sweep SWEEP.toml --out DIR`` runs a parameter sweep on
dask.distributed; ``vibrobox reproduce TARGET --out DIR`` reproduces a figure or study of
McNamara & Falcon (2005); ``vibrobox bench`` times the engine. Exit codes: 0 success, 1 engine
failure (for a sweep: some point failed), 2 invalid config or command line (or an output
directory that would be overwritten), 130 interrupted by Ctrl-C (partial results are still
written).
"""

from __future__ import annotations

import contextlib
import json
import signal
import sys
import time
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
    from vibrobox.simulation import Simulation
    from vibrobox.writers import check_output_dir

    if resume is not None:
        if config is not None or set_ or out is not None:
            raise _fail("--resume DIR continues the run in DIR: give no config, --set or --out",
                        EXIT_USAGE)
        out = resume
        state = resume / CHECKPOINT_NAME
        if not state.is_file():
            raise _fail(f"nothing to resume in '{resume}': no {CHECKPOINT_NAME} there",
                        EXIT_USAGE)
        try:
            sim = Simulation.from_checkpoint(state)
        except EngineError as exc:
            raise _fail(f"cannot resume from '{state}': {exc}", EXIT_USAGE) from None
    else:
        if out is None:
            raise _fail("--out DIR is required (or --resume DIR)", EXIT_USAGE)
        try:
            cfg = Config.from_toml(config) if config is not None else Config.default()
            if set_:
                cfg = cfg.with_overrides(_overrides(set_))
        except ConfigError as exc:
            raise _fail(str(exc), EXIT_USAGE) from None
        try:
            check_output_dir(out, force=force)
        except (OutputExistsError, NotADirectoryError) as exc:
            raise _fail(str(exc), EXIT_USAGE) from None
        try:
            sim = Simulation(cfg)
        except ConfigError as exc:
            raise _fail(str(exc), EXIT_USAGE) from None
        except ImportError as exc:
            raise _fail(str(exc), EXIT_ENGINE) from None

    # From here the output directory belongs to this run: checkpoints go into it, and the
    # results replace what an interrupted attempt left there.
    own_dir = resume is not None or checkpoint_every is not None
    checkpoint = out / CHECKPOINT_NAME
    if checkpoint_every is not None and resume is None:
        # With --force an old directory's files stay until the new results replace it whole.
        out.mkdir(parents=True, exist_ok=True)
        (out / "config.toml").write_text(sim.config.to_toml(), encoding="utf-8")

    previous = signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        result = _run_with_progress(sim, quiet, checkpoint if checkpoint_every is not None else None,
                                    checkpoint_every, check_every)
    except EngineError as exc:
        if debug:
            _err.print(traceback.format_exc(), markup=False)
        raise _fail(f"engine error: {exc}", EXIT_ENGINE) from None
    finally:
        signal.signal(signal.SIGTERM, previous)

    try:
        path = result.write(out, force=force or own_dir or result.partial)
        if result.partial:
            sim.save_checkpoint(checkpoint)
    except (OutputExistsError, NotADirectoryError) as exc:
        raise _fail(str(exc), EXIT_USAGE) from None
    except OSError as exc:
        raise _fail(f"cannot write results to '{out}': {exc}", EXIT_ENGINE) from None

    if not quiet:
        _out.print(_summary_table(result.summary))
        _out.print(f"results written to {path}")
    if result.partial:
        _err.print(f"[yellow]interrupted at t = {sim.time:.4g} s of {sim.end_time:.4g} s; "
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
        _SimTimeColumn(),
        _RateColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=_err, transient=False) as bar:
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


class _PointsColumn(ProgressColumn):
    """Points done, failed, running and skipped, of the total."""

    def render(self, task: Task) -> Text:
        f = task.fields
        text = Text(f"{f.get('finished', 0)}/{f.get('points', 0)} points", style="bold")
        text.append(f"  done {f.get('done', 0)}", style="green")
        text.append(f"  failed {f.get('failed', 0)}", style="red" if f.get("failed") else "")
        text.append(f"  running {f.get('running', 0)}", style="cyan")
        if f.get("skipped"):
            text.append(f"  skipped {f.get('skipped', 0)}", style="dim")
        return text


class _LeftColumn(ProgressColumn):
    """Elapsed wall time and the estimated time left."""

    def render(self, task: Task) -> Text:
        elapsed = task.fields.get("elapsed", 0.0)
        left = task.fields.get("left")
        text = f"{_hms(elapsed)} elapsed"
        text += f", {_hms(left)} left" if left is not None else ", time left: -"
        return Text(text, style="yellow")


#: Where the points of `sweep` and `reproduce` run.
_Scheduler = Annotated[
    str | None,
    typer.Option("--scheduler", help="Address of a running dask scheduler (tcp://host:port) or "
                                     "its scheduler file; default: a LocalCluster on this "
                                     "machine.", show_default=False),
]
_Workers = Annotated[
    int | None,
    typer.Option("--workers", "-w", min=1, help="LocalCluster worker processes (default: one "
                                                "per core).", show_default=False),
]


def _hms(seconds: float) -> str:
    seconds = round(seconds)
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


@contextlib.contextmanager
def sweep_progress(quiet: bool, label: str = "sweep"):
    """A rich progress display for sweeps; yields the callback that :func:`run_points` takes."""
    if quiet:
        yield None
        return
    columns = (TextColumn("{task.description:<10}"), BarColumn(), _PointsColumn(), _LeftColumn())
    with Progress(*columns, console=_err, transient=False, refresh_per_second=4) as bar:
        task = bar.add_task(label, total=1.0)

        def update(state: Any) -> None:
            fraction = (state.cost_done / state.cost_total) if state.cost_total else 1.0
            bar.update(task, completed=fraction if state.cost_total else 1.0,
                       points=state.total, finished=state.finished, done=state.done,
                       failed=state.failed, running=state.running, skipped=state.skipped,
                       elapsed=state.elapsed, left=state.seconds_left)

        yield update


@app.command()
def sweep(
    sweep_file: Annotated[Path, typer.Argument(help="Sweep file (TOML): base config and grid.")],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Sweep directory (created; reused on a rerun).")
    ] = ...,  # type: ignore[assignment]
    scheduler: _Scheduler = None,
    workers: _Workers = None,
    dry_run: Annotated[
        bool, typer.Option("--dry-run", help="List the points and their state; run nothing.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
) -> None:
    """Run a parameter sweep on dask.distributed: one directory per point under DIR/points,
    then DIR/results.parquet and DIR/results.csv. A rerun skips the finished points."""
    from vibrobox import sweep as sw

    try:
        spec = sw.SweepSpec.from_toml(sweep_file)
        points = spec.points()
    except ConfigError as exc:
        raise _fail(str(exc), EXIT_USAGE) from None
    if out.exists() and not out.is_dir():
        raise _fail(f"output path '{out}' exists and is not a directory", EXIT_USAGE)
    if dry_run:
        table = Table(title=f"sweep {spec.name}: {len(points)} points")
        table.add_column("id")
        for key in spec.swept_keys:
            table.add_column(key, justify="right")
        table.add_column("state")
        for p in points:
            table.add_row(p.id[:12], *(str(p.overrides.get(k, "")) for k in spec.swept_keys),
                          sw.point_status(out / sw.POINTS, p.id))
        _out.print(table)
        return
    try:
        with sweep_progress(quiet, spec.name) as progress:
            report, _ = sw.run_sweep(spec, out, scheduler=scheduler, workers=workers,
                                     progress=progress)
    except OSError as exc:
        raise _fail(f"sweep failed: {exc}", EXIT_ENGINE) from None
    if not quiet:
        _out.print(f"{report.total} points: {report.skipped} already done, {report.done} run, "
                   f"{report.failed} failed; wall {report.wall_seconds:.1f} s, "
                   f"CPU {report.cpu_seconds:.1f} s; results in {out / sw.RESULTS_PARQUET}")
    for pid, message in report.errors.items():
        _err.print(Text(f"failed {pid}: ", style="red") + Text(message), soft_wrap=True)
    if report.interrupted:
        raise typer.Exit(EXIT_INTERRUPTED)
    if report.failed:
        raise typer.Exit(EXIT_ENGINE)


@app.command()
def reproduce(
    targets: Annotated[
        list[str],
        typer.Argument(help="What to reproduce: fig1, fig2, fig3, fig4, gap, rough, width, "
                            "gamma, tc, convergence, or all.", show_default=False),
    ],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Where figures, tables and claims go.")
    ] = ...,  # type: ignore[assignment]
    quick: Annotated[
        bool, typer.Option("--quick", help="Reduced size: fewer points, shorter runs.")
    ] = False,
    runs: Annotated[
        Path | None,
        typer.Option("--runs", help="Where the point directories go (default: OUT/runs).",
                     show_default=False),
    ] = None,
    scheduler: _Scheduler = None,
    workers: _Workers = None,
    no_figures: Annotated[
        bool, typer.Option("--no-figures", help="Only run the sweeps.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
) -> None:
    """Reproduce figures and studies of McNamara & Falcon (2005): run (or reuse) their sweeps,
    draw OUT/TARGET.png and .pdf, and check the paper's claims (OUT/claims.md)."""
    from vibrobox import reproduce as rp

    unknown = [t for t in targets if t != "all" and t not in rp.TARGET_NAMES]
    if unknown:
        raise _fail(f"unknown target(s) {', '.join(unknown)} (known: "
                    f"{', '.join(rp.TARGET_NAMES)}, all)", EXIT_USAGE)

    def progress(target: str) -> Any:
        return sweep_progress(quiet, target)

    def log(message: str) -> None:
        if not quiet:
            _err.print(message, markup=False, soft_wrap=True)

    try:
        timing = rp.reproduce(targets, out, quick=quick, runs=runs, scheduler=scheduler,
                              workers=workers, draw=not no_figures, progress=progress, log=log)
    except KeyboardInterrupt:
        _err.print("[yellow]interrupted; finished points are kept, rerun to continue[/yellow]")
        raise typer.Exit(EXIT_INTERRUPTED) from None
    failed = sum(t.get("failed", 0) for t in timing["targets"].values())
    if not quiet:
        _out.print(f"done in {timing['last_call_wall_seconds']:.1f} s; figures, tables and "
                   f"claims in {out}")
    if failed:
        raise typer.Exit(EXIT_ENGINE)


def main() -> None:
    """Entry point of the ``vibrobox`` script."""
    app()


if __name__ == "__main__":
    main()
