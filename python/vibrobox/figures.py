"""The figures of the reproduction, drawn after the paper's, and the checks of its claims.

:func:`draw` dispatches on the target of a :class:`~vibrobox.reproduce.Context`; each
``draw_*`` function saves ``OUT/TARGET.png`` and ``OUT/TARGET.pdf`` (matplotlib, Agg backend),
writes the target's derived tables (exponents, maxima, ...) into ``OUT/tables/``, and records
each claim of the paper about the target with what vibrobox measured and a verdict
(:meth:`Context.claim`). The verdicts are computed from the data with the criteria written next
to each claim, so a rerun with other data gives honest verdicts too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from vibrobox import analysis as an

if TYPE_CHECKING:
    from vibrobox.reproduce import Context

__all__ = ["draw", "restitution_mcnamara_falcon"]

#: Fig. 4's symbols: T diamond, N_c star, dI triangle, P circle.
SYMBOLS = {"T": "D", "N_c": "*", "dI": "^", "P": "o"}
LABELS = {"T": r"$T$", "N_c": r"$N_c$", "dI": r"$\Delta I$", "P": r"$P$"}


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.titlesize": 10, "legend.fontsize": 7,
                         "figure.dpi": 100, "savefig.bbox": "tight"})
    return plt


def _save(ctx: Context, fig: Any, stem: str) -> None:
    for suffix in (".png", ".pdf"):
        fig.savefig(ctx.out / f"{stem}{suffix}", dpi=150)
    import matplotlib.pyplot as plt

    plt.close(fig)


def _table_out(ctx: Context, frame: pd.DataFrame, stem: str) -> None:
    frame.to_csv(ctx.out / "tables" / f"{stem}.csv", index=False)


def _done(table: pd.DataFrame) -> pd.DataFrame:
    return table[table["status"] == "done"]


def _freq_colors(freqs: Sequence[float]):
    plt = _plt()
    cmap = plt.get_cmap("viridis")
    lo, hi = min(freqs), max(freqs)
    return {f: cmap(0.0 if hi == lo else (f - lo) / (hi - lo) * 0.9) for f in freqs}


def _fmt(x: float, digits: int = 3) -> str:
    return "nan" if x is None or not np.isfinite(x) else f"{x:.{digits}g}"


def draw(ctx: Context) -> None:
    """Draw the target's figures and check its claims."""
    {
        "fig1": draw_fig1, "fig2": draw_fig2, "fig3": draw_fig3, "fig4": draw_fig4,
        "convergence": draw_convergence, "tc": draw_tc, "gap": draw_gap,
        "width": draw_width, "rough": draw_rough, "gamma": draw_gamma,
    }[ctx.target](ctx)


# ----- Fig. 1 ----------------------------------------------------------------------------------


def restitution_mcnamara_falcon(v: np.ndarray, r0: float = 0.95, v0: float = 0.3) -> np.ndarray:
    """Paper Eq. (1): r(v) = 1 - (1 - r0)(v/v0)^(1/5) below v0, r0 (v/v0)^(-1/4) above."""
    v = np.asarray(v, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(v <= v0, 1 - (1 - r0) * (v / v0) ** 0.2, r0 * (v / v0) ** -0.25)


def draw_fig1(ctx: Context) -> None:
    plt = _plt()
    v = np.logspace(-3, 1, 400)
    fig, ax = plt.subplots(figsize=(4.2, 3.0))
    ax.semilogx(v, restitution_mcnamara_falcon(v), "k-", label="Eq. (1)")
    ax.axvline(0.3, color="k", ls="--", lw=0.8)
    ax.axhline(0.95, color="k", ls="--", lw=0.8)
    ax.set_xlabel("impact velocity $v$ [m/s]")
    ax.set_ylabel("restitution coefficient $r$")
    ax.set_xlim(1e-3, 10)
    ax.set_ylim(0.4, 1.02)
    ax.set_title("Fig. 1: $r(v)$, $v_0 = 0.3$ m/s, $r_0 = 0.95$")
    _save(ctx, fig, "fig1")
    r1 = float(restitution_mcnamara_falcon(np.array([1.0]))[0])
    ctx.claim("r(1 m/s) ≈ 0.7 (Sec. III A)", f"r(1 m/s) = {r1:.3f}",
              "agrees" if abs(r1 - 0.7) < 0.01 else "disagrees", key="fig1.r1")
    cont = float(abs(restitution_mcnamara_falcon(np.array([0.3 - 1e-12]))[0]
                     - restitution_mcnamara_falcon(np.array([0.3 + 1e-12]))[0]))
    ctx.claim("r(v) is continuous at v0 with r(v0) = r0 (Fig. 1)",
              f"jump at v0: {cont:.1e}", "agrees" if cont < 1e-9 else "disagrees",
              key="fig1.cont")


# ----- Fig. 2 ----------------------------------------------------------------------------------


def _pressure_panels(ctx: Context, tables: Sequence[tuple[str, pd.DataFrame]], stem: str,
                     title: str, colour_by: str = "piston.frequency",
                     label: str = "f = {:.0f} Hz", logy: bool = False,
                     ncols: int | None = None) -> None:
    plt = _plt()
    ncols = ncols or len(tables)
    nrows = math.ceil(len(tables) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 3.0 * nrows), squeeze=False,
                             layout="constrained")
    for ax, (name, table) in zip(axes.flat, tables):
        done = _done(table)
        keys = sorted(done[colour_by].unique())
        colours = _freq_colors(keys) if len(keys) > 1 else {keys[0]: "k"} if keys else {}
        for k in keys:
            g = done[done[colour_by] == k].sort_values("system.layers")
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
            from matplotlib.cm import ScalarMappable
            from matplotlib.colors import Normalize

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
    _save(ctx, fig, stem)


