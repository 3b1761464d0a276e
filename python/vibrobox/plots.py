"""Plots of a run and of a sweep, with labelled axes and units (:mod:`vibrobox.units`).

Each function takes a run (a :class:`~vibrobox.result.Result` or its directory) or a sweep (its
results table or its directory), draws into ``ax`` when given (else into a new figure) and
returns the figure; :func:`save` writes it as PNG and PDF. ``vibrobox plot`` calls exactly
these::

    import vibrobox.plots as vp

    fig = vp.profiles("runs/bed")                       # density and kinetic energy against z
    fig = vp.series(result)                             # energies against time
    fig = vp.snapshot("runs/bed", frame=-1)             # the last snapshot, to scale
    fig = vp.velocities("runs/bed", band=None)          # P(v), log scale, Maxwellian overlaid
    fig = vp.fields("runs/bed", phase=None)             # density map with velocity arrows
    fig = vp.sweep("runs/sweep", x="piston.frequency", y="lid_pressure",
                   hue="system.layers")                 # with error bars from lid_pressure_err
    vp.save(fig, "plots/pressure")                      # plots/pressure.png and .pdf

matplotlib is imported inside the functions only (the rest of the package never loads it), and
always with its non-interactive Agg canvas, so plotting works without a display.
"""

from __future__ import annotations

import math
import textwrap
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

__all__ = ["RUN_KINDS", "PlotError", "fields", "profiles", "save", "series", "snapshot",
           "sweep", "sweep_keys", "velocities"]

