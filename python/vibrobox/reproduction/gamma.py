"""Γ at fixed V (Sec. III C): f × 10 with A / 10 against the reference (f, A), and whether
P changes."""

from __future__ import annotations

import numpy as np

from vibrobox.reproduction.context import Context, Derived, done
from vibrobox.reproduction.plotting import freq_colors, pyplot, save

__all__ = ["claims", "draw", "tables"]


def tables(ctx: Context) -> Derived:
    """``gamma-ratios``: P(10 f, A/10) / P(f, A) with its error, per n and f."""
    high = done(ctx.tables["gamma"]).copy()
    ref = done(ctx.tables["gamma-reference"]).copy()
    high["f_ref"] = high["piston.frequency"] / 10
    both = high.merge(ref, left_on=["system.layers", "f_ref"],
                      right_on=["system.layers", "piston.frequency"], suffixes=("", "_r"))
    both["ratio"] = both["lid_pressure"] / both["lid_pressure_r"]
    both["ratio_err"] = both["ratio"] * np.hypot(both["lid_pressure_err"] / both["lid_pressure"],
                                                 both["lid_pressure_err_r"]
                                                 / both["lid_pressure_r"])
    return {"gamma-ratios": both[["system.layers", "f_ref", "piston.frequency", "lid_pressure",
                                  "lid_pressure_err", "lid_pressure_r", "lid_pressure_err_r",
                                  "ratio", "ratio_err"]]}


def claims(ctx: Context, derived: Derived) -> None:
    """Γ ten times larger at the same V changes P by only about 20 %."""
    both = derived["gamma-ratios"]
    if len(both):
        dev = (both["ratio"] - 1).abs()
        ctx.claim("f × 10 with A / 10 (same V, Γ × 10) changes P by only about 20 %",
                  f"P ratio {both['ratio'].min():.2f} … {both['ratio'].max():.2f}, median "
                  f"|change| {dev.median():.0%}, 90 % of points within {dev.quantile(0.9):.0%}",
                  "agrees" if dev.quantile(0.9) <= 0.3 else
                  "partly" if dev.median() <= 0.3 else "disagrees", key="gamma",
                  note="criterion: 90 % of the points within 30 %")


def draw(ctx: Context, derived: Derived) -> None:
    """``gamma.png``/``.pdf``: P for both, and their ratio, against n."""
    plt = pyplot()
    both = derived["gamma-ratios"]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    freqs = sorted(both["f_ref"].unique())
    colours = freq_colors(freqs)
    for f in freqs:
        g = both[both["f_ref"] == f].sort_values("system.layers")
        axes[0].plot(g["system.layers"], g["lid_pressure_r"], color=colours[f], lw=1)
        axes[0].plot(g["system.layers"], g["lid_pressure"], color=colours[f], ls="--", lw=1)
        axes[1].errorbar(g["system.layers"], g["ratio"], yerr=g["ratio_err"], color=colours[f],
                         marker="o", ms=2.5, lw=0.8, label=f"V = {0.1 * f:.1f} m/s")
    axes[0].set_xlabel("layers $n$")
    axes[0].set_ylabel("P [N/m]")
    axes[0].set_title("solid: (f, A = 25 mm); dashed: (10 f, A = 2.5 mm)")
    axes[1].axhline(1, color="k", lw=0.6)
    axes[1].axhspan(0.8, 1.2, color="0.9")
    axes[1].set_xlabel("layers $n$")
    axes[1].set_ylabel("P(10 f, A/10) / P(f, A)")
    axes[1].legend(frameon=False, ncol=2)
    fig.suptitle("Same V, Γ ten times larger")
    save(ctx, fig, "gamma")
