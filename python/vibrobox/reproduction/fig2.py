"""Fig. 2: the lid pressure P(n) for f = 10 … 30 Hz and three restitution laws; its maxima,
slopes and resonances, and the paper's claims about them."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from vibrobox import analysis as an
from vibrobox.reproduction.context import Context, Derived, done
from vibrobox.reproduction.plotting import pressure_panels

__all__ = ["claims", "draw", "momentum_balance", "tables"]


def _slope_small_n(rows: pd.DataFrame, n_cut: float = 0.55) -> pd.Series:
    """d ln P / d ln n over n < n_cut, per frequency."""
    out = {}
    for f, g in rows.groupby("piston.frequency"):
        g = g[g["system.layers"] < n_cut]
        if len(g) >= 2:
            out[f] = an.fit_power_law(g["system.layers"], g["lid_pressure"])["theta"]
    return pd.Series(out, dtype=float)


def _nonmonotonic_in_f(rows: pd.DataFrame, n_min: float = 4.0, sigmas: float = 3.0):
    """For each n >= n_min: the frequencies where P(f) has a local extremum that stands out
    of the errors by ``sigmas`` on both sides (a resonance-like feature)."""
    found = {}
    for n, g in rows[rows["system.layers"] >= n_min].groupby("system.layers"):
        g = g.sort_values("piston.frequency")
        p = g["lid_pressure"].to_numpy()
        e = g["lid_pressure_err"].to_numpy()
        f = g["piston.frequency"].to_numpy()
        hits = []
        for i in range(1, len(p) - 1):
            left = (p[i] - p[i - 1]) / math.hypot(e[i], e[i - 1])
            right = (p[i] - p[i + 1]) / math.hypot(e[i], e[i + 1])
            if (left > sigmas and right > sigmas) or (left < -sigmas and right < -sigmas):
                hits.append(float(f[i]))
        if hits:
            found[float(n)] = hits
    return found


def momentum_balance(rows: pd.DataFrame) -> pd.Series:
    """(P_piston - P_lid) / (N m g / L) - 1 per point (g != 0), or (P_piston - P_lid) / P_lid
    at g = 0."""
    weight = (rows["system.particles"].astype(float) * rows["system.mass"]
              * rows["system.gravity"] / rows["system.width"])
    diff = rows["piston_pressure"] - rows["lid_pressure"]
    return pd.Series(np.where(weight > 0, diff / weight.where(weight > 0) - 1,
                              diff / rows["lid_pressure"]), index=rows.index)


def tables(ctx: Context) -> Derived:
    """``fig2-maxima`` (the maximum of P(n) per law and f, over n ≤ 4 and over all n), and for
    the claims: the small-n slopes, the resonance-like extrema, the momentum balance."""
    t = ctx.tables
    laws = (("rv", t["fig2-rv"]), ("r095", t["fig2-r095"]), ("r07", t["fig2-r07"]))
    # The maximum near n = 1 is the one below the region n >= 4 where the paper sees a
    # resonance (Sec. III A); the global maximum may be the resonance itself.
    maxima = {name: an.pressure_maxima(tab, n_upto=4.0) for name, tab in laws}
    global_max = {name: an.pressure_maxima(tab) for name, tab in laws}
    frames = [m.assign(law=name, range="n <= 4") for name, m in maxima.items()]
    frames += [m.assign(law=name, range="all n") for name, m in global_max.items()]
    d_rv = done(t["fig2-rv"])
    return {
        "fig2-maxima": pd.concat(frames, ignore_index=True),
        "maxima": maxima,
        "global_maxima": global_max,
        "slopes": _slope_small_n(d_rv),
        "resonances": _nonmonotonic_in_f(d_rv),
        "resonances_r07": _nonmonotonic_in_f(done(t["fig2-r07"])),
        "momentum": pd.concat([momentum_balance(done(tab)) for _, tab in laws]),
    }


def claims(ctx: Context, derived: Derived) -> None:
    """The linear rise, the maximum near n = 1 and the fall after it, the resonance, the
    other two laws, and vibrobox's own momentum balance."""
    t = ctx.tables
    rv, r95 = t["fig2-rv"], t["fig2-r095"]
    maxima, global_max = derived["maxima"], derived["global_maxima"]
    d_rv = done(rv)
    slopes = derived["slopes"]
    if len(slopes):
        ok = bool(slopes.between(0.75, 1.25).mean() >= 0.8)
        ctx.claim("(b) r(v): for n < 1, P rises roughly ∝ n",
                  f"d ln P / d ln n over n ≤ 0.5: {slopes.min():.2f} … {slopes.max():.2f} "
                  f"(median {slopes.median():.2f}) over f",
                  "agrees" if ok else "partly", key="fig2.linear",
                  note="criterion: slope in [0.75, 1.25] for at least 80 % of the frequencies")
    m = maxima["rv"]
    if len(m):
        inside = m["n_max"].between(0.5, 2.0)
        f20 = m[m["piston.frequency"] == 20.0]
        n20 = float(f20["n_max"].iloc[0]) if len(f20) else math.nan
        listing = ", ".join(f"{f:.0f}: {n:g}" for f, n in zip(m["piston.frequency"], m["n_max"]))
        ctx.claim("(b) r(v): P passes through a maximum near n ≈ 1 (about one layer)",
                  f"n at max P (n ≤ 4) by f [Hz]: {listing}",
                  "agrees" if inside.all() else ("partly" if inside.mean() >= 0.5
                                                 else "disagrees"),
                  key="fig2.max",
                  note=("maximum in 0.5 ≤ n ≤ 2 for "
                        f"{int(inside.sum())} of {len(m)} frequencies; at f = 20 Hz: n = {n20:g}"))
        ctx.claim("(b) r(v): beyond the maximum P decreases",
                  f"P(n = 4) / P_max(n ≤ 4) = {m['drop_after'].min():.2f} … "
                  f"{m['drop_after'].max():.2f}",
                  "agrees" if (m["drop_after"] < 0.9).all() else "partly", key="fig2.fall",
                  note="at larger n the resonance (next row) can raise P again")
    res = derived["resonances"]
    ctx.claim("(b) r(v): for n ≥ 4 a resonance appears at some frequencies",
              ("P(f) has a significant (3σ) local extremum at "
               + "; ".join(f"n = {n:g}: f = {', '.join(f'{x:.0f}' for x in fs)} Hz"
                           for n, fs in res.items())) if res else
              "no significant local extremum of P(f) at n ≥ 4",
              "agrees" if res else "disagrees", key="fig2.resonance",
              note="criterion: P(f) at fixed n ≥ 4 not monotonic beyond 3 standard errors; "
                   "see also the omission rule in Fig. 4(d)")
    # (c): r = 0.95 is qualitatively different: higher pressures, no maximum near n = 1.
    both = done(r95).merge(d_rv, on=["system.layers", "piston.frequency"],
                            suffixes=("_95", "_rv"))
    if len(both):
        ratio = both["lid_pressure_95"] / both["lid_pressure_rv"]
        m95 = global_max["r095"]
        late = (~m95["n_max"].between(0.5, 2.0)).mean() if len(m95) else math.nan
        ctx.claim("(c) r = 0.95: higher pressures than r(v) (the text: weaker dissipation)",
                  f"P(0.95) / P(r(v)) = {ratio.min():.2f} … {ratio.max():.2f} "
                  f"(median {ratio.median():.2f})",
                  "agrees" if (ratio > 1).mean() > 0.9 else "partly", key="fig2.c.higher")
        listing = ", ".join(f"{f:.0f}: {n:g}" for f, n in
                            zip(m95["piston.frequency"], m95["n_max"]))
        ctx.claim("(c) r = 0.95: qualitatively different from (b), no maximum near n ≈ 1",
                  f"n at max P by f [Hz]: {listing}",
                  "agrees" if late >= 0.8 else ("partly" if late > 0 else "disagrees"),
                  key="fig2.c.shape",
                  note="criterion: maximum outside 0.5 ≤ n ≤ 2 for at least 80 % of f; the "
                       "figure itself is not in our copy of the paper")
    m07 = maxima["r07"]
    if len(m07):
        res07 = derived["resonances_r07"]
        ctx.claim("(d) r = 0.7: P decreases at large n, like (b)",
                  f"P(n = 4) / P_max(n ≤ 4) = {m07['drop_after'].min():.2f} … "
                  f"{m07['drop_after'].max():.2f}; n at max: "
                  f"{m07['n_max'].min():g} … {m07['n_max'].max():g}; resonance-like extrema "
                  f"of P(f) at n = {', '.join(f'{n:g}' for n in res07) or 'none'}",
                  "agrees" if (m07["drop_after"] < 0.9).all() else "partly",
                  key="fig2.d.fall")
    mb = derived["momentum"]
    ctx.claim("momentum balance P_piston − P_lid = N m g / L (exact on average, SPEC §3)",
              f"relative deviation over {len(mb)} runs: median {mb.abs().median():.1e}, "
              f"max {mb.abs().max():.1e}",
              "agrees" if mb.abs().max() < 0.05 else "partly", key="fig2.momentum",
              note="a correctness check of vibrobox, not a claim of the paper")


def draw(ctx: Context, derived: Derived) -> None:
    """``fig2.png``/``.pdf``: P(n) for the three laws."""
    t = ctx.tables
    pressure_panels(ctx, [("(b) $r(v)$", t["fig2-rv"]), ("(c) $r = 0.95$", t["fig2-r095"]),
                          ("(d) $r = 0.7$", t["fig2-r07"])], "fig2",
                    "Fig. 2: lid pressure against $n$, $f$ = 10 to 30 Hz (bottom to top), "
                    "$g$ = 9.8 m/s², $h - h_0$ = 15 mm")
