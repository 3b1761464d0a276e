"""The box width L (Sec. III C): P(n) for L = 10, 20, 40 cm with r(v), and whether the
width matters."""

from __future__ import annotations

import numpy as np
import pandas as pd

from vibrobox.reproduction.context import Context, Derived, done
from vibrobox.reproduction.plotting import by_frequency_panels

__all__ = ["WIDTHS", "claims", "draw", "tables"]

#: The widths compared with L = 20 cm [m].
WIDTHS = (0.10, 0.40)


def tables(ctx: Context) -> Derived:
    """``width-changes``: the relative change of P from L = 20 cm, and in standard errors, per
    point at L = 10 and 40 cm."""
    rows_done = done(ctx.tables["width"])
    keep = ["system.layers", "piston.frequency", "system.width", "lid_pressure",
            "lid_pressure_err"]
    ref = rows_done[np.isclose(rows_done["system.width"], 0.20)][keep]
    rows = []
    for w in WIDTHS:
        other = rows_done[np.isclose(rows_done["system.width"], w)][keep]
        both = other.merge(ref, on=["system.layers", "piston.frequency"], suffixes=("", "_r"))
        if both.empty:
            continue
        rel = both["lid_pressure"] / both["lid_pressure_r"] - 1
        sig = rel / np.hypot(both["lid_pressure_err"] / both["lid_pressure_r"],
                             both["lid_pressure_err_r"] / both["lid_pressure_r"])
        rows.append(both.assign(rel_change=rel, sigmas=sig)[
            ["system.layers", "piston.frequency", "system.width", "rel_change", "sigmas"]])
    return {"width-changes": pd.concat(rows, ignore_index=True) if rows else None}


def claims(ctx: Context, derived: Derived) -> None:
    """L = 10 and 40 cm change nothing significant."""
    changes = derived["width-changes"]
    notes, worst_pct = [], 0.0
    for w in WIDTHS:
        if changes is None:
            break
        at = changes[np.isclose(changes["system.width"], w)]
        if at.empty:
            continue
        rel = at["rel_change"].abs()
        n_worst = at.loc[rel.idxmax(), "system.layers"]
        notes.append(f"L = {100 * w:g} cm: |ΔP/P| median {rel.median():.1%}, max "
                     f"{rel.max():.1%} (at n = {n_worst:g})")
        worst_pct = max(worst_pct, float(rel.quantile(0.9)))
    ctx.claim("L = 10 and 40 cm change nothing significant", "; ".join(notes),
              "agrees" if worst_pct < 0.1 else "partly" if worst_pct < 0.25 else "disagrees",
              key="width", note="criterion: 90 % of the points within 10 % of L = 20 cm")


def draw(ctx: Context, derived: Derived) -> None:
    """``width.png``/``.pdf``: P(n) per frequency, one curve per width."""
    by_frequency_panels(ctx, ctx.tables["width"], "system.width",
                        lambda w: f"L = {100 * w:g} cm", "width",
                        "Box width: P(n) for L = 10, 20, 40 cm, r(v)")
