"""``vibrobox run``: one simulation, with progress, periodic checkpoints, resume and a dry run.

Where things go. The run works in one directory, its *work directory*: the checkpoint and, if
the run is stopped, the partial results are written there. It is ``--out`` itself when that
does not exist or is empty. When ``--out`` holds results and ``--force`` is given, the old
results stay untouched until the new ones are complete: the work directory is then
``OUT.partial-<date>-<time>`` beside it, holding also ``resume.json`` that says the results
belong in OUT; ``vibrobox run --resume OUT.partial-...`` continues there and, once complete,
replaces OUT with the results and removes the work directory.

Nothing is lost at the end either: if the results cannot be written where they belong (the
directory was removed, made read-only or filled during the run, the disk is full), they are
written to a fallback directory (beside it, else in the working directory, else in the
system's temporary directory), the message says where, and the exit code is 1.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import time
import traceback
import warnings
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape
from rich.table import Table

from vibrobox.cli.common import (
    ERR,
    EXIT_ENGINE,
    EXIT_INTERRUPTED,
    EXIT_USAGE,
    OUT,
    SetOption,
    fail,
    overrides,
)
from vibrobox.cli.progress import RunProgress, duration
from vibrobox.config import Config
from vibrobox.errors import CheckpointError, ConfigError, EngineError, OutputExistsError
from vibrobox.io.atomic import make_dirs, write_text
from vibrobox.observables import (
    RESTING_FRACTION,
    count_names,
    mean_names,
    unit_in,
    value_names,
)

__all__ = ["CHECKPOINT_NAME", "RESUME_NAME", "resting_warning", "run"]

#: The checkpoint's file name inside a work directory.
CHECKPOINT_NAME = "checkpoint.vbx"
#: In a work directory beside OUT (``OUT.partial-...``): where the finished results belong.
RESUME_NAME = "resume.json"


def run(
    config: Annotated[
        Path | None,
        typer.Argument(help="Config file (TOML). Without it the default config runs: the "
                            "paper's bed, n = 2, f = 20 Hz, r(v).",
                       show_default=False),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Output directory (must not exist or be empty, "
                                         "unless --force). Required, except with --resume or "
                                         "--dry-run.",
                     show_default=False),
    ] = None,
    set_: SetOption = None,
    force: Annotated[
        bool, typer.Option("--force", help="Replace a non-empty output directory, once the new "
                                           "results are complete (it is left untouched until "
                                           "then).")
    ] = False,
    checkpoint_every: Annotated[
        float | None,
        typer.Option("--checkpoint-every", help="Write a checkpoint into the work directory "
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
    dry_run: Annotated[
        bool,
        typer.Option("--dry-run", help="Validate the config, check the output directory, print "
                                       "the derived numbers and an estimate of the cost, and "
                                       "exit; nothing is written. The estimate comes from a "
                                       "timed calibration run of about 2 s wall time from "
                                       "t = 0, its rates extrapolated to the whole run (expect "
                                       "it within a factor of about 2).")
    ] = False,
    log_every: Annotated[
        float,
        typer.Option("--log-every", help="Without a terminal (a batch job's log), print a "
                                         "progress line every this many seconds.", min=0.1),
    ] = 10.0,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="No progress or summary.")
    ] = False,
    debug: Annotated[
        bool, typer.Option("--debug", help="Show tracebacks of engine errors.")
    ] = False,
) -> None:
    """Run one simulation: warm-up, then measurement; write the results into --out.

    SIGINT (Ctrl-C) and SIGTERM (a cluster's walltime kill) stop the run between chunks of
    events: a checkpoint and the partial results (marked partial) are written into the work
    directory (--out, or OUT.partial-<date>-<time> beside it when --force replaces old
    results, which stay untouched), and `vibrobox run --resume DIR` continues the run,
    bit-identically to a run that never stopped. Exit codes: 0 done, 1 engine error or results
    written to a fallback directory, 2 invalid config, command line or output directory, 130
    interrupted.
    """
    from vibrobox.io.writers import OutputNotWritableError, check_output_location
    from vibrobox.simulation import Simulation

    if resume is not None:
        if config is not None or set_ or out is not None or dry_run:
            raise fail("--resume DIR continues the run in DIR: give no config, --set, --out "
                       "or --dry-run", EXIT_USAGE)
        work = resume
        state = work / CHECKPOINT_NAME
        if not state.is_file():
            raise fail(f"nothing to resume in '{resume}': no {CHECKPOINT_NAME} there",
                       EXIT_USAGE)
        dest, replace = _destination(work)
        try:
            sim = Simulation.from_checkpoint(state)
        except CheckpointError as exc:  # its message names the file and what is wrong
            raise fail(f"cannot resume: {exc}", EXIT_USAGE) from None
        except EngineError as exc:
            raise fail(f"cannot resume from '{state}': {exc}", EXIT_USAGE) from None
        try:
            check_output_location(work, force=True)
        except OSError as exc:
            raise fail(str(exc), EXIT_USAGE) from None
    else:
        try:
            cfg = Config.from_toml(config) if config is not None else Config.default()
            if set_:
                cfg = cfg.with_overrides(overrides(set_))
        except ConfigError as exc:
            raise fail(str(exc), EXIT_USAGE) from None
        if out is None and not dry_run:
            raise fail("--out DIR is required (or --resume DIR, or --dry-run)", EXIT_USAGE)
        if out is not None:
            try:
                check_output_location(out, force=force, keep=not dry_run)
            except (OutputExistsError, NotADirectoryError, OutputNotWritableError) as exc:
                raise fail(str(exc), EXIT_USAGE) from None
            except OSError as exc:
                raise fail(f"cannot write the results to '{out}': {exc}", EXIT_USAGE) from None
        if dry_run:
            _dry_run(cfg, out, debug=debug)
            return
        assert out is not None
        try:
            sim = Simulation(cfg)
        except ConfigError as exc:
            raise fail(str(exc), EXIT_USAGE) from None
        except ImportError as exc:
            raise fail(str(exc), EXIT_ENGINE) from None
        dest, replace = out, force
        if out.is_dir() and any(out.iterdir()):
            # --force over old results: they stay until the new ones are complete.
            work = _partial_dir(out)
        else:
            work = out
        if checkpoint_every is not None:
            _open_work_dir(work, sim.config, dest)

    checkpoint = work / CHECKPOINT_NAME
    try:
        with _warnings_to_stderr():
            result = _run(sim, quiet, checkpoint, checkpoint_every, check_every, log_every)
    except EngineError as exc:
        if debug:
            ERR.print(traceback.format_exc(), markup=False)
        raise fail(f"engine error: {exc}", EXIT_ENGINE) from None

    if result.partial:
        # Partial results and the checkpoint stay together in the work directory; with
        # --force over old results, those are untouched.
        if work != dest and not (work / RESUME_NAME).exists():
            _open_work_dir(work, sim.config, dest)
        carry = [f for f in (checkpoint, work / RESUME_NAME) if f.is_file()]
        where, error = _write(result, work, carry=carry)
        if not quiet:
            OUT.print(_summary_table(result.summary, result.config.system.dimensions))
        _warn_if_resting(result)
        kept = f"; the previous results in {dest} are untouched" if work != dest else ""
        if not (where / CHECKPOINT_NAME).is_file():
            # The work directory refused the checkpoint: put one beside the partial results.
            with contextlib.suppress(OSError):
                sim.save_checkpoint(where / CHECKPOINT_NAME)
        if (where / CHECKPOINT_NAME).is_file():
            ERR.print(f"[yellow]interrupted{_by(result)} at t = {sim.time:.4g} s of "
                      f"{sim.end_time:.4g} s; partial results and a checkpoint written to "
                      f"{escape(str(where))}{escape(kept)}; continue with: vibrobox run "
                      f"--resume {escape(str(where))}[/yellow]", soft_wrap=True)
        else:
            ERR.print(f"[yellow]interrupted{_by(result)} at t = {sim.time:.4g} s of "
                      f"{sim.end_time:.4g} s; partial results written to "
                      f"{escape(str(where))}{escape(kept)}; the checkpoint could not be "
                      f"written, so this run cannot be resumed[/yellow]", soft_wrap=True)
        if error is not None:
            _fallback_message(work, where, error)
            raise typer.Exit(EXIT_ENGINE)
        raise typer.Exit(EXIT_INTERRUPTED)

    where, error = _write(result, dest, force=replace or (work == dest and _only_ours(dest)))
    if error is None:
        if work != dest:
            shutil.rmtree(work, ignore_errors=True)
        elif checkpoint.exists():
            checkpoint.unlink()
    if not quiet:
        OUT.print(_summary_table(result.summary, result.config.system.dimensions))
        OUT.print(f"results written to {where}")
    _warn_if_resting(result)
    if result.config.output.movie:
        from vibrobox.cli.movie import make_movie

        made = make_movie(where, None, quiet=quiet)
        if not quiet:
            OUT.print(f"movie written to {made}")
    if error is not None:
        _fallback_message(dest, where, error)
        raise typer.Exit(EXIT_ENGINE)


def resting_warning(summary: dict[str, Any], cfg: Config) -> str | None:
    """The paragraph ``vibrobox run`` prints when more than half of a run's collisions were made
    elastic by the TC model (``tc_elastic_fraction`` > :data:`RESTING_FRACTION`), else None."""
    fraction = summary.get("tc_elastic_fraction")
    if not isinstance(fraction, float) or not fraction > RESTING_FRACTION:
        return None
    t_c = cfg.collisions.contact_time
    return (
        f"warning: the bed is resting: {100 * fraction:.1f} % of its collisions "
        f"({summary.get('tc_elastic_collisions')} of {summary.get('collisions')}) were made "
        f"elastic by the TC model (collisions.contact_time = {t_c:g} s). Grains lying on a "
        f"wall or on each other collide again within t_c of their last collision, so t_c, not "
        f"the restitution law, sets what happens: the engine processes of order N / t_c "
        f"events per simulated second, and these results depend on t_c by construction. To "
        f"fluidise the bed, drive it harder (a larger Gamma = 16 A f^2 / g: raise "
        f"piston.amplitude or piston.frequency, so that the bed leaves the piston every "
        f"period) or make it less dissipative (collisions.restitution closer to 1); a larger "
        f"collisions.contact_time, if the physics allows it, makes such a run cheaper but no "
        f"less t_c-dependent; or run it shorter. See docs/model.md, \"The resting regime and "
        f"its cost\".")


def _warn_if_resting(result: Any) -> None:
    text = resting_warning(result.summary, result.config)
    if text is not None:
        ERR.print(text, style="yellow", markup=False, highlight=False, soft_wrap=True)


def _destination(work: Path) -> tuple[Path, bool]:
    """Where the results of the run in ``work`` belong, and whether they replace what is
    there: ``resume.json`` says so for a work directory beside its OUT, otherwise ``work``."""
    marker = work / RESUME_NAME
    if not marker.is_file():
        return work, True
    try:
        data = json.loads(marker.read_text(encoding="utf-8"))
        return Path(data["out"]), bool(data.get("replace", True))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise fail(f"cannot resume from '{work}': damaged {RESUME_NAME}: {exc}",
                   EXIT_USAGE) from None


def _only_ours(directory: Path) -> bool:
    """Whether ``directory`` holds nothing but what a run writes (its own checkpoint, config,
    results), so that its results may replace it."""
    from vibrobox.io.writers import OUTPUT_FILES

    ours = {CHECKPOINT_NAME, RESUME_NAME, "snapshots", "snapshots.pvd", "walls.pvd",
            "movie.mp4", "movie.gif", "plots", *OUTPUT_FILES}
    try:
        return all(entry.name in ours for entry in directory.iterdir())
    except OSError:
        return not directory.exists()


def _partial_dir(out: Path) -> Path:
    """A new name beside ``out`` for the work of a run that will replace it."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    candidate = out.with_name(f"{out.name}.partial-{stamp}")
    k = 2
    while candidate.exists() or candidate.is_symlink():
        candidate = out.with_name(f"{out.name}.partial-{stamp}-{k}")
        k += 1
    return candidate


def _open_work_dir(work: Path, cfg: Config, dest: Path) -> None:
    """Create the work directory with the config (and, beside OUT, where the results go)."""
    make_dirs(work)
    write_text(work / "config.toml", cfg.to_toml())
    if work != dest:
        write_text(work / RESUME_NAME, json.dumps(
            {"out": str(dest.absolute()), "replace": True}, indent=2) + "\n")


def _write(result: Any, where: Path, *, force: bool = True,
           carry: list[Path] | None = None) -> tuple[Path, OSError | None]:
    from vibrobox.io.writers import write_result_or_fallback

    try:
        return write_result_or_fallback(result, where, force=force, carry=carry or [])
    except OSError as exc:
        raise fail(f"cannot write the results to '{where}', nor to any fallback directory: "
                   f"{exc}", EXIT_ENGINE) from None


def _fallback_message(wanted: Path, where: Path, error: OSError) -> None:
    ERR.print(f"[bold red]error:[/bold red] cannot write the results to "
              f"{escape(str(wanted))}: {escape(str(error))}; they were written to "
              f"{escape(str(where))} instead", soft_wrap=True)


def _by(result: Any) -> str:
    return f" by {result.stopped_by}" if result.stopped_by else ""


@contextlib.contextmanager
def _warnings_to_stderr():
    """Warnings of the run (a checkpoint that could not be written) as plain stderr lines."""
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        previous = warnings.showwarning

        def show(message: Any, category: Any, filename: str, lineno: int, file: Any = None,
                 line: str | None = None) -> None:
            ERR.print(f"[yellow]warning: {escape(str(message))}[/yellow]", soft_wrap=True)

        warnings.showwarning = show
        try:
            yield
        finally:
            warnings.showwarning = previous


def _run(sim: Any, quiet: bool, checkpoint: Path, checkpoint_every: float | None,
         check_every: int | None, log_every: float) -> Any:
    kw = {"check_every": check_every, "checkpoint": checkpoint,
          "checkpoint_every": checkpoint_every}
    if quiet:
        return sim.run(**kw)
    with RunProgress(sim.time, sim.end_time, sim.warmup_end, every=log_every) as progress:
        return sim.run(progress=progress, **kw)


def _dry_run(cfg: Config, out: Path | None, *, debug: bool) -> None:
    """Print the derived numbers and the estimated cost; write nothing."""
    from vibrobox.cost import CALIBRATION_SECONDS, estimate_cost

    r = cfg.resolved
    table = Table(title="resolved", show_header=False)
    table.add_column("quantity")
    table.add_column("value", justify="right")
    rows: list[tuple[str, str]] = [
        ("particles N", f"{r.particles}"),
        *([("dimensions", "3 (spheres)"), ("box L_x x L_y [m]",
                                            f"{cfg.system.width:.4g} x {r.depth or 0:.4g}")]
          if r.dimensions == 3 else []),
        ("layers n = N d / L" if r.dimensions == 2 else "layers n = N d^2 / (L_x L_y)",
         f"{r.layers:.4g}"),
        ("rest height h0 [m]", f"{r.rest_height:.4g}"),
        ("open top: placement and grid top h [m]" if cfg.boundary.z == "piston"
         else "lid / box height h [m]", f"{r.height:.4g}"),
        *([("profiles' top [m]", f"{cfg.output.profile_height:.4g}"
            if cfg.output.profile_height is not None else "the highest centre of the warm-up")]
          if cfg.boundary.z == "piston" else []),
        ("area fraction" if r.dimensions == 2 else "volume fraction", f"{r.area_fraction:.4g}"),
        ("piston", f"{r.waveform}, amplitude {r.amplitude:.4g} m, period {r.period:.4g} s"
         if r.has_piston and r.period is not None else "none"),
        *([("peak speed V [m/s]", f"{r.piston_speed:.4g}")] if r.has_piston else []),
        *([("Gamma", f"{r.piston_acceleration / cfg.system.gravity:.4g}")]
          if r.has_piston and cfg.system.gravity else []),
        ("warm-up [s]", f"{r.warmup_seconds:.6g}"),
        ("measurement [s]", f"{r.measure_seconds:.6g}"),
        ("end time [s]", f"{r.end_time:.6g}"),
        ("sample interval [s]", f"{r.sample_interval:.6g}"),
        ("samples", f"{int(r.end_time / r.sample_interval) + 1}"),
        ("blocks", f"{cfg.run.blocks}"),
        ("phase bins", f"{r.phase_bins}"),
        ("snapshots", f"{len(r.snapshot_times)}"),
    ]
    for name, value in rows:
        table.add_row(escape(name), value)
    OUT.print(table)
    try:
        cost = estimate_cost(cfg, budget=CALIBRATION_SECONDS)
    except ConfigError as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    except EngineError as exc:
        if debug:
            ERR.print(traceback.format_exc(), markup=False)
        raise fail(f"engine error during the calibration: {exc}", EXIT_ENGINE) from None
    except ImportError as exc:
        raise fail(str(exc), EXIT_ENGINE) from None
    estimate = Table(title="estimated cost", show_header=False)
    estimate.add_column("quantity")
    estimate.add_column("value", justify="right")
    how = ("measured: the calibration ran the whole run" if cost.exact else
           f"extrapolated from a calibration of {cost.calibration_wall_seconds:.2g} s wall "
           f"time covering t = 0 to {cost.calibration_simulated_seconds:.4g} s (rates from "
           f"t = {cost.rate_from:.4g} s on); expect within a factor of about 2")
    for name, value in (
        ("events", f"{cost.events:.3g}"),
        ("collisions", f"{cost.collisions:.3g}"),
        ("wall time", duration(cost.wall_seconds) if cost.wall_seconds < 1e12 else "unbounded"),
        ("engine set-up [s]", f"{cost.setup_seconds:.3g}"),
        ("engine memory [MB]", f"{cost.memory_bytes / 1e6:.3g}"),
    ):
        estimate.add_row(escape(name), value)
    OUT.print(estimate)
    OUT.print(escape(how), soft_wrap=True)
    OUT.print(f"output directory {out}: can be written" if out is not None
              else "no --out given: output directory not checked", soft_wrap=True)


def _summary_table(summary: dict[str, Any], dimensions: int = 2) -> Table:
    """The end-of-run table: each mean with its error, then the counts and values, with their
    units for a box of ``dimensions`` (pressures per length in 2D, per area in 3D)."""
    table = Table(title="summary", show_header=True, header_style="bold")
    table.add_column("observable")
    table.add_column("mean", justify="right")
    table.add_column("std. error", justify="right")
    for key in mean_names():
        if key in summary:
            err = summary.get(f"{key}_err")
            unit = unit_in(key, dimensions)
            table.add_row(escape(f"{key} [{unit}]" if unit else key), f"{summary[key]:.5g}",
                          f"{err:.2g}" if isinstance(err, (int, float)) else "")
    # A mixture's mean height of each species.
    for key in summary:
        if key.startswith("mean_height.") and not key.endswith("_err"):
            err = summary.get(f"{key}_err")
            table.add_row(escape(f"{key} [m]"), f"{summary[key]:.5g}",
                          f"{err:.2g}" if isinstance(err, (int, float)) else "")
    for key in count_names() + value_names():
        if key in summary:
            value = summary[key]
            unit = unit_in(key, dimensions)
            label = f"{key} [{unit}]" if unit else key
            table.add_row(escape(label), f"{value:.5g}" if isinstance(value, float)
                          else str(value), "")
    return table