def _slope_small_n(done: pd.DataFrame, n_cut: float = 0.55) -> pd.Series:
    """d ln P / d ln n over n < n_cut, per frequency."""
    out = {}
    for f, g in done.groupby("piston.frequency"):
        g = g[g["system.layers"] < n_cut]
        if len(g) >= 2:
            out[f] = an.fit_power_law(g["system.layers"], g["lid_pressure"])["theta"]
    return pd.Series(out, dtype=float)


def _nonmonotonic_in_f(done: pd.DataFrame, n_min: float = 4.0, sigmas: float = 3.0):
    """For each n >= n_min: the frequencies where P(f) has a local extremum that stands out
    of the errors by ``sigmas`` on both sides (a resonance-like feature)."""
    found = {}
    for n, g in done[done["system.layers"] >= n_min].groupby("system.layers"):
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


def momentum_balance(done: pd.DataFrame) -> pd.Series:
    """(P_piston - P_lid) / (N m g / L) - 1 per point (g != 0), or (P_piston - P_lid) / P_lid
    at g = 0."""
    weight = (done["system.particles"].astype(float) * done["system.mass"]
              * done["system.gravity"] / done["system.width"])
    diff = done["piston_pressure"] - done["lid_pressure"]
    return pd.Series(np.where(weight > 0, diff / weight.where(weight > 0) - 1,
                              diff / done["lid_pressure"]), index=done.index)