#: What ``vibrobox plot RUN_DIR KIND`` draws (``velocities`` and ``fields`` need a run that
#: recorded them: ``output.velocity_histograms``, ``output.fields``).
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
    marked (an open top has no lid: nothing is drawn there).

    Args:
        source: a :class:`Result` or a run directory.
        ax: the axes to draw into, one per quantity (a single Axes for one quantity).
        quantities: columns of ``profiles.parquet``.
    """
    cfg, _, prof, _, name = _run_tables(source)
    for q in quantities:
        if q not in prof.columns or q in ("z", "species"):
            allowed = ", ".join(c for c in prof.columns if c not in ("z", "species"))
            raise PlotError(f"profile quantity {q!r}: allowed: {allowed}")
    fig, axes = _axes(ax, len(quantities), width=3.4 * len(quantities) + 0.6, height=4.2,
                      sharey=True)
    r = cfg.resolved
    # Every particle, and for a mixture each species too (a file from before species existed
    # has no species column: it is all particles).
    groups = (list(prof.groupby("species", sort=False)) if "species" in prof.columns
              else [("all", prof)])
    # A mixture's densities are drawn per particle of each group (density / N_s), so that one
    # intruder's profile shows beside a bed's hundreds.
    counts = {"all": r.particles, **{sp["name"]: sp["particles"] for sp in r.species}}
    mixture = len(groups) > 1
    for a, q in zip(axes, quantities):
        per_particle = mixture and q == "density"
        for k, (species, rows) in enumerate(groups):
            x = rows[q] / counts.get(str(species), 1) if per_particle else rows[q]
            a.plot(x, rows["z"], color=f"C{k}", lw=1.6 if k == 0 else 1.2,
                   label=("all particles" if mixture else None) if species == "all"
                   else str(species))
        unit = "1/m³" if r.dimensions == 3 else "1/m²"
        a.set_xlabel(f"density / N of each species [{unit}]" if per_particle else label(q))
        a.set_xlim(left=0)
        if r.has_piston:
            a.axhspan(-r.amplitude, 0.0, color="0.85", zorder=0,
                      label="piston's stroke")
        if cfg.boundary.z in ("piston-lid", "walls"):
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
    from vibrobox.movie import PROJECTIONS, MovieError, Scene, _color_scale, _open_run, view_top

    try:
        cfg, frames = _open_run(source)
        if projection not in PROJECTIONS:
            raise MovieError(f"unknown projection {projection!r}; allowed: "
                             f"{', '.join(PROJECTIONS)}")
        scene = Scene(cfg, PROJECTIONS[projection], color, _color_scale(frames, color),
                      width_px=width_px, top=view_top(cfg, frames))
        k = frame % len(frames)
        scene.update(frames[k], k, len(frames))
    except MovieError as exc:
        raise PlotError(str(exc)) from None
    return scene.figure


def _run_result(source: Result | str | Path) -> tuple[Result, str]:
    """A Result (a run directory read back without its snapshots) and a name for titles."""
    if isinstance(source, (str, Path)):
        from vibrobox.result import load_run

        return load_run(source, snapshots=False), Path(source).name
    return source, ""


def _maxwell_speed(x: np.ndarray, dimensions: int) -> np.ndarray:
    """The Maxwell distribution of the speed in units of its rms, x = |v| / sqrt(<|v|^2>):
    2 x exp(-x^2) in 2D, sqrt(54/pi) x^2 exp(-3 x^2 / 2) in 3D."""
    if dimensions == 3:
        return np.sqrt(54.0 / np.pi) * x**2 * np.exp(-1.5 * x**2)
    return 2.0 * x * np.exp(-(x**2))


def velocities(source: Result | str | Path, ax: Axes | Sequence[Axes] | None = None, *,
               band: int | None = None) -> Figure:
    """The velocity distributions of a run, on a log scale against the velocity in units of
    its spread, the Maxwellian overlaid: left each component c = v - <v> over its rms
    sigma = sqrt(<c^2>) (the Gaussian exp(-x^2/2)/sqrt(2 pi)), right the speed |v| over
    v_rms = sqrt(<|v|^2>) (the d-dimensional Maxwell speed distribution). Densities are scaled
    by the same unit, so every curve integrates to one; each component's sigma and kurtosis
    are in the legend and, for the whole box, the summary's a2 with its error in the title.

    Args:
        source: a :class:`Result` or a run directory recorded with
            ``output.velocity_histograms``.
        ax: two axes to draw into.
        band: None for the whole box, else the height band (0 at the bottom).

    Raises:
        PlotError: the run has no velocity histograms, or no band ``band``.
    """
    result, name = _run_result(source)
    table = result.velocities
    if table is None:
        raise PlotError("this run has no velocity histograms: run it with "
                        "output.velocity_histograms = true")
    bands = sorted(int(b) for b in table["band"].unique() if b >= 0)
    key = -1 if band is None else band
    if key not in (-1, *bands):
        raise PlotError(f"band {band!r}: allowed: {', '.join(map(str, bands))} (or none for "
                        f"the whole box)")
    rows = table[table["band"] == key]
    dims = result.config.resolved.dimensions
    fig, (left, right) = _axes(ax, 2, width=10.0, height=4.4)
    drawn: list[np.ndarray] = []

    def draw(a: Axes, g: pd.DataFrame, centre: float, unit: float, **style: Any) -> None:
        keep = g["count"].to_numpy() > 0
        if unit > 0 and keep.any():
            y = g["density"].to_numpy()[keep] * unit
            a.plot((g["v"].to_numpy()[keep] - centre) / unit, y, ms=3, lw=0.8, **style)
            drawn.append(y)

    x = np.linspace(-8.0, 8.0, 801)
    left.plot(x, np.exp(-0.5 * x**2) / np.sqrt(2.0 * np.pi), "k--", lw=1.2,
              label="Maxwellian", zorder=3)
    styles = {"vx": ("C0", "o"), "vy": ("C2", "^"), "vz": ("C3", "s")}
    for comp in ("vx", "vy", "vz"):
        g = rows[rows["component"] == comp]
        if g.empty:
            continue
        sigma = math.sqrt(max(float(g["variance"].iloc[0]), 0.0))
        colour, marker = styles[comp]
        draw(left, g, float(g["mean"].iloc[0]), sigma, color=colour, marker=marker,
             label=f"{comp}: σ = {sigma:.3g} m/s, kurtosis {float(g['kurtosis'].iloc[0]):.2f}")
    left.set_xlabel("c / σ      (c = v − ⟨v⟩ and σ² = ⟨c²⟩, per component)")
    left.set_ylabel("σ P(c)")
    left.set_title("velocity components", fontsize=10)
    g = rows[rows["component"] == "speed"]
    rms = math.sqrt(max(float(g["variance"].iloc[0]) + float(g["mean"].iloc[0]) ** 2, 0.0))
    xs = np.linspace(0.0, 8.0, 801)
    right.plot(xs, _maxwell_speed(xs, dims), "k--", lw=1.2, label=f"Maxwellian ({dims}D)",
               zorder=3)
    draw(right, g, 0.0, rms, color="C1", marker="o", label=f"|v|: v_rms = {rms:.3g} m/s")
    right.set_xlabel("|v| / v_rms      (v_rms² = ⟨|v|²⟩)")
    right.set_ylabel("v_rms P(|v|)")
    right.set_title("speed", fontsize=10)
    values = np.concatenate(drawn) if drawn else np.array([1e-3, 1.0])
    # Room above the peak for the legends.
    bottom, top = 0.3 * float(values.min()), 30.0 * float(values.max())
    extent = [float(np.abs(line.get_xdata()).max()) for a in (left, right)
              for line in a.get_lines()[1:]] or [5.0]
    for a in (left, right):
        a.set_yscale("log")
        a.set_ylim(bottom, top)
        a.grid(alpha=0.3, which="major")
        a.legend(fontsize=8, loc="upper left" if a is left else "upper right")
    reach = min(max(extent) * 1.05, 8.0)
    left.set_xlim(-reach, reach)
    right.set_xlim(0.0, reach)
    first = rows.iloc[0]
    where = ("whole box" if key == -1 else
             f"band {key}: {_mm(float(first['z_min']))} ≤ z < {_mm(float(first['z_max']))}")
    outside = int(rows["outside"].max())
    parts = [p for p in (name, where) if p]
    if key == -1 and "sonine_a2" in result.summary:
        a2, a2_err = result.summary["sonine_a2"], result.summary.get("sonine_a2_err")
        err = (f" ± {a2_err:.2g}" if isinstance(a2_err, float) and math.isfinite(a2_err)
               else "")
        parts.append(f"Sonine a₂ = {a2:.3g}{err}")
    parts.append(f"{int(first['samples']):,} particle-samples"
                 + (f", {outside:,} outside the bins" if outside else ""))
    fig.suptitle(" — ".join(parts), fontsize=10)
    return fig


def _superscript(n: int) -> str:
    return str(n).translate(str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹"))


def _mm(z: float) -> str:
    """A height in mm, with a true minus sign."""
    return f"{z * 1e3:.3g} mm".replace("-", "−")


def fields(source: Result | str | Path, ax: Axes | None = None, *,
           phase: float | None = None, quantity: str = "density") -> Figure:
    """A run's coarse-grained fields over the box (x across, z up, to scale): a map of
    ``quantity`` (the number density by default, or ``temperature``, ``vx``, ...) with the
    mean velocity as arrows, the piston and the lid marked. In 3D the fields are averages
    over y.

    Arrows (and the map of any quantity but the density) are drawn where a cell's values are
    more than a few grains': in the cells that held at least 100 particle-samples over the
    measurement (the time average; the title gives the arrows' typical standard error, so that
    noise reads as noise) or 30 at that phase; the others are left blank. The time average
    marks the piston's stroke; a phase draws the piston at its height then (from the time
    series).

    Args:
        source: a :class:`Result` or a run directory recorded with ``output.fields``.
        phase: None for the time average, else the piston phase in [0, 1) (the nearest phase
            bin is drawn).
        quantity: the column mapped in colour.

    Raises:
        PlotError: the run has no fields, no phase bins, or no column ``quantity``.
    """
    result, name = _run_result(source)
    grid = result.config.output.fields
    if result.fields is None or grid is None:
        raise PlotError("this run has no fields: run it with output.fields = [nx, nz]")
    cfg = result.config
    r = cfg.resolved
    nx, nz = grid
    from vibrobox.result import profile_range

    z_lo, top = profile_range(cfg, result.summary)
    width = cfg.system.width
    depth = r.depth if r.dimensions == 3 and r.depth is not None else 1.0
    volume = width / nx * (top - z_lo) / nz * depth
    table = result.fields
    piston: float | None = None
    ts = result.timeseries
    measured = ts[ts["measuring"]]
    samples_in = len(measured)
    if phase is None:
        title = "time-averaged"
        # A near-empty cell's mean velocity is a few grains': 100 particle-samples at least.
        least = 100
        shown = table["density"].to_numpy() * volume * samples_in >= least
        errors = np.hypot(table["vx_err"].to_numpy(), table["vz_err"].to_numpy())[shown]
        typical = float(np.nanmedian(errors)) if np.isfinite(errors).any() else math.nan
        why = ("arrows: mean velocity in the cells that held 100 particle-samples or more; "
               f"its standard error there is typically {typical:.2g} m/s")
    else:
        fp = result.fields_phase
        if fp is None or fp.empty:
            raise PlotError("this run has no phase-resolved fields (it had no phase bins)")
        phases = np.unique(fp["phase"].to_numpy())
        dist = np.abs(((phases - float(phase)) + 0.5) % 1.0 - 0.5)
        chosen = float(phases[int(np.argmin(dist))])
        table = fp[fp["phase"] == chosen]
        title = f"piston phase {chosen:.3f}"
        bins = len(phases)
        at = ((measured["piston_phase"].to_numpy() * bins + 0.5).astype(int) % bins
              == int(round(chosen * bins)) % bins)
        samples = samples_in = int(at.sum())
        if r.has_piston and samples:
            piston = float(np.mean(measured["piston_z"].to_numpy()[at]))
        least = 30
        shown = table["density"].to_numpy() * volume * samples >= least
        why = "arrows: mean velocity where the cell held 30 particle-samples or more"
    allowed = [c for c in table.columns if c not in ("x", "z", "phase")
               and not c.endswith("_err")]
    if quantity not in allowed:
        raise PlotError(f"field quantity {quantity!r}: allowed: {', '.join(allowed)}")
    # The drawing starts one cell below the lowest row holding 1 % of the densest cell's
    # particles: the bottom of a piston's stroke is mostly empty, and would take half the
    # picture of a shallow bed.
    rows = table["density"].to_numpy().reshape(nz, nx).max(axis=1)
    filled = np.flatnonzero(rows >= 0.01 * rows.max()) if rows.max() > 0 else np.array([0])
    dz = (top - z_lo) / nz
    view_lo = z_lo + max(int(filled[0]) - 1, 0) * dz
    aspect = (top - view_lo) / width
    height_in = min(max(8.4 * aspect + 1.2, 2.6), 9.0)
    fig, (a,) = _axes(ax, 1, width=10.0, height=height_in)
    values = table[quantity].to_numpy().copy()
    if quantity != "density":
        # A velocity or temperature of a near-empty cell is a few grains': left blank.
        values[table["density"].to_numpy() * volume * samples_in < least] = np.nan
    values = values.reshape(nz, nx)
    signed = quantity in ("vx", "vy", "vz")
    unit = {"density": "1/m³" if r.dimensions == 3 else "1/m²", "vx": "m/s", "vy": "m/s",
            "vz": "m/s"}.get(quantity, "J")
    if unit == "J" and np.isfinite(values).any() and np.nanmax(np.abs(values)) > 0:
        power = int(math.floor(math.log10(float(np.nanmax(np.abs(values))))))
        values = values / 10.0**power
        unit = f"10{_superscript(power)} J"
    limit = float(np.nanmax(np.abs(values))) if signed and np.isfinite(values).any() else None
    mesh = a.pcolormesh(np.linspace(0.0, width, nx + 1), np.linspace(z_lo, top, nz + 1),
                        np.ma.masked_invalid(values), cmap="RdBu_r" if signed else "viridis",
                        shading="flat", vmin=-limit if limit else (0.0 if quantity == "density"
                                                                    else None), vmax=limit)
    names = {"density": "number density", "temperature": "temperature (motion about u)"}
    cax = a.inset_axes((1.012, 0.0, 0.018, 1.0))
    fig.colorbar(mesh, cax=cax,
                 label=f"{names.get(quantity, quantity.replace('_', ' '))} [{unit}]")
    x, z = table["x"].to_numpy(), table["z"].to_numpy()
    u, w = table["vx"].to_numpy(), table["vz"].to_numpy()
    shown &= np.isfinite(u) & np.isfinite(w)
    if shown.any():
        speed = np.hypot(u[shown], w[shown])
        ref = float(np.percentile(speed, 90)) or float(speed.max()) or 1.0
        cell = min(width / nx, (top - z_lo) / nz)
        q = a.quiver(x[shown], z[shown], u[shown], w[shown], color="white",
                     edgecolor="black", linewidth=0.4, angles="xy", scale_units="xy",
                     scale=ref / (0.9 * cell), width=0.0025, zorder=3)
        key_speed = float(f"{ref:.1g}")
        # Below the colour bar, clear of the title and of the arrows.
        a.quiverkey(q, 1.03, -0.06, key_speed, f"{key_speed:g} m/s", labelpos="E",
                    coordinates="axes", fontproperties={"size": 8})
    if piston is not None:
        a.axhspan(z_lo, piston, color="0.55", zorder=2, label="piston")
    elif r.has_piston:
        a.axhspan(z_lo, 0.0, facecolor="none", edgecolor="0.6", hatch="//", lw=0.0,
                  zorder=2, label="piston's stroke")
        a.axhline(0.0, color="0.6", lw=0.8, zorder=2)
    if cfg.boundary.z in ("piston-lid", "walls"):
        a.axhline(top, color="0.2", lw=2.5, zorder=2, label="lid" if r.has_piston else
                  "top wall")
    a.set_xlim(0.0, width)
    a.set_ylim(view_lo, top)
    a.set_aspect("equal")
    from matplotlib.ticker import MaxNLocator

    a.xaxis.set_major_locator(MaxNLocator(5))  # a narrow box's ticks would run together
    a.set_xlabel(label("x"))
    a.set_ylabel(label("z"))
    what = f"{nx} × {nz} cells" + (", averaged over y" if r.dimensions == 3 else "")
    head = " — ".join(p for p in (name, f"{names.get(quantity, quantity)}, {title}", what) if p)
    # Wrapped to the axes' width (equal aspect: a tall box is narrow), about 13 characters of
    # 9-point text per inch.
    chars = max(36, int(13 * min(8.4, (height_in - 1.2) / aspect)))
    a.set_title("\n".join(textwrap.fill(t, chars) for t in (head, why)), fontsize=9, loc="left")
    return fig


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
            # Tight: no empty margins around a narrow box, nothing drawn outside cut off.
            fig.savefig(tmp, dpi=dpi, format=fmt, bbox_inches="tight", pad_inches=0.1)

        write_with(path, draw)
        written.append(path)
    return written
