"""Beyond the paper: Fig. 2(b) and Fig. 4(d) in 3D, with spheres.

McNamara & Falcon simulate disks and compare them with experiments on spheres, assuming that a
2D bed of n layers behaves like a 3D one. Here the same bed (d = 2 mm, r(v), g = 9.8, A = 25 mm,
the lid 15 mm above the bed at rest, f = 10 … 30 Hz) is run with spheres in a box 2 cm × 2 cm
across, periodic in x and y (n = N d² / (L_x L_y)), and at a few (n, f) in a 3 cm × 3 cm box.
The questions: does P(n) still pass through a maximum near n ≈ 1 and fall after it, and does
the exponent θ_P (P ∝ V^θ) still fall with n, as in the paper's 2D runs and in the 3D
experiments? Does the box size matter? The 2D answers are read from this directory's own
tables (fig2-maxima.csv, fig4d-g98-rv-exponents.csv) when ``fig2`` and ``fig4`` were
reproduced into it.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from vibrobox import analysis as an
from vibrobox.reproduction.context import Context, Derived, done, momentum_claim
from vibrobox.reproduction.plotting import freq_colors, pyplot, save

__all__ = ["claims", "draw", "tables"]


def _weight_per_area(rows: pd.DataFrame) -> pd.Series:
    """N m g / (L_x L_y) per row (L_y = L_x in these boxes)."""
    width = rows["system.width"].astype(float)
    return (rows["system.particles"].astype(float) * rows["system.mass"]
            * rows["system.gravity"] / (width * width))


def tables(ctx: Context) -> Derived:
    """``dim3-maxima`` (the maximum of P(n) over n ≤ 3 per f; ``dim3-maxima-n4`` over n ≤ 4),
    ``dim3-exponents`` (θ of P, ΔI, N_c, T per n), ``dim3-box`` (the larger box against the
    smaller at the same n and f)."""
    main, box = ctx.tables["dim3-rv"], ctx.tables["dim3-box"]
    both = done(box).merge(done(main), on=["system.layers", "piston.frequency"],
                           suffixes=("_big", "")).copy()
    both["ratio"] = both["lid_pressure_big"] / both["lid_pressure"]
    both["ratio_err"] = both["ratio"] * np.hypot(
        both["lid_pressure_err_big"] / both["lid_pressure_big"],
        both["lid_pressure_err"] / both["lid_pressure"])
    d = done(main)
    # The maximum near n = 1 is the one below the region where P(n) rises again with n at
    # some frequencies (the bed thrown as a block in resonance with the drive): in 3D that
    # region starts at n = 3.5 (in 2D at n = 4, hence fig2's n ≤ 4).
    return {
        "dim3-maxima": an.pressure_maxima(main, n_upto=3.0),
        "dim3-maxima-n4": an.pressure_maxima(main, n_upto=4.0),
        "dim3-exponents": an.fit_exponents(main),
        "dim3-box": both[["system.layers", "piston.frequency", "lid_pressure",
                          "lid_pressure_err", "lid_pressure_big", "lid_pressure_err_big",
                          "ratio", "ratio_err"]],
        "momentum": (d["piston_pressure"] - d["lid_pressure"]) / _weight_per_area(d) - 1,
    }


def _two_d(ctx: Context, stem: str) -> pd.DataFrame | None:
    path = ctx.out / "tables" / f"{stem}.csv"
    return pd.read_csv(path) if path.is_file() else None


def _theta_p(e: pd.DataFrame) -> pd.DataFrame:
    rows = e[(e["quantity"] == "P") & e["shown"].astype(bool)]
    return rows.sort_values("system.layers")


def claims(ctx: Context, derived: Derived) -> None:
    """The maximum near n ≈ 1, the fall after it, the fall of θ_P with n, the box size, and
    the momentum balance per area."""
    m = derived["dim3-maxima"]
    m4 = derived["dim3-maxima-n4"]
    two_d = _two_d(ctx, "fig2-maxima")
    if len(m):
        inside = m["n_max"].between(0.5, 2.0)
        listing = ", ".join(f"{f:.0f}: {n:g}" for f, n in zip(m["piston.frequency"], m["n_max"]))
        if two_d is not None:
            rv = two_d[(two_d["law"] == "rv") & (two_d["range"] == "n <= 4")]
            both = rv.merge(m, on="piston.frequency", suffixes=("_2d", ""))
            note = ("2D (fig2-maxima.csv) n at max P by f: " + ", ".join(
                f"{f:.0f}: {n:g}" for f, n in zip(both["piston.frequency"], both["n_max_2d"])))
        else:
            note = "2D tables not in this directory: run fig2 into it to compare"
        note += ("; over n ≤ 4 (fig2's range) the largest P is at n = " + ", ".join(
            f"{n:g} ({f:.0f} Hz)" for f, n in zip(m4["piston.frequency"], m4["n_max"]))
            + ": at 18–22 Hz the rise beyond n = 3.5 is higher than the maximum near n ≈ 1")
        ctx.claim("3D: P(n) passes through a maximum near n ≈ 1, as the paper's 2D runs and "
                  "the 3D experiments do",
                  f"n at max P (n ≤ 3) by f [Hz]: {listing}",
                  "agrees" if inside.all() else ("partly" if inside.mean() >= 0.5
                                                 else "disagrees"),
                  key="dim3.max", note=note)
        ctx.claim("3D: beyond the maximum P decreases (up to n = 3)",
                  f"P(n = 3) / P_max(n ≤ 3) = {m['drop_after'].min():.2f} … "
                  f"{m['drop_after'].max():.2f}",
                  "agrees" if (m["drop_after"] < 0.9).all() else
                  "partly" if (m["drop_after"] < 0.9).mean() >= 0.5 else "disagrees",
                  key="dim3.fall")
    e3 = _theta_p(derived["dim3-exponents"])
    if len(e3) >= 2:
        first, last = e3.iloc[0], e3.iloc[-1]
        gap = float(first["theta"] - last["theta"])
        sigma = math.hypot(float(first["theta_err"]), float(last["theta_err"]))
        e2 = _two_d(ctx, "fig4d-g98-rv-exponents")
        note = ""
        if e2 is not None:
            t2 = _theta_p(e2)
            note = ("2D θ_P: " + ", ".join(f"n = {n:g}: {t:.2f}" for n, t in
                                           zip(t2["system.layers"], t2["theta"])))
        listing = ", ".join(f"n = {n:g}: {t:.2f} ± {s:.2f}" for n, t, s in
                            zip(e3["system.layers"], e3["theta"], e3["theta_err"]))
        ctx.claim("3D: θ_P falls with n, as in 2D (Fig. 4(d))", listing,
                  "agrees" if gap > 2 * sigma else "disagrees", key="dim3.theta",
                  note=(note + "; " if note else "") + "criterion: θ_P at the smallest n above "
                       "θ_P at the largest by more than 2 standard errors")
    box = derived["dim3-box"]
    if len(box):
        dev = (box["ratio"] - 1).abs()
        within = (dev <= 3 * box["ratio_err"] + 0.05).mean()
        ctx.claim("3D: a 3 cm × 3 cm box gives the pressures (per area) of the 2 cm × 2 cm one",
                  f"P(3 cm) / P(2 cm) = {box['ratio'].min():.3f} … {box['ratio'].max():.3f} "
                  f"over {len(box)} (n, f)",
                  "agrees" if within == 1 else "partly" if within >= 0.5 else "disagrees",
                  key="dim3.box", note="criterion: within 3 standard errors + 5 % at every point")
    momentum_claim(ctx, derived["momentum"], "vibrobox (3D): P_piston − P_lid = N m g / (L_x L_y)",
                   "dim3.momentum")


def draw(ctx: Context, derived: Derived) -> None:
    """``dim3.png``/``.pdf``: P(n) per f in 3D, and θ_P(n) in 3D beside 2D."""
    plt = pyplot()
    main = done(ctx.tables["dim3-rv"])
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    freqs = sorted(main["piston.frequency"].unique())
    colours = freq_colors(freqs)
    for f in freqs:
        g = main[main["piston.frequency"] == f].sort_values("system.layers")
        axes[0].errorbar(g["system.layers"], g["lid_pressure"], yerr=g["lid_pressure_err"],
                         color=colours[f], marker="o", ms=2.5, lw=0.8, label=f"{f:.0f} Hz")
    box = derived["dim3-box"]
    if len(box):
        axes[0].plot(box["system.layers"], box["lid_pressure_big"], "kx", ms=5,
                     label="3 cm box")
    axes[0].set_xlabel("layers $n = N d^2/(L_x L_y)$")
    axes[0].set_ylabel("lid pressure P [N/m²]")
    axes[0].set_title("3D, r(v), 2 cm × 2 cm")
    axes[0].legend(frameon=False, ncol=2, fontsize=7)
    e3 = _theta_p(derived["dim3-exponents"])
    axes[1].errorbar(e3["system.layers"], e3["theta"], yerr=e3["theta_err"], marker="o",
                     ms=3, lw=1, color="C3", label="3D (spheres)")
    e2 = _two_d(ctx, "fig4d-g98-rv-exponents")
    if e2 is not None:
        t2 = _theta_p(e2)
        axes[1].errorbar(t2["system.layers"], t2["theta"], yerr=t2["theta_err"], marker="s",
                         ms=3, lw=1, color="0.4", label="2D (disks, Fig. 4(d))")
    axes[1].axhline(1.5, color="k", lw=0.5, ls=":")
    axes[1].axhline(1.0, color="k", lw=0.5, ls=":")
    axes[1].set_xlabel("layers $n$")
    axes[1].set_ylabel(r"$\theta_P$ ($P \propto V^{\theta}$, f = 10 … 30 Hz)")
    axes[1].set_title("g = 9.8, r(v)")
    axes[1].legend(frameon=False)
    if math.isfinite(float(e3["theta"].max() if len(e3) else math.nan)):
        axes[1].set_ylim(0.0, max(2.2, float(e3["theta"].max()) + 0.2))
    fig.suptitle("Fig. 2(b) and Fig. 4(d) with spheres")
    save(ctx, fig, "dim3")