def draw_fig2(ctx: Context) -> None:
    t = ctx.tables
    rv, r95, r07 = t["fig2-rv"], t["fig2-r095"], t["fig2-r07"]
    _pressure_panels(ctx, [("(b) $r(v)$", rv), ("(c) $r = 0.95$", r95),
                           ("(d) $r = 0.7$", r07)], "fig2",
                     "Fig. 2: lid pressure against $n$, $f$ = 10 to 30 Hz (bottom to top), "
                     "$g$ = 9.8 m/s², $h - h_0$ = 15 mm")
    # The maximum near n = 1 is the one below the region n >= 4 where the paper sees a
    # resonance (Sec. III A); the global maximum may be the resonance itself.
    maxima = {name: an.pressure_maxima(tab, n_upto=4.0) for name, tab in
              (("rv", rv), ("r095", r95), ("r07", r07))}
    global_max = {name: an.pressure_maxima(tab) for name, tab in
                  (("rv", rv), ("r095", r95), ("r07", r07))}
    frames = []
    for name, m in maxima.items():
        frames.append(m.assign(law=name, range="n <= 4"))
    for name, m in global_max.items():
        frames.append(m.assign(law=name, range="all n"))
    _table_out(ctx, pd.concat(frames, ignore_index=True), "fig2-maxima")

    d_rv = _done(rv)
    slopes = _slope_small_n(d_rv)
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
    res = _nonmonotonic_in_f(d_rv)
    ctx.claim("(b) r(v): for n ≥ 4 a resonance appears at some frequencies",
              ("P(f) has a significant (3σ) local extremum at "
               + "; ".join(f"n = {n:g}: f = {', '.join(f'{x:.0f}' for x in fs)} Hz"
                           for n, fs in res.items())) if res else
              "no significant local extremum of P(f) at n ≥ 4",
              "agrees" if res else "disagrees", key="fig2.resonance",
              note="criterion: P(f) at fixed n ≥ 4 not monotonic beyond 3 standard errors; "
                   "see also the omission rule in Fig. 4(d)")
    # (c): r = 0.95 is qualitatively different: higher pressures, no maximum near n = 1.
    both = _done(r95).merge(d_rv, on=["system.layers", "piston.frequency"],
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
        res07 = _nonmonotonic_in_f(_done(r07))
        ctx.claim("(d) r = 0.7: P decreases at large n, like (b)",
                  f"P(n = 4) / P_max(n ≤ 4) = {m07['drop_after'].min():.2f} … "
                  f"{m07['drop_after'].max():.2f}; n at max: "
                  f"{m07['n_max'].min():g} … {m07['n_max'].max():g}; resonance-like extrema "
                  f"of P(f) at n = {', '.join(f'{n:g}' for n in res07) or 'none'}",
                  "agrees" if (m07["drop_after"] < 0.9).all() else "partly",
                  key="fig2.d.fall")
    mb = pd.concat([momentum_balance(_done(x)) for x in (rv, r95, r07)])
    ctx.claim("momentum balance P_piston − P_lid = N m g / L (exact on average, SPEC §3)",
              f"relative deviation over {len(mb)} runs: median {mb.abs().median():.1e}, "
              f"max {mb.abs().max():.1e}",
              "agrees" if mb.abs().max() < 0.05 else "partly", key="fig2.momentum",
              note="a correctness check of vibrobox, not a claim of the paper")


# ----- Fig. 3 ----------------------------------------------------------------------------------


def _point_dir(ctx: Context, table: pd.DataFrame, **match: Any):
    sel = table
    for col, value in match.items():
        sel = sel[sel[col] == value]
    sel = _done(sel)
    if sel.empty:
        return None
    return ctx.points_dir / sel["point_id"].iloc[0]


def draw_fig3(ctx: Context) -> None:
    plt = _plt()
    from matplotlib.collections import EllipseCollection

    table = ctx.tables["fig3"]
    cases = [("(a) $r(v)$", "mcnamara-falcon"), ("(b) $r = 0.7$", "constant")]
    fig = plt.figure(figsize=(10, 6.2))
    grid = fig.add_gridspec(3, 2, height_ratios=[1.2, 1.2, 1.6])
    stats = {}
    for row, (title, law) in enumerate(cases):
        d = _point_dir(ctx, table, **{"collisions.law": law})
        ax = fig.add_subplot(grid[row, :])
        if d is None:
            ax.set_title(f"{title}: not run")
            continue
        snap = an.read_snapshot(d, -1)
        width = float(table["system.width"].iloc[0])
        diameter = float(table["system.diameter"].iloc[0])
        lid = snap["lid_z"]
        piston = snap["piston_z"]
        coll = EllipseCollection(np.full(len(snap["x"]), diameter),
                                 np.full(len(snap["x"]), diameter), np.zeros(len(snap["x"])),
                                 units="xy", offsets=np.column_stack([snap["x"], snap["z"]]),
                                 offset_transform=ax.transData, facecolors="0.35",
                                 edgecolors="k", linewidths=0.2)
        ax.add_collection(coll)
        ax.axvline(0.0, color="k", ls="--", lw=0.8)
        ax.axvline(width, color="k", ls="--", lw=0.8)
        if lid is not None:
            ax.axhline(lid, color="k", lw=2)
        if piston is not None:
            ax.fill_between([0, width], piston - 0.002, piston, color="0.6")
            ax.axhline(piston, color="k", lw=1.5)
        ax.set_xlim(-0.004, width + 0.004)
        ax.set_ylim((piston or 0) - 0.003, (lid or 0) + 0.003)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"{title}: snapshot at t = {snap['time']:.3g} s, piston at its lowest "
                     f"point", fontsize=9)
        chamber_mid = 0.5 * ((piston or 0) + (lid or 0))
        n_total = len(snap["z"])
        stats[law] = {
            "upper": float(np.mean(snap["z"] > chamber_mid)),
            "cv": an.horizontal_uniformity(snap["x"], width, bins=10),
            "cv_random": math.sqrt(10 / n_total),
            "dir": d, "lid": lid, "piston": piston, "mid": chamber_mid,
        }
    axp = fig.add_subplot(grid[2, 0])
    axt = fig.add_subplot(grid[2, 1])
    diameter = float(table["system.diameter"].iloc[0])
    for (title, law), colour in zip(cases, ("C0", "C3")):
        s = stats.get(law)
        if s is None:
            continue
        prof, phase = an.read_profiles(s["dir"])
        low = phase[phase["phase"] == phase["phase"].min()]
        frac = prof["density"] * math.pi * diameter**2 / 4
        axp.plot(prof["z"] * 1e3, frac, color=colour, label=f"{title} time average")
        axp.plot(low["z"] * 1e3, low["density"] * math.pi * diameter**2 / 4, color=colour,
                 ls="--", lw=0.8, label=f"{title} piston lowest")
        axt.semilogy(prof["z"] * 1e3, prof["kinetic_energy"], color=colour,
                     label=f"{title} time average")
        axt.semilogy(low["z"] * 1e3, low["kinetic_energy"], color=colour, ls="--", lw=0.8,
                     label=f"{title} piston lowest")
        occupied = prof[prof["density"] > 0.05 * prof["density"].max()]
        if len(occupied) >= 4:
            q = len(occupied) // 4
            lower, upper = occupied.iloc[:q], occupied.iloc[-q:]
            s["ke_low"] = float(np.average(lower["kinetic_energy"], weights=lower["density"]))
            s["ke_high"] = float(np.average(upper["kinetic_energy"], weights=upper["density"]))
            s["rho_low"] = float(lower["density"].mean())
            s["rho_high"] = float(upper["density"].mean())
        zc = prof["z"].to_numpy()
        rho = prof["density"].to_numpy()
        s["upper_avg"] = float(rho[zc > s["mid"]].sum() / rho.sum()) if rho.sum() > 0 else math.nan
    axp.set_xlabel("height z [mm]")
    axp.set_ylabel("area fraction")
    axp.legend(frameon=False)
    axt.set_xlabel("height z [mm]")
    axt.set_ylabel("kinetic energy per disk [J]")
    axt.legend(frameon=False)
    fig.suptitle("Fig. 3: n = 3, f = 30 Hz, g = 9.8 m/s², h − h0 = 15 mm; profiles "
                 "(area fraction, kinetic energy per disk) against height")
    _save(ctx, fig, "fig3")

    rows = []
    for law, s in stats.items():
        rows.append({"law": law, **{k: v for k, v in s.items() if k != "dir"}})
    _table_out(ctx, pd.DataFrame(rows), "fig3-stats")
    _draw_phase_profiles(ctx, [(title, stats[law]["dir"]) for title, law in cases
                               if law in stats], diameter)
    a, b = stats.get("mcnamara-falcon"), stats.get("constant")
    if a:
        ctx.claim("(a) r(v): disks concentrated in the upper half of the chamber",
                  f"fraction above mid-height: snapshot {a['upper']:.2f}, time average "
                  f"{a.get('upper_avg', math.nan):.2f}",
                  "agrees" if a["upper"] > 0.5 and a.get("upper_avg", 0) > 0.5 else "disagrees",
                  key="fig3.a.upper", note="mid-height between the piston's lowest point and "
                                           "the lid")
        ctx.claim("(a) r(v): evenly spread horizontally",
                  f"CV of counts in 10 columns: {a['cv']:.2f} (random: {a['cv_random']:.2f})",
                  "agrees" if a["cv"] < 2.5 * a["cv_random"] else "disagrees",
                  key="fig3.a.even", note="criterion: CV < 2.5 × its value for random "
                                          "positions")
        if "ke_low" in a:
            ctx.claim("(a) r(v): hotter and less dense near the piston, colder and denser by "
                      "the lid",
                      f"kinetic energy per disk, lowest / highest quarter of the bed: "
                      f"{a['ke_low'] / a['ke_high']:.2f}; density: "
                      f"{a['rho_low'] / a['rho_high']:.2f}",
                      "agrees" if a["ke_low"] > a["ke_high"] and a["rho_low"] < a["rho_high"]
                      else "disagrees", key="fig3.a.profile",
                      note="time-averaged profiles")
    if b:
        ctx.claim("(b) r = 0.7: a tight cluster pressed against the lid beside near-empty "
                  "regions",
                  f"CV of counts in 10 columns: {b['cv']:.2f} (random: {b['cv_random']:.2f}); "
                  f"fraction above mid-height {b['upper']:.2f}",
                  "agrees" if b["cv"] > 2.5 * b["cv_random"] and b["upper"] > 0.5
                  else ("partly" if b["upper"] > 0.5 else "disagrees"),
                  key="fig3.b.cluster")


