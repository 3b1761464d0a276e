"""Plots of a run and of a sweep, with labelled axes and units (:mod:`vibrobox.units`).

Each function takes a run (a :class:`~vibrobox.result.Result` or its directory) or a sweep (its
results table or its directory), draws into ``ax`` when given (else into a new figure) and
returns the figure; :func:`save` writes it as PNG and PDF. ``vibrobox plot`` calls exactly
these::

    import vibrobox.plots as vp

    fig = vp.profiles("runs/bed")                       # density and kinetic energy against z
    fig = vp.series(result)                             # energies against time
    fig = vp.snapshot("runs/bed", frame=-1)             # the last snapshot, to scale
    fig = vp.sweep("runs/sweep", x="piston.frequency", y="lid_pressure",
                   hue="system.layers")                 # with error bars from lid_pressure_err
    vp.save(fig, "plots/pressure")                      # plots/pressure.png and .pdf

matplotlib is imported inside the functions only (the rest of the package never loads it), and
always with its non-interactive Agg canvas, so plotting works without a display.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from vibrobox.units import label, unit

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from vibrobox.result import Result

__all__ = ["RUN_KINDS", "PlotError", "profiles", "save", "series", "snapshot", "sweep",
           "sweep_keys"]

#: What ``vibrobox plot RUN_DIR KIND`` draws; ``velocities`` and ``fields`` need data that
#: runs do not record yet.
RUN_KINDS: tuple[str, ...] = ("profiles", "series", "snapshot", "velocities", "fields")


class PlotError(ValueError):
    """A plot cannot be drawn: a key the table does not have, data the run does not hold."""


def _new_axes(count: int = 1, *, width: float = 6.4, height: float = 4.0,
              sharey: bool = False) -> tuple[Figure, list[Axes]]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, count, sharey=sharey, squeeze=False)[0]
    return fig, list(axes)


def _axes(ax: Axes | Sequence[Axes] | None, count: int, **kw: Any) -> tuple[Figure, list[Axes]]:
    if ax is None:
        return _new_axes(count, **kw)
    axes = [ax] if not isinstance(ax, Sequence) else list(ax)
    if len(axes) != count:
        raise PlotError(f"this plot draws {count} panels; pass {count} axes (got {len(axes)})")
    fig = axes[0].get_figure()
    assert fig is not None
    return fig, axes  # type: ignore[return-value]


def _run_tables(source: Result | str | Path) -> tuple[Any, pd.DataFrame, pd.DataFrame,
                                                      pd.DataFrame, str]:
    """(config, time series, profiles, phase profiles, a name) of a Result or a run directory."""
    if isinstance(source, (str, Path)):
        from vibrobox.result import load_run

        result = load_run(source, snapshots=False)
        name = Path(source).name
    else:
        result, name = source, ""
    return (result.config, result.timeseries, result.profiles, result.profiles_phase, name)


def profiles(source: Result | str | Path, ax: Axes | Sequence[Axes] | None = None, *,
             quantities: Sequence[str] = ("density", "kinetic_energy")) -> Figure:
    """The time-averaged height profiles of a run: each quantity (a column of
    profiles.parquet) across, height z up, one panel each; the piston's range and the lid
    marked.

    Args:
        source: a :class:`Result` or a run directory.
        ax: the axes to draw into, one per quantity (a single Axes for one quantity).
        quantities: columns of ``profiles.parquet``.
    """
    cfg, _, prof, _, name = _run_tables(source)
    for q in quantities:
        if q not in prof.columns or q == "z":
            allowed = ", ".join(c for c in prof.columns if c != "z")
            raise PlotError(f"profile quantity {q!r}: allowed: {allowed}")
    fig, axes = _axes(ax, len(quantities), width=3.4 * len(quantities) + 0.6, height=4.2,
                      sharey=True)
    r = cfg.resolved
    for a, q in zip(axes, quantities):
        a.plot(prof[q], prof["z"], color="C0", lw=1.6)
        a.set_xlabel(label(q))
        a.set_xlim(left=0)
        if r.has_piston:
            a.axhspan(-r.amplitude, 0.0, color="0.85", zorder=0,
                      label="piston's stroke")
        if cfg.boundary.z != "periodic":
            a.axhline(r.height, color="0.3", lw=1.2, label="lid" if r.has_piston else
                      "top wall")
        a.grid(alpha=0.3)
    axes[0].set_ylabel(label("z"))
    axes[0].legend(loc="lower right", fontsize=8)
    if name:
        fig.suptitle(f"{name}: profiles over the measurement", fontsize=10)
    return fig


def series(source: Result | str | Path, ax: Axes | None = None, *,
           quantities: Sequence[str] = ("kinetic_energy", "potential_energy")) -> Figure:
    """Columns of the time series against time, warm-up shaded.

    Args:
        source: a :class:`Result` or a run directory.
        quantities: columns of ``timeseries.parquet`` (they share the y axis, so give ones of
            one unit).
    """
    _, ts, _, _, name = _run_tables(source)
    for q in quantities:
        if q not in ts.columns or q in ("time", "measuring"):
            allowed = ", ".join(c for c in ts.columns if c not in ("time", "measuring"))
            raise PlotError(f"time-series quantity {q!r}: allowed: {allowed}")
    fig, (a,) = _axes(ax, 1, width=7.0, height=3.8)
    t = ts["time"].to_numpy()
    for i, q in enumerate(quantities):
        a.plot(t, ts[q].to_numpy(dtype=float), lw=1.0, color=f"C{i}", label=q)
    measuring = ts["measuring"].to_numpy(dtype=bool)
    if measuring.any() and not measuring.all():
        a.axvspan(t[0], t[np.argmax(measuring)], color="0.9", zorder=0, label="warm-up")
    a.set_xlabel(label("time"))
    units = {_unit_or_blank(q) for q in quantities}
    common = units.pop() if len(units) == 1 else ""
    a.set_ylabel(", ".join(quantities) + (f" [{common}]" if common else ""))
    a.grid(alpha=0.3)
    a.legend(fontsize=8, loc="best")
    if name:
        a.set_title(f"{name}: time series", fontsize=10)
    return fig


def snapshot(source: str | Path, frame: int = -1, *, color: str = "speed",
             projection: str = "xz", width_px: int = 1280) -> Figure:
    """One snapshot of a run directory, drawn as the movie draws it (:mod:`vibrobox.movie`):
    disks to scale, the walls at their heights, time and phase, periodic images."""
    from vibrobox.movie import PROJECTIONS, MovieError, Scene, _color_scale, _open_run

    try:
        cfg, frames = _open_run(source)
        if projection not in PROJECTIONS:
            raise MovieError(f"unknown projection {projection!r}; allowed: "
                             f"{', '.join(PROJECTIONS)}")
        scene = Scene(cfg, PROJECTIONS[projection], color, _color_scale(frames, color),
                      width_px=width_px)
        k = frame % len(frames)
        scene.update(frames[k], k, len(frames))
    except MovieError as exc:
        raise PlotError(str(exc)) from None
    return scene.figure


def sweep_keys(table: pd.DataFrame) -> tuple[list[str], list[str]]:
    """The keys a sweep plot may use: (parameters for ``x`` and ``hue``, values for ``y``)."""
    from vibrobox.sweep.table import PARAMETER_COLUMNS, POINT_COLUMNS, TIMING_COLUMNS

    params = [c for c in PARAMETER_COLUMNS if c in table.columns]
    values = [c for c in table.columns
              if c not in PARAMETER_COLUMNS and c not in POINT_COLUMNS
              and c not in TIMING_COLUMNS and not c.endswith("_err")
              and pd.api.types.is_numeric_dtype(table[c])]
    return params, values


def sweep(source: pd.DataFrame | str | Path, *, x: str, y: str, hue: str | None = None,
          ax: Axes | None = None) -> Figure:
    """A summary value of a sweep's finished points against a parameter, one line per value
    of ``hue``, with error bars from the ``{y}_err`` column when the table has it.

    Args:
        source: the results table (``vb.load_sweep``) or the sweep's directory.
        x, hue: parameter columns (config keys such as ``piston.frequency``, or derived ones
            such as ``piston_speed``, ``gamma``).
        y: a summary value (``lid_pressure``, ``temperature``, ...).

    Raises:
        PlotError: a key the table does not have, naming the allowed ones.
    """
    if isinstance(source, pd.DataFrame):
        table, name = source, ""
    else:
        from vibrobox.sweep import load_sweep

        table, name = load_sweep(source, verify=False), Path(source).name
    params, values = sweep_keys(table)
    for option, key, allowed in (("--x", x, params), ("--hue", hue, params),
                                 ("--y", y, values)):
        if key is not None and key not in allowed:
            raise PlotError(f"{option} {key!r}: allowed: {', '.join(allowed)}")
    done = table[table["status"] == "done"] if "status" in table.columns else table
    if done.empty:
        raise PlotError("the sweep has no finished points to plot")
    fig, (a,) = _axes(ax, 1, width=6.4, height=4.4)
    groups = [(None, done)] if hue is None else list(done.groupby(hue, sort=True))
    err = f"{y}_err"
    for i, (value, group) in enumerate(groups):
        g = group.sort_values(x)
        yerr = g[err].to_numpy(dtype=float) if err in g.columns else None
        if yerr is not None and not np.isfinite(yerr).any():
            yerr = None
        text = None if hue is None else f"{hue} = {_fmt(value)}"
        a.errorbar(g[x].to_numpy(dtype=float), g[y].to_numpy(dtype=float), yerr=yerr,
                   marker="o", ms=4, lw=1.2, capsize=3, color=f"C{i % 10}", label=text)
    a.set_xlabel(label(x))
    a.set_ylabel(label(y))
    a.grid(alpha=0.3)
    if hue is not None:
        a.legend(fontsize=8, title=None)
    if name:
        a.set_title(f"{name}: {y} against {x}", fontsize=10)
    return fig


def _unit_or_blank(name: str) -> str:
    try:
        return unit(name)
    except KeyError:
        return ""


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}" if math.isfinite(value) else "nan"
    return str(value)


def save(fig: Figure, stem: str | Path, *, dpi: int = 150) -> list[Path]:
    """Write ``fig`` as ``STEM.png`` and ``STEM.pdf`` (a ``.png`` or ``.pdf`` suffix of
    ``stem`` is dropped), creating the directory; returns the two paths."""
    from vibrobox.io.atomic import write_with

    stem = Path(stem)
    if stem.suffix.lower() in (".png", ".pdf"):
        stem = stem.with_suffix("")
    stem.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for fmt in ("png", "pdf"):
        path = stem.with_name(f"{stem.name}.{fmt}")

        def draw(tmp: Path, fmt: str = fmt) -> None:
            fig.savefig(tmp, dpi=dpi, format=fmt)

        write_with(path, draw)
        written.append(path)
    return written
