"""``vibrobox movie``: a run's snapshots as an MP4 (or GIF) movie."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from vibrobox.cli.common import ERR, EXIT_USAGE, OUT, fail
from vibrobox.cli.progress import CountProgress
from vibrobox.errors import ConfigError

__all__ = ["make_movie", "movie"]

_COLORS = ("speed", "species", "rotation", "id")
_PROJECTIONS = ("xz", "xy")


def movie(
    run_dir: Annotated[
        Path, typer.Argument(help="A run directory with snapshots (snapshots.pvd).",
                             show_default=False),
    ],
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="The movie file, .mp4 or .gif (default: "
                                         "RUN_DIR/movie.mp4; a GIF when ffmpeg is not "
                                         "available).", show_default=False),
    ] = None,
    color: Annotated[
        str, typer.Option("--color", help="Colour the disks by speed, species, rotation or "
                                          "id.")
    ] = "speed",
    fps: Annotated[
        float, typer.Option("--fps", help="Frames per second of the movie.", min=0.1)
    ] = 25.0,
    projection: Annotated[
        str, typer.Option("--projection", help="xz (side view) or xy (top view, 3D runs).")
    ] = "xz",
    width: Annotated[
        int, typer.Option("--width", help="Width of the picture in pixels.", min=64)
    ] = 1280,
    frame: Annotated[
        int | None,
        typer.Option("--frame", help="Write only this frame (negative: from the end) as a "
                                     "PNG to --out (default RUN_DIR/frame.png).",
                     show_default=False),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress.")] = False,
) -> None:
    """Draw a run's snapshots into a movie: the disks to scale, coloured by speed, species,
    rotation or id, the piston and the lid at their heights, the time and the piston phase,
    and the periodic images at the x edges.

    The snapshots come from the run's output.snapshots, output.snapshot_interval or
    output.frames_per_period. MP4 needs ffmpeg (bundled by the imageio-ffmpeg package);
    without it, or with --out NAME.gif, the movie is a GIF. Exit codes: 0 done, 2 a bad
    option or a directory without snapshots.
    """
    if color not in _COLORS:
        raise fail(f"--color {color!r}: allowed: {', '.join(_COLORS)}", EXIT_USAGE)
    if projection not in _PROJECTIONS:
        raise fail(f"--projection {projection!r}: allowed: {', '.join(_PROJECTIONS)}",
                   EXIT_USAGE)
    if frame is not None:
        from vibrobox.movie import MovieError, frame_png

        try:
            where = frame_png(run_dir, out if out is not None else run_dir / "frame.png",
                              frame, color=color, projection=projection, width_px=width)
        except (MovieError, ConfigError, FileNotFoundError, IndexError) as exc:
            raise fail(str(exc), EXIT_USAGE) from None
        if not quiet:
            OUT.print(f"frame written to {where}")
        return
    where = make_movie(run_dir, out, color=color, fps=fps, projection=projection,
                       width=width, quiet=quiet)
    if not quiet:
        OUT.print(f"movie written to {where}")


def make_movie(run_dir: Path, out: Path | None, *, color: str = "speed", fps: float = 25.0,
               projection: str = "xz", width: int = 1280, quiet: bool = False) -> Path:
    """Render the movie with a progress display (shared by ``movie`` and ``run`` with
    ``output.movie = true``); a problem exits 2 with its message."""
    from vibrobox.io.vtk import Frames
    from vibrobox.movie import MovieError, ffmpeg_available, render_movie

    if out is not None and out.suffix.lower() == ".mp4" and not ffmpeg_available():
        ERR.print(f"[yellow]warning: ffmpeg is not available (pip install imageio-ffmpeg); "
                  f"writing {out.with_suffix('.gif')} instead[/yellow]", soft_wrap=True)
    try:
        total = len(Frames(run_dir)) if (run_dir / "snapshots.pvd").is_file() else 0
        if quiet:
            return render_movie(run_dir, out, color=color, fps=fps, projection=projection,
                                width_px=width)
        with CountProgress("movie", "frames", total) as progress:
            return render_movie(run_dir, out, color=color, fps=fps, projection=projection,
                                width_px=width, progress=progress)
    except (MovieError, ConfigError, FileNotFoundError) as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    except ValueError as exc:  # a snapshot file that does not parse names itself
        raise fail(str(exc), EXIT_USAGE) from None