def _draw_phase_profiles(ctx: Context, cases: Sequence[tuple[str, Any]], diameter: float) -> None:
    """Phase-resolved profiles: area fraction and kinetic energy per disk against height and
    piston phase (phase 0: piston at its lowest point), one row per case."""
    plt = _plt()
    if not cases:
        return
    fig, axes = plt.subplots(len(cases), 2, figsize=(10, 2.8 * len(cases)), squeeze=False,
                             layout="constrained")
    for row, (title, d) in enumerate(cases):
        _, phase = an.read_profiles(d)
        if phase.empty:
            continue
        phases = np.sort(phase["phase"].unique())
        z = np.sort(phase["z"].unique())
        grid = phase.pivot(index="z", columns="phase", values="density").reindex(
            index=z, columns=phases).to_numpy() * math.pi * diameter**2 / 4
        energy = phase.pivot(index="z", columns="phase", values="kinetic_energy").reindex(
            index=z, columns=phases).to_numpy()
        step = phases[1] - phases[0] if len(phases) > 1 else 1.0
        p_edges = np.append(phases, phases[-1] + step)
        dz = z[1] - z[0] if len(z) > 1 else 1.0
        z_edges = np.append(z - dz / 2, z[-1] + dz / 2) * 1e3
        im = axes[row, 0].pcolormesh(p_edges, z_edges, grid, cmap="Greys", shading="flat")
        fig.colorbar(im, ax=axes[row, 0], label="area fraction")
        with np.errstate(divide="ignore", invalid="ignore"):
            im2 = axes[row, 1].pcolormesh(p_edges, z_edges, np.log10(energy), cmap="inferno",
                                          shading="flat")
        fig.colorbar(im2, ax=axes[row, 1], label="log10 kinetic energy per disk [J]")
        for ax in axes[row]:
            ax.set_xlabel("piston phase (0: lowest point)")
            ax.set_ylabel("height z [mm]")
            ax.set_title(title)
    fig.suptitle("Fig. 3 beds, phase-resolved: density and kinetic energy against height and "
                 "piston phase")
    _save(ctx, fig, "fig3-phase")


