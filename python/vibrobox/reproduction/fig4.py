"""Fig. 4: the scaling exponents θ (X ∝ V^θ over f = 10 … 30 Hz) of P, ΔI, N_c and T against
n, at g = 0 and 9.8 and for r = 0.95 and r(v), and the paper's claims about them."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from vibrobox import analysis as an
from vibrobox.reproduction.context import Context, Derived
from vibrobox.reproduction.plotting import LABELS, SYMBOLS, pyplot, save

__all__ = ["PANELS", "claims", "draw", "tables"]

#: The panels: sweep name and title.
PANELS = [("fig4a-g0-r095", "(a) g = 0, r = 0.95"), ("fig4b-g0-rv", "(b) g = 0, r(v)"),
          ("fig4c-g98-r095", "(c) g = 9.8, r = 0.95"), ("fig4d-g98-rv", "(d) g = 9.8, r(v)")]


def tables(ctx: Context) -> Derived:
    """``NAME-exponents`` per panel: θ with its error for each quantity and n, and whether the
    paper's omission rule keeps it."""
    return {f"{name}-exponents": an.fit_exponents(ctx.tables[name]) for name, _ in PANELS}


def claims(ctx: Context, derived: Derived) -> None:
    """The classical scaling at g = 0, r = 0.95; θ_P ≈ 3/2 at n = 1 and ≈ 1 beyond n = 2 for
    r(v); the n dependence; θ_T and the omitted points at g = 9.8, r(v)."""
    fits = {name: derived[f"{name}-exponents"] for name, _ in PANELS}

    def theta(name: str, sym: str, n: float) -> tuple[float, float, bool]:
        e = fits[name]
        r = e[(e["quantity"] == sym) & np.isclose(e["system.layers"], n)]
        if r.empty:
            return math.nan, math.nan, False
        return float(r["theta"].iloc[0]), float(r["theta_err"].iloc[0]), bool(r["shown"].iloc[0])

    ea = fits["fig4a-g0-r095"]
    expect = {"P": 2.0, "dI": 1.0, "N_c": 1.0, "T": 2.0}
    dev = max((abs(ea[ea["quantity"] == s]["theta"] - v)).max() for s, v in expect.items())
    at1 = {s: theta("fig4a-g0-r095", s, 1.0)[0] for s in expect}
    ctx.claim("(a) g = 0, r = 0.95: P ∝ V², ΔI ∝ V, N_c ∝ V, T ∝ V² for all n",
              "at n = 1: " + ", ".join(f"θ_{s} = {at1[s]:.3f}" for s in ("P", "dI", "N_c", "T"))
              + f"; largest deviation over all n: {dev:.3f}",
              "agrees" if dev < 0.1 else ("partly" if dev < 0.25 else "disagrees"),
              key="fig4.a",
              note="the TC model's t_c is a second time scale, so the scaling is not exact")
    eb = fits["fig4b-g0-rv"]
    tp, tpe, _ = theta("fig4b-g0-rv", "P", 1.0)
    ctx.claim("(b) g = 0, r(v): θ_P ≈ 3/2 near n = 1 (the low-gravity experiment)",
              f"θ_P(n = 1) = {tp:.2f} ± {tpe:.2f}",
              "agrees" if abs(tp - 1.5) < 0.15 else "disagrees", key="fig4.b.p1")
    big = eb[(eb["system.layers"] > 2) & eb["shown"]]
    if len(big):
        pp = big[big["quantity"] == "P"]["theta"]
        tt = big[big["quantity"] == "T"]["theta"]
        ok = pp.between(0.75, 1.25).mean() >= 0.7 and tt.between(0.75, 1.25).mean() >= 0.7
        ctx.claim("(b) g = 0, r(v): θ_P ≈ θ_T ≈ 1 for n > 2",
                  f"n > 2: θ_P = {pp.min():.2f} … {pp.max():.2f}, θ_T = {tt.min():.2f} … "
                  f"{tt.max():.2f}",
                  "agrees" if ok else "partly" if (pp < 1.5).all() else "disagrees",
                  key="fig4.b.big", note="criterion: within 0.75 … 1.25 for 70 % of the n")
    ec, ed = fits["fig4c-g98-r095"], fits["fig4d-g98-rv"]

    def spread(e: pd.DataFrame, sym: str) -> float:
        s = e[(e["quantity"] == sym) & e["shown"]]["theta"]
        return float(s.max() - s.min()) if len(s) else math.nan

    sc = {s: spread(ec, s) for s in expect}
    sb = {s: spread(eb, s) for s in expect}
    ctx.claim("(b), (c): all exponents depend on n; r(v) departs from the classical scaling "
              "much more than gravity does",
              "range of θ over n, (c) g = 9.8, r = 0.95: "
              + ", ".join(f"{s} {sc[s]:.2f}" for s in ("P", "dI", "N_c", "T"))
              + "; (b) g = 0, r(v): " + ", ".join(f"{s} {sb[s]:.2f}"
                                                 for s in ("P", "dI", "N_c", "T")),
              "agrees" if all(sb[s] > sc[s] for s in expect) else "partly", key="fig4.bc")
    small = ed[(ed["quantity"] == "T") & ed["shown"]].sort_values("system.layers")
    if len(small):
        t0 = float(small["theta"].iloc[0])
        t_last = float(small["theta"].iloc[-1])
        ctx.claim("(d) g = 9.8, r(v): like (b); θ_T falls from ≈ 2 at small n",
                  f"θ_T = {t0:.2f} at n = {small['system.layers'].iloc[0]:g} down to "
                  f"{t_last:.2f} at n = {small['system.layers'].iloc[-1]:g}",
                  "agrees" if t0 > 1.7 and t_last < t0 - 0.5 else "partly", key="fig4.d.T")
    omitted = sorted(ed.loc[~ed["shown"], "system.layers"].unique())
    shown_big = sorted(ed.loc[ed["shown"] & (ed["system.layers"] >= 3), "system.layers"]
                       .unique())
    ctx.claim("(d) g = 9.8, r(v): no points for n ≥ 3, the power law breaks down",
              f"omitted n: {', '.join(f'{n:g}' for n in omitted) or 'none'}; shown n ≥ 3: "
              f"{', '.join(f'{n:g}' for n in shown_big) or 'none'}",
              "agrees" if omitted and not shown_big else
              ("partly" if omitted else "disagrees"), key="fig4.d.omit",
              note="omission rule: |ln X − fit| ≥ 0.25 for some run and X")


