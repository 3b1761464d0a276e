"""Beyond the paper: how much does its waveform matter?

McNamara & Falcon drive their bed with two joined parabolas (peak speed V = 4 A f); the
experiments shake nearly sinusoidally. Here Fig. 2(b) and Fig. 4(d) (r(v), g = 9.8, the paper's
bed) are run on the sine piston z_p = −(A/2)(1 + cos 2πft) at the paper's A and f (a gentler
drive: V = π A f, 21 % less) and at the paper's peak speeds (f × 4/π), against the two-parabola
runs on the same grid.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from vibrobox import analysis as an
from vibrobox.reproduction.context import Context, Derived, done, momentum_claim
from vibrobox.reproduction.plotting import pyplot, save

__all__ = ["claims", "draw", "tables"]

#: The sweeps and how they are labelled.
RUNS = (("waveform-reference", "two parabolas"), ("waveform-sine", "sine, same A and f"),
        ("waveform-sine-v", "sine, same V (f × 4/π)"))


def _at_same_v(ctx: Context) -> pd.DataFrame:
    """The sine at the same V against the two parabolas, matched by n and V."""
    ref = done(ctx.tables["waveform-reference"]).copy()
    sine = done(ctx.tables["waveform-sine-v"]).copy()
    for t in (ref, sine):
        t["V"] = t["piston_speed"].round(9)
    both = sine.merge(ref, on=["system.layers", "V"], suffixes=("", "_ref")).copy()
    both["ratio"] = both["lid_pressure"] / both["lid_pressure_ref"]
    both["ratio_err"] = both["ratio"] * np.hypot(
        both["lid_pressure_err"] / both["lid_pressure"],
        both["lid_pressure_err_ref"] / both["lid_pressure_ref"])
    return both[["system.layers", "V", "lid_pressure", "lid_pressure_err", "lid_pressure_ref",
                 "lid_pressure_err_ref", "ratio", "ratio_err"]]


def tables(ctx: Context) -> Derived:
    """``waveform-same-v`` (P of the sine over P of the parabolas at the same n and V),
    ``waveform-exponents`` (θ of P, ΔI, N_c, T per n for each run), ``waveform-maxima`` (the
    maximum of P(n) over n ≤ 4 per f for each run)."""
    exps, maxima = [], []
    for name, label in RUNS:
        exps.append(an.fit_exponents(ctx.tables[name]).assign(run=label))
        maxima.append(an.pressure_maxima(ctx.tables[name], n_upto=4.0).assign(run=label))
    d = pd.concat([done(ctx.tables[name]) for name, _ in RUNS])
    weight = (d["system.particles"].astype(float) * d["system.mass"] * d["system.gravity"]
              / d["system.width"])
    return {"waveform-same-v": _at_same_v(ctx),
            "waveform-exponents": pd.concat(exps, ignore_index=True),
            "waveform-maxima": pd.concat(maxima, ignore_index=True),
            "momentum": (d["piston_pressure"] - d["lid_pressure"]) / weight - 1}


def _theta_p(e: pd.DataFrame, run: str) -> pd.DataFrame:
    rows = e[(e["run"] == run) & (e["quantity"] == "P") & e["shown"].astype(bool)]
    return rows.sort_values("system.layers")


def claims(ctx: Context, derived: Derived) -> None:
    """At the same V the sine gives about the paper's pressures; its maximum near n ≈ 1 and
    the fall of θ_P survive; the momentum balance holds."""
    same = derived["waveform-same-v"]
    if len(same):
        dev = (same["ratio"] - 1).abs()
        small = same[same["system.layers"] <= 2.0]
        dev_small = (small["ratio"] - 1).abs()
        ctx.claim("the waveform matters little at the same peak speed V: P(sine) ≈ "
                  "P(two parabolas)",
                  f"P(sine) / P(parabolas) = {same['ratio'].min():.2f} … "
                  f"{same['ratio'].max():.2f} over {len(same)} (n, V), median |change| "
                  f"{dev.median():.0%}; at n ≤ 2 median {dev_small.median():.0%}, 90 % within "
                  f"{dev_small.quantile(0.9):.0%}",
                  "agrees" if dev.quantile(0.9) <= 0.15 else
                  "partly" if dev_small.quantile(0.9) <= 0.15 else "disagrees",
                  key="waveform.same_v",
                  note="not a claim of the paper, which assumes it; criterion: 90 % of the "
                       "points within 15 % (agrees), or of those at n ≤ 2 (partly)")
    m = derived["waveform-maxima"]
    for run in ("sine, same A and f", "sine, same V (f × 4/π)"):
        r = m[m["run"] == run]
        if len(r):
            inside = r["n_max"].between(0.5, 2.0)
            ctx.claim(f"{run}: P(n) passes through a maximum near n ≈ 1",
                      "n at max P (n ≤ 4) by f [Hz]: " + ", ".join(
                          f"{f:.1f}: {n:g}" for f, n in zip(r["piston.frequency"], r["n_max"])),
                      "agrees" if inside.all() else "partly" if inside.mean() >= 0.5
                      else "disagrees", key=f"waveform.max.{'v' if 'V' in run else 'af'}")
    e = derived["waveform-exponents"]
    ref, sine = _theta_p(e, "two parabolas"), _theta_p(e, "sine, same V (f × 4/π)")
    both = sine.merge(ref, on="system.layers", suffixes=("", "_ref"))
    if len(both):
        diff = (both["theta"] - both["theta_ref"]).abs()
        worst = float(both.loc[diff.idxmax(), "system.layers"])
        n0, n1 = both["system.layers"].iloc[0], both["system.layers"].iloc[-1]
        ctx.claim("θ_P(n) is the same on the sine (f × 4/π) as on the two parabolas",
                  "largest |θ_P(sine) − θ_P(parabolas)| over n: "
                  f"{diff.max():.2f} (at n = {worst:g}); θ_P(sine) = "
                  f"{both['theta'].iloc[0]:.2f} … {both['theta'].iloc[-1]:.2f} "
                  f"from n = {n0:g} to {n1:g}",
                  "agrees" if diff.max() <= 0.15 else "partly" if diff.median() <= 0.15
                  else "disagrees", key="waveform.theta",
                  note="criterion: within 0.15 at every n (agrees) or at half of them (partly)")
    momentum_claim(ctx, derived["momentum"],
                   "vibrobox (sine and parabolas): P_piston − P_lid = N m g / L",
                   "waveform.momentum")


def draw(ctx: Context, derived: Derived) -> None:
    """``waveform.png``/``.pdf``: P(n) at three peak speeds for the parabolas and the sine at
    the same V, P(sine)/P(parabolas), and θ_P(n) for the three runs."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    same = derived["waveform-same-v"]
    speeds = sorted(same["V"].unique())
    chosen = [speeds[0], speeds[len(speeds) // 2], speeds[-1]] if speeds else []
    for k, v in enumerate(chosen):
        g = same[same["V"] == v].sort_values("system.layers")
        colour = f"C{k}"
        axes[0].plot(g["system.layers"], g["lid_pressure_ref"], color=colour, lw=1,
                     label=f"V = {v:.1f} m/s")
        axes[0].plot(g["system.layers"], g["lid_pressure"], color=colour, lw=1, ls="--",
                     marker="o", ms=2.5)
    axes[0].set_xlabel("layers $n$")
    axes[0].set_ylabel("lid pressure P [N/m]")
    axes[0].legend(fontsize=7, framealpha=0.85)
    axes[0].set_title("solid: two parabolas; dashed: sine, same V", fontsize=9)
    for v in speeds:
        g = same[same["V"] == v].sort_values("system.layers")
        axes[1].plot(g["system.layers"], g["ratio"], lw=0.8, color=pyplot().cm.viridis(
            (v - speeds[0]) / max(speeds[-1] - speeds[0], 1e-12)))
    axes[1].axhline(1.0, color="k", lw=0.6)
    axes[1].axhspan(0.85, 1.15, color="0.92")
    axes[1].set_xlabel("layers $n$")
    axes[1].set_ylabel("P(sine) / P(parabolas), same V")
    if speeds:
        axes[1].set_title(f"V = {speeds[0]:.1f} … {speeds[-1]:.1f} m/s (dark to light)",
                          fontsize=9)
    e = derived["waveform-exponents"]
    for (_, label), style in zip(RUNS, ("-", ":", "--")):
        t = _theta_p(e, label)
        axes[2].errorbar(t["system.layers"], t["theta"], yerr=t["theta_err"], ls=style,
                         marker="o", ms=2.5, lw=1, label=label)
    axes[2].set_xlabel("layers $n$")
    axes[2].set_ylabel(r"$\theta_P$ ($P \propto V^{\theta}$)")
    axes[2].legend(frameon=False, fontsize=8)
    axes[2].set_title("g = 9.8, r(v)")
    fig.suptitle("Fig. 2(b) and Fig. 4(d) on a sinusoidal piston")
    save(ctx, fig, "waveform")
