"""The lid gap h − h0 (Sec. III C): P(n) for gaps of 5 … 50 mm with r(v); where its maximum
is and how high, and the paper's claims about them."""

from __future__ import annotations

import numpy as np

from vibrobox import analysis as an
from vibrobox.reproduction.context import Context, Derived
from vibrobox.reproduction.plotting import by_frequency_panels

__all__ = ["claims", "draw", "tables"]


def tables(ctx: Context) -> Derived:
    """``gap-maxima``: the maximum of P(n) over n ≤ 4 per frequency and gap."""
    # As for Fig. 2: the maximum near n = 1, below the resonance region n >= 4.
    return {"gap-maxima": an.pressure_maxima(ctx.tables["gap"],
                                             by=("piston.frequency", "boundary.lid_gap"),
                                             n_upto=4.0)}


def claims(ctx: Context, derived: Derived) -> None:
    """A larger gap moves the maximum to smaller n and lowers it; at 5 mm it disappears."""
    m = derived["gap-maxima"]
    notes, shifts, lowers = [], [], []
    for f, g in m.groupby("piston.frequency"):
        g = g.sort_values("boundary.lid_gap")
        big = g[g["boundary.lid_gap"] >= 0.010]
        shifts.append(bool(np.all(np.diff(big["n_max"]) <= 0)))
        lowers.append(bool(np.all(np.diff(big["p_max"]) < 0)))
        notes.append(f"f = {f:g} Hz: " + ", ".join(
            f"{1e3 * gap:g} mm → n = {n:g}, P = {p:.3g}"
            for gap, n, p in zip(g["boundary.lid_gap"], g["n_max"], g["p_max"])))
    ctx.claim("a larger gap moves the maximum of P(n) to smaller n and lowers it "
              "(10 … 50 mm)", "maximum over n ≤ 4: " + "; ".join(notes),
              "agrees" if all(shifts) and all(lowers) else
              ("partly" if any(shifts) or any(lowers) else "disagrees"), key="gap.shift",
              note=f"n_max non-increasing with the gap at {sum(shifts)} of {len(shifts)} f; "
                   f"P_max decreasing at {sum(lowers)} of {len(lowers)} f")
    five = m[np.isclose(m["boundary.lid_gap"], 0.005)]
    if len(five):
        gone = (~five["interior"]) | (five["drop_after"] > 0.9)
        ctx.claim("at h − h0 = 5 mm the maximum disappears",
                  "5 mm: " + ", ".join(f"f = {f:g}: n_max = {n:g}, P(n_largest)/P_max = {d:.2f}"
                                       for f, n, d in zip(five["piston.frequency"],
                                                          five["n_max"], five["drop_after"])),
                  "agrees" if gone.all() else ("partly" if gone.any() else "disagrees"),
                  key="gap.5mm",
                  note="criterion: over n ≤ 4, the largest P is at an end of the n grid, or "
                       "P at n = 4 is within 10 % of it")


def draw(ctx: Context, derived: Derived) -> None:
    """``gap.png``/``.pdf``: P(n) per frequency, one curve per gap."""
    by_frequency_panels(ctx, ctx.tables["gap"], "boundary.lid_gap",
                        lambda g: f"h − h0 = {1e3 * g:g} mm", "gap",
                        "Lid gap: P(n) for h − h0 = 5 … 50 mm, r(v)")
