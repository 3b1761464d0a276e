"""``vibrobox reproduce``: figures and studies of McNamara & Falcon (2005)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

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
    fail,
)
from vibrobox.cli.progress import sweep_progress

__all__ = ["reproduce"]


def reproduce(
    targets: Annotated[
        list[str],
        typer.Argument(help="What to reproduce: fig1, fig2, fig3, fig4, gap, rough, width, "
                            "gamma, tc, convergence; beyond the paper dim3 (Fig. 2(b) and 4(d) "
                            "in 3D) and waveform (on a sine piston); or all.",
                            show_default=False),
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
    executor: ExecutorOption = Executor.auto,
    scheduler: SchedulerOption = None,
    workers: WorkersOption = None,
    no_figures: Annotated[
        bool, typer.Option("--no-figures", help="Only run the sweeps.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
) -> None:
    """Reproduce figures and studies of McNamara & Falcon (2005): run (or reuse) their sweeps,
    draw OUT/TARGET.png and .pdf, and check the paper's claims (OUT/claims.md)."""
    from vibrobox import reproduction as rp

    unknown = [t for t in targets if t != "all" and t not in rp.TARGET_NAMES]
    if unknown:
        raise fail(f"unknown target(s) {', '.join(unknown)} (known: "
                    f"{', '.join(rp.TARGET_NAMES)}, all)", EXIT_USAGE)

    if scheduler and executor not in (Executor.auto, Executor.dask):
        raise fail(f"--scheduler {scheduler} needs --executor dask (or auto), not "
                   f"{executor.value}", EXIT_USAGE)

    def progress(target: str) -> Any:
        return sweep_progress(quiet, target)

    def log(message: str) -> None:
        if not quiet:
            ERR.print(message, markup=False, soft_wrap=True)

    try:
        timing = rp.reproduce(targets, out, quick=quick, runs=runs, scheduler=scheduler,
                              workers=workers, executor=executor.value, draw=not no_figures,
                              progress=progress, log=log)
    except KeyboardInterrupt:
        ERR.print("[yellow]interrupted; finished points are kept, rerun to continue[/yellow]")
        raise typer.Exit(EXIT_INTERRUPTED) from None
    failed = sum(t.get("failed", 0) for t in timing["targets"].values())
    if not quiet:
        OUT.print(f"done in {timing['last_call_wall_seconds']:.1f} s; figures, tables and "
                   f"claims in {out}")
    if failed:
        raise typer.Exit(EXIT_ENGINE)
