"""Rough disks (Sec. III C): P(n) for r = 0.95 and tangential restitutions r_t = −1 … 1;
the slopes of P(n) at large n, and the paper's claims about them."""

from __future__ import annotations

import math

import pandas as pd

from vibrobox import analysis as an
from vibrobox.reproduction.context import Context, Derived, done
from vibrobox.reproduction.plotting import by_frequency_panels

__all__ = ["claims", "draw", "tables"]


def _slope_large_n(rows: pd.DataFrame, n_from: float = 2.0, n_to: float = math.inf) -> float:
    """d ln P / d ln n over n_from ≤ n ≤ n_to (NaN with fewer than two points)."""
    g = rows[(rows["system.layers"] >= n_from) & (rows["system.layers"] <= n_to)]
    if len(g) < 2:
        return math.nan
    return an.fit_power_law(g["system.layers"], g["lid_pressure"])["theta"]


def tables(ctx: Context) -> Derived:
    """``rough-slopes``: d ln P / d ln n over n ≥ 2 and 2 ≤ n ≤ 5, per frequency and r_t."""
    rows = []
    for (f, rt), g in done(ctx.tables["rough"]).groupby(["piston.frequency",
                                                         "collisions.tangential_restitution"]):
        rows.append({"piston.frequency": f, "r_t": rt, "slope_n_ge_2": _slope_large_n(g),
                     "slope_n_2_to_5": _slope_large_n(g, 2.0, 5.0)})
    return {"rough-slopes": pd.DataFrame(rows)}


def claims(ctx: Context, derived: Derived) -> None:
    """|r_t| close to 1: P(n) almost unchanged; r_t close to 0: P(n) nearly flat for n > 2."""
    rows = done(ctx.tables["rough"])
    slopes = derived["rough-slopes"]
    smooth = rows[rows["collisions.tangential_restitution"] == -1.0]
    notes = []
    worst = 0.0
    for rt in (1.0, 0.5, -0.5):
        other = rows[rows["collisions.tangential_restitution"] == rt]
        both = other.merge(smooth, on=["system.layers", "piston.frequency"], suffixes=("", "_s"))
        if len(both):
            ratio = both["lid_pressure"] / both["lid_pressure_s"]
            notes.append(f"r_t = {rt:g}: P / P(smooth) = {ratio.min():.2f} … {ratio.max():.2f}")
            if abs(rt) == 1.0:
                worst = max(worst, float((ratio - 1).abs().max()))
    ctx.claim("|r_t| close to 1: P(n) almost unchanged", "; ".join(notes),
              "agrees" if worst < 0.15 else "partly" if worst < 0.3 else "disagrees",
              key="rough.one", note="criterion: |P(r_t = 1) / P(r_t = −1) − 1| < 15 %")
    if len(slopes):
        by_rt = slopes.groupby("r_t")["slope_n_ge_2"].mean()
        by_rt5 = slopes.groupby("r_t")["slope_n_2_to_5"].mean()
        zero_all, zero_5 = abs(by_rt.get(0.0, math.nan)), abs(by_rt5.get(0.0, math.nan))
        ctx.claim("r_t close to 0: P(n) nearly flat for n > 2",
                  "mean d ln P / d ln n over 2 ≤ n ≤ 5: " + ", ".join(
                      f"r_t = {rt:g}: {s:.2f}" for rt, s in by_rt5.items())
                  + "; over n ≥ 2: " + ", ".join(f"r_t = {rt:g}: {s:.2f}"
                                                 for rt, s in by_rt.items()),
                  "agrees" if zero_all < 0.3 else ("partly" if zero_5 < 0.3 else "disagrees"),
                  key="rough.zero",
                  note="criterion: |slope| at r_t = 0 below 0.3 over n ≥ 2 (agrees) or only "
                       "over 2 ≤ n ≤ 5 (partly)")


def draw(ctx: Context, derived: Derived) -> None:
    """``rough.png``/``.pdf``: P(n) per frequency, one curve per r_t."""
    by_frequency_panels(ctx, ctx.tables["rough"], "collisions.tangential_restitution",
                        "r_t = {:g}", "rough", "Rough disks: P(n) for r = 0.95 and r_t = −1 … 1",
                        logy=True)