# ----- Fig. 4 ----------------------------------------------------------------------------------


def draw_fig4(ctx: Context) -> None:
    plt = _plt()
    panels = [("fig4a-g0-r095", "(a) g = 0, r = 0.95"), ("fig4b-g0-rv", "(b) g = 0, r(v)"),
              ("fig4c-g98-r095", "(c) g = 9.8, r = 0.95"), ("fig4d-g98-rv", "(d) g = 9.8, r(v)")]
    fig, axes = plt.subplots(2, 2, figsize=(8, 6.2), sharex=True, layout="constrained")
    fits = {}
    for ax, (name, title) in zip(axes.flat, panels):
        e = an.fit_exponents(ctx.tables[name])
        fits[name] = e
        _table_out(ctx, e, f"{name}-exponents")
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
    _save(ctx, fig, "fig4")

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


# ----- convergence -----------------------------------------------------------------------------


def _label_of(row: pd.Series) -> str:
    law = "r(v)" if row["collisions.law"] == "mcnamara-falcon" else \
        f"r={row['collisions.restitution']:g}"
    g = "g=0, " if row["system.gravity"] == 0 else ""
    return f"{g}{law}, n={row['system.layers']:g}, f={row['piston.frequency']:g}"


def draw_convergence(ctx: Context) -> None:
    plt = _plt()
    table = _done(ctx.tables["convergence"])
    lengths = [10, 20, 50, 100, 200, 400, 800, 1600]
    warm = ctx.scale.warmup_periods
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), layout="constrained")
    conv_rows, trans_rows = [], []
    chosen = ctx.scale.measure_periods
    for _, row in table.iterrows():
        ts = pd.read_parquet(ctx.points_dir / row["point_id"] / "timeseries.parquet")
        kw = {"frequency": row["piston.frequency"], "particles": int(row["system.particles"]),
              "width": row["system.width"]}
        c = an.convergence_table(ts, warmup_periods=warm, lengths_periods=lengths, **kw)
        tr = an.transient_table(ts, window_periods=5, upto_periods=150, **kw)
        label = _label_of(row)
        late = an.convergence_table(ts, warmup_periods=warm,
                                    lengths_periods=[c["periods"].max()], **kw)
        p_inf, t_inf = float(late["P"].iloc[0]), float(late["T"].iloc[0])
        axes[0].plot(tr["start_periods"] + 2.5, tr["P"] / p_inf, marker=".", lw=0.8,
                     label=label)
        axes[1].loglog(c["periods"], c["P_rel_err"], marker="o", ms=3, lw=0.8, label=label)
        axes[2].loglog(c["periods"], c["T_rel_err"], marker="o", ms=3, lw=0.8, label=label)
        conv_rows.append(c.assign(point=label))
        trans_rows.append(tr.assign(point=label, P_rel=tr["P"] / p_inf, T_rel=tr["T"] / t_inf))
    axes[0].set_yscale("log")
    axes[0].axvline(warm, color="k", ls="--", lw=0.8)
    axes[0].set_xlabel("time [periods]")
    axes[0].set_ylabel("P (5-period windows) / long-run P")
    axes[0].set_title("warm-up transient (dashed: chosen warm-up)")
    for ax, q in ((axes[1], "P"), (axes[2], "T")):
        ax.axhline(0.02, color="k", ls=":", lw=0.8)
        ax.axvline(chosen, color="k", ls="--", lw=0.8)
        ax.set_xlabel("measurement length [periods]")
        ax.set_ylabel(f"relative standard error of {q}")
        ax.set_title(f"{q}: error against length (dotted: 2 %)")
    axes[0].legend(frameon=False, fontsize=6)
    fig.suptitle("Run lengths: transient from t = 0 and block errors (20 blocks) against "
                 "measurement length")
    _save(ctx, fig, "convergence")
    conv = pd.concat(conv_rows, ignore_index=True) if conv_rows else pd.DataFrame()
    trans = pd.concat(trans_rows, ignore_index=True) if trans_rows else pd.DataFrame()
    _table_out(ctx, conv, "convergence-lengths")
    _table_out(ctx, trans, "convergence-transient")
    if len(conv):
        at = conv[conv["periods"] == chosen]
        worst = at.loc[at["P_rel_err"].idxmax()] if len(at) else None
        if worst is not None:
            ctx.claim(f"run length: {chosen:g} measured periods give standard errors below "
                      f"about 2 % (the issue's criterion)",
                      f"relative error of P at {chosen:g} periods: "
                      f"{at['P_rel_err'].min():.1%} … {at['P_rel_err'].max():.1%} (worst: "
                      f"{worst['point']}); of T: {at['T_rel_err'].min():.1%} … "
                      f"{at['T_rel_err'].max():.1%}",
                      "agrees" if at["P_rel_err"].max() < 0.02 and at["T_rel_err"].max() < 0.02
                      else "partly", key="conv.error")
    if len(trans):
        # Is anything left of the transient after 10 periods? Compare the mean of the windows
        # in [10, warm-up) with the steady value, against the window-to-window noise seen
        # after the warm-up.
        first = trans[trans["start_periods"] == 0]
        worst, verdict_ok = 0.0, True
        for _, g in trans.groupby("point"):
            early = g[(g["start_periods"] >= 10) & (g["start_periods"] < warm)]["P_rel"]
            late = g[g["start_periods"] >= warm]["P_rel"]
            if len(early) < 2 or len(late) < 2:
                continue
            dev = abs(float(early.mean()) - 1)
            noise = float(late.std(ddof=1)) / math.sqrt(len(early))
            worst = max(worst, dev)
            verdict_ok &= dev < 3 * noise + 0.02
        ctx.claim(f"warm-up: {warm:g} periods are enough for the transient",
                  f"first 5 periods: P / P_steady = {first['P_rel'].min():.2f} … "
                  f"{first['P_rel'].max():.2f}; mean over periods 10 … {warm:g}: within "
                  f"{worst:.1%} of the steady value at every point",
                  "agrees" if verdict_ok else "partly", key="conv.warmup",
                  note="criterion: the mean of the 5-period windows from 10 periods to the "
                       "end of the warm-up is within 3 noise errors (+2 %) of the steady P")