def draw(ctx: Context, derived: Derived) -> None:
    """``fig4.png``/``.pdf``: θ against n, one panel per sweep."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(8, 6.2), sharex=True, layout="constrained")
    for ax, (name, title) in zip(axes.flat, PANELS):
        e = derived[f"{name}-exponents"]
        for sym in ("T", "N_c", "dI", "P"):
            s = e[(e["quantity"] == sym) & e["shown"]]
            ax.errorbar(s["system.layers"], s["theta"], yerr=s["theta_err"],
                        marker=SYMBOLS[sym], ms=5 if sym != "N_c" else 7, ls="-", lw=0.6,
                        mfc="none", capsize=2, label=LABELS[sym])
        omitted = sorted(e.loc[~e["shown"], "system.layers"].unique())
        if omitted:
            ax.plot(omitted, [-0.15] * len(omitted), "x", color="0.5", ms=4,
                    label="omitted (rule)")
        if name == "fig4b-g0-rv":
            ax.plot([1.0], [1.5], "ko", ms=6, label="experiment [11]")
        ax.set_title(title)
        ax.set_ylim(-0.3, 2.4)
        ax.axhline(0, color="0.8", lw=0.5)
        ax.set_ylabel(r"$\theta$")
        ax.legend(frameon=False, ncol=3)
    for ax in axes[1]:
        ax.set_xlabel("layers $n$")
    fig.suptitle("Fig. 4: scaling exponents θ (X ∝ V^θ, f = 10…30 Hz) against n")
    save(ctx, fig, "fig4")
