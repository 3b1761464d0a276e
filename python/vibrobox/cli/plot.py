"""``vibrobox plot``: a run's profiles, time series, a snapshot, its velocity distributions or
its fields, or a sweep's summary value against a parameter, as PNG and PDF."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from vibrobox.cli.common import EXIT_USAGE, OUT, fail

__all__ = ["plot"]

_RUN_KINDS = ("profiles", "series", "snapshot", "velocities", "fields")


def plot(
    target: Annotated[
        Path, typer.Argument(help="A run directory, or a sweep directory (with "
                                  "results.parquet).", show_default=False),
    ],
    kind: Annotated[
        str | None,
        typer.Argument(help="For a run: profiles, series, snapshot, velocities or fields.",
                       show_default=False),
    ] = None,
    x: Annotated[
        str | None, typer.Option("--x", help="Sweep: the parameter across (a config key such "
                                             "as piston.frequency, or piston_speed, gamma).",
                                 show_default=False),
    ] = None,
    y: Annotated[
        str | None, typer.Option("--y", help="Sweep: the summary value up (lid_pressure, "
                                             "temperature, ...); error bars from its _err "
                                             "column.", show_default=False),
    ] = None,
    hue: Annotated[
        str | None, typer.Option("--hue", help="Sweep: one line per value of this parameter.",
                                 show_default=False),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Output stem: STEM.png and STEM.pdf are written "
                                         "(default: TARGET/plots/KIND, or for a sweep "
                                         "TARGET/plots/Y-vs-X).", show_default=False),
    ] = None,
    frame: Annotated[
        int, typer.Option("--frame", help="snapshot: which one (negative: from the end).")
    ] = -1,
    color: Annotated[
        str, typer.Option("--color", help="snapshot: colour by speed, species, rotation or "
                                          "id.")
    ] = "speed",
    band: Annotated[
        int | None, typer.Option("--band", help="velocities: this height band (0 at the "
                                               "bottom) instead of the whole box.",
                                 show_default=False),
    ] = None,
    phase: Annotated[
        float | None, typer.Option("--phase", help="fields: at this piston phase (0 to 1, the "
                                                  "nearest phase bin) instead of the time "
                                                  "average.", show_default=False),
    ] = None,
    quantity: Annotated[
        str, typer.Option("--quantity", help="fields: the map's quantity (density, "
                                             "temperature, vx, ...).")
    ] = "density",
) -> None:
    """Plot a run (`vibrobox plot RUN_DIR profiles|series|snapshot|velocities|fields`) or a
    sweep (`vibrobox plot SWEEP_DIR --x KEY --y VALUE [--hue KEY]`), writing PNG and PDF with
    labelled axes and units.

    The same plots are functions of vibrobox.plots. Exit codes: 0 written, 2 a bad key, kind
    or directory (the message names what is allowed).
    """
    from vibrobox import plots
    from vibrobox.result import RunDirectoryError

    try:
        if (target / "results.parquet").is_file():
            if kind is not None:
                raise plots.PlotError(f"{target} is a sweep: plot it with --x KEY --y VALUE "
                                      f"[--hue KEY], no KIND (got {kind!r})")
            if x is None or y is None:
                import vibrobox as vb

                params, values = plots.sweep_keys(vb.load_sweep(target, verify=False))
                raise plots.PlotError(
                    f"a sweep plot needs --x KEY and --y VALUE; --x and --hue take one of "
                    f"{', '.join(params)}; --y one of {', '.join(values)}")
            fig = plots.sweep(target, x=x, y=y, hue=hue)
            stem = out or target / "plots" / (f"{y}-vs-{x}" + (f"-by-{hue}" if hue else ""))
        else:
            if not (target / "config.toml").is_file():
                raise plots.PlotError(f"'{target}' is neither a run directory (config.toml) "
                                      f"nor a sweep directory (results.parquet)")
            if kind not in _RUN_KINDS:
                raise plots.PlotError(f"plot kind {kind!r}: allowed: {', '.join(_RUN_KINDS)}")
            if x is not None or y is not None or hue is not None:
                raise plots.PlotError("--x, --y and --hue are for a sweep directory")
            if band is not None and kind != "velocities":
                raise plots.PlotError("--band is for the velocities plot")
            if (phase is not None or quantity != "density") and kind != "fields":
                raise plots.PlotError("--phase and --quantity are for the fields plot")
            if kind == "profiles":
                fig = plots.profiles(target)
            elif kind == "series":
                fig = plots.series(target)
            elif kind == "velocities":
                fig = plots.velocities(target, band=band)
            elif kind == "fields":
                fig = plots.fields(target, phase=phase, quantity=quantity)
            else:
                fig = plots.snapshot(target, frame, color=color)
            stem = out or target / "plots" / kind
        written = plots.save(fig, stem)
    except (plots.PlotError, RunDirectoryError, FileNotFoundError, IndexError) as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    for path in written:
        OUT.print(f"written {path}")