# ----- t_c -------------------------------------------------------------------------------------


def draw_tc(ctx: Context) -> None:
    plt = _plt()
    table = _done(pd.concat([t for name, t in ctx.tables.items() if name.startswith("tc")],
                            ignore_index=True)).copy()
    table["point"] = table.apply(_label_of, axis=1)
    ref = table[np.isclose(table["collisions.contact_time"], 1e-5)].set_index("point")
    rows = []
    for _, r in table.iterrows():
        if r["point"] not in ref.index:
            continue
        base = ref.loc[r["point"]]
        out = {"point": r["point"], "contact_time": r["collisions.contact_time"]}
        for q, col in (("P", "lid_pressure"), ("T", "temperature")):
            rel = r[col] / base[col] - 1
            err = math.hypot(r[f"{col}_err"] / base[col],
                             base[f"{col}_err"] * r[col] / base[col] ** 2)
            out[f"{q}"] = r[col]
            out[f"{q}_err"] = r[f"{col}_err"]
            out[f"{q}_change"] = rel
            out[f"{q}_change_err"] = err
        out["tc_elastic_fraction"] = r["tc_elastic_collisions"] / max(r["collisions"], 1)
        rows.append(out)
    res = pd.DataFrame(rows)
    _table_out(ctx, res, "tc-study")
    points = list(dict.fromkeys(res["point"])) if len(res) else []
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=False)
    x = np.arange(len(points))
    for ax, q in zip(axes, ("P", "T")):
        for k, (tc, marker) in enumerate(((1e-7, "s"), (1e-6, "v"), (1e-4, "^"))):
            s = res[np.isclose(res["contact_time"], tc)].set_index("point").reindex(points)
            if s[f"{q}_change"].isna().all():
                continue
            ax.errorbar(x + (k - 1) * 0.15, 100 * s[f"{q}_change"],
                        yerr=100 * s[f"{q}_change_err"], fmt=marker, capsize=2,
                        label=f"t_c = {tc:g} s")
        ax.axhline(0, color="k", lw=0.6)
        ax.set_yscale("symlog", linthresh=5)
        ax.set_xticks(x)
        ax.set_xticklabels(points, rotation=35, ha="right", fontsize=6)
        ax.set_ylabel(f"change of {q} from t_c = 1e-5 s [%]")
        ax.legend(frameon=False)
    fig.suptitle("TC model: P and T when the contact time changes 10× each way")
    _save(ctx, fig, "tc")
    small = res[np.isclose(res["contact_time"], 1e-7)]
    if len(small):
        ctx.claim("t_c → 0 (not in the paper): the dense r(v) beds one more decade down, "
                  "t_c = 1e-7 s",
                  "change of P from t_c = 1e-5 s: " + "; ".join(
                      f"{p}: {100 * c:+.1f} ± {100 * e:.1f} %" for p, c, e in
                      zip(small["point"], small["P_change"], small["P_change_err"])),
                  "n/a", key="tc.1e-07",
                  note="whether P converges as t_c decreases; compare with the t_c = 1e-6 s row")
    for tc in (1e-6, 1e-4):
        s = res[np.isclose(res["contact_time"], tc)]
        if s.empty:
            continue
        sig = s[(s["P_change"].abs() > 3 * s["P_change_err"])]
        ctx.claim(f"results insensitive to t_c over a decade around 1e-5 s (SPEC §2): "
                  f"t_c = {tc:g} s",
                  "change of P: " + "; ".join(f"{p}: {100 * c:+.1f} ± {100 * e:.1f} %"
                                              for p, c, e in zip(s["point"], s["P_change"],
                                                                 s["P_change_err"]))
                  + ". Change of T: " + "; ".join(f"{100 * c:+.1f} %" for c in s["T_change"]),
                  "agrees" if sig.empty else "disagrees",
                  key=f"tc.{tc:g}",
                  note=("significant (> 3σ) at: " + ", ".join(sig["point"])) if len(sig)
                  else "no change beyond 3 standard errors")


