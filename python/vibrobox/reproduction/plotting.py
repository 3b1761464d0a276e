"""Drawing helpers shared by the targets (matplotlib, Agg backend). matplotlib is imported
inside the functions, so that the targets' tables and claims load without it."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from vibrobox.io.atomic import write_with
from vibrobox.reproduction.context import Context, done

__all__ = ["LABELS", "SYMBOLS", "by_frequency_panels", "freq_colors", "pressure_panels", "pyplot",
           "save"]

#: Fig. 4's symbols: T diamond, N_c star, dI triangle, P circle.
SYMBOLS = {"T": "D", "N_c": "*", "dI": "^", "P": "o"}
LABELS = {"T": r"$T$", "N_c": r"$N_c$", "dI": r"$\Delta I$", "P": r"$P$"}


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend, with the reproduction's style."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.titlesize": 10, "legend.fontsize": 7,
                         "figure.dpi": 100, "savefig.bbox": "tight"})
    return plt


def save(ctx: Context, fig: Any, stem: str) -> None:
    """``OUT/STEM.png`` and ``OUT/STEM.pdf``, each written atomically; the figure is closed."""
    plt = pyplot()
    for kind in ("png", "pdf"):
        def write(path: Path, kind: str = kind) -> None:
            fig.savefig(path, dpi=150, format=kind)

        write_with(ctx.out / f"{stem}.{kind}", write)
    plt.close(fig)


def freq_colors(freqs: Sequence[float]) -> dict[float, Any]:
    """A viridis colour per frequency, low to high."""
    cmap = pyplot().get_cmap("viridis")
    lo, hi = min(freqs), max(freqs)
    return {f: cmap(0.0 if hi == lo else (f - lo) / (hi - lo) * 0.9) for f in freqs}


def pressure_panels(ctx: Context, tables: Sequence[tuple[str, pd.DataFrame]], stem: str,
                    title: str, colour_by: str = "piston.frequency",
                    label: str | Callable[[Any], str] = "f = {:.0f} Hz", logy: bool = False,
                    ncols: int | None = None) -> None:
    """P(n), one panel per table, one curve per value of ``colour_by``."""
    plt = pyplot()
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    ncols = ncols or len(tables)
    nrows = math.ceil(len(tables) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 3.0 * nrows), squeeze=False,
                             layout="constrained")
    for ax, (name, table) in zip(axes.flat, tables):
        rows = done(table)
        keys = sorted(rows[colour_by].unique())
        colours = freq_colors(keys) if len(keys) > 1 else {keys[0]: "k"} if keys else {}
        for k in keys:
            g = rows[rows[colour_by] == k].sort_values("system.layers")
            ax.errorbar(g["system.layers"], g["lid_pressure"], yerr=g["lid_pressure_err"],
                        color=colours[k], marker="o", ms=2.5, lw=1, capsize=0,
                        label=label(k) if callable(label) else label.format(k))
        ax.set_xlabel("layers $n$")
        ax.set_ylabel("lid pressure $P$ [N/m]")
        if logy:
            ax.set_yscale("log")
        ax.set_title(name)
        if len(keys) > 5:
            # Many curves (the frequencies): a colour bar reads better than a legend.
            sm = ScalarMappable(norm=Normalize(min(keys), min(keys) + (max(keys) - min(keys))
                                               / 0.9), cmap=plt.get_cmap("viridis"))
            bar = fig.colorbar(sm, ax=ax, pad=0.01)
            bar.set_label(colour_by.split(".")[-1] + (" [Hz]" if "frequency" in colour_by
                                                      else ""))
            bar.ax.set_ylim(min(keys), max(keys))
        else:
            ax.legend(ncol=2, frameon=False)
    for ax in list(axes.flat)[len(tables):]:
        ax.set_visible(False)
    fig.suptitle(title)
    save(ctx, fig, stem)


def by_frequency_panels(ctx: Context, table: pd.DataFrame, key: str,
                        label: str | Callable[[Any], str], stem: str, title: str,
                        logy: bool = False) -> None:
    """P(n), one panel per frequency, one curve per value of ``key``."""
    freqs = sorted(done(table)["piston.frequency"].unique())
    panels = [(f"f = {f:g} Hz", table[table["piston.frequency"] == f]) for f in freqs]
    pressure_panels(ctx, panels, stem, title, colour_by=key, label=label, logy=logy)