# ----- Sec. III C studies ----------------------------------------------------------------------


def _by_frequency_panels(ctx: Context, table: pd.DataFrame, key: str, label: Any, stem: str,
                         title: str, logy: bool = False) -> None:
    freqs = sorted(_done(table)["piston.frequency"].unique())
    panels = [(f"f = {f:g} Hz", table[table["piston.frequency"] == f]) for f in freqs]
    _pressure_panels(ctx, panels, stem, title, colour_by=key, label=label, logy=logy)


def draw_gap(ctx: Context) -> None:
    table = ctx.tables["gap"]
    _by_frequency_panels(ctx, table, "boundary.lid_gap", lambda g: f"h − h0 = {1e3 * g:g} mm",
                         "gap",
                         "Lid gap: P(n) for h − h0 = 5 … 50 mm, r(v)")
    # As for Fig. 2: the maximum near n = 1, below the resonance region n >= 4.
    m = an.pressure_maxima(table, by=("piston.frequency", "boundary.lid_gap"), n_upto=4.0)
    _table_out(ctx, m, "gap-maxima")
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


def _slope_large_n(done: pd.DataFrame, n_from: float = 2.0, n_to: float = math.inf) -> float:
    g = done[(done["system.layers"] >= n_from) & (done["system.layers"] <= n_to)]
    if len(g) < 2:
        return math.nan
    return an.fit_power_law(g["system.layers"], g["lid_pressure"])["theta"]


def draw_rough(ctx: Context) -> None:
    table = ctx.tables["rough"]
    _by_frequency_panels(ctx, table, "collisions.tangential_restitution", "r_t = {:g}",
                         "rough", "Rough disks: P(n) for r = 0.95 and r_t = −1 … 1", logy=True)
    done = _done(table)
    rows = []
    for (f, rt), g in done.groupby(["piston.frequency", "collisions.tangential_restitution"]):
        rows.append({"piston.frequency": f, "r_t": rt, "slope_n_ge_2": _slope_large_n(g),
                     "slope_n_2_to_5": _slope_large_n(g, 2.0, 5.0)})
    slopes = pd.DataFrame(rows)
    _table_out(ctx, slopes, "rough-slopes")
    smooth = done[done["collisions.tangential_restitution"] == -1.0]
    notes = []
    worst = 0.0
    for rt in (1.0, 0.5, -0.5):
        other = done[done["collisions.tangential_restitution"] == rt]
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


def draw_width(ctx: Context) -> None:
    table = ctx.tables["width"]
    _by_frequency_panels(ctx, table, "system.width", lambda w: f"L = {100 * w:g} cm", "width",
                         "Box width: P(n) for L = 10, 20, 40 cm, r(v)")
    done = _done(table)
    ref = done[np.isclose(done["system.width"], 0.20)]
    notes, worst_pct = [], 0.0
    rows = []
    keep = ["system.layers", "piston.frequency", "system.width", "lid_pressure",
            "lid_pressure_err"]
    ref = ref[keep]
    for w in (0.10, 0.40):
        other = done[np.isclose(done["system.width"], w)][keep]
        both = other.merge(ref, on=["system.layers", "piston.frequency"], suffixes=("", "_r"))
        if both.empty:
            continue
        rel = both["lid_pressure"] / both["lid_pressure_r"] - 1
        sig = rel / np.hypot(both["lid_pressure_err"] / both["lid_pressure_r"],
                             both["lid_pressure_err_r"] / both["lid_pressure_r"])
        rows.append(both.assign(rel_change=rel, sigmas=sig)[
            ["system.layers", "piston.frequency", "system.width", "rel_change", "sigmas"]])
        n_worst = both.loc[rel.abs().idxmax(), "system.layers"]
        notes.append(f"L = {100 * w:g} cm: |ΔP/P| median {rel.abs().median():.1%}, max "
                     f"{rel.abs().max():.1%} (at n = {n_worst:g})")
        worst_pct = max(worst_pct, float(rel.abs().quantile(0.9)))
    if rows:
        _table_out(ctx, pd.concat(rows, ignore_index=True), "width-changes")
    ctx.claim("L = 10 and 40 cm change nothing significant", "; ".join(notes),
              "agrees" if worst_pct < 0.1 else "partly" if worst_pct < 0.25 else "disagrees",
              key="width", note="criterion: 90 % of the points within 10 % of L = 20 cm")


def draw_gamma(ctx: Context) -> None:
    plt = _plt()
    high = _done(ctx.tables["gamma"]).copy()
    ref = _done(ctx.tables["gamma-reference"]).copy()
    high["f_ref"] = high["piston.frequency"] / 10
    both = high.merge(ref, left_on=["system.layers", "f_ref"],
                      right_on=["system.layers", "piston.frequency"], suffixes=("", "_r"))
    both["ratio"] = both["lid_pressure"] / both["lid_pressure_r"]
    both["ratio_err"] = both["ratio"] * np.hypot(both["lid_pressure_err"] / both["lid_pressure"],
                                                 both["lid_pressure_err_r"]
                                                 / both["lid_pressure_r"])
    _table_out(ctx, both[["system.layers", "f_ref", "piston.frequency", "lid_pressure",
                          "lid_pressure_err", "lid_pressure_r", "lid_pressure_err_r", "ratio",
                          "ratio_err"]], "gamma-ratios")
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    freqs = sorted(both["f_ref"].unique())
    colours = _freq_colors(freqs)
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
    _save(ctx, fig, "gamma")
    if len(both):
        dev = (both["ratio"] - 1).abs()
        ctx.claim("f × 10 with A / 10 (same V, Γ × 10) changes P by only about 20 %",
                  f"P ratio {both['ratio'].min():.2f} … {both['ratio'].max():.2f}, median "
                  f"|change| {dev.median():.0%}, 90 % of points within {dev.quantile(0.9):.0%}",
                  "agrees" if dev.quantile(0.9) <= 0.3 else
                  "partly" if dev.median() <= 0.3 else "disagrees", key="gamma",
                  note="criterion: 90 % of the points within 30 %")
