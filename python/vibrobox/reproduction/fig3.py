"""Fig. 3: snapshots and height profiles of two beds (n = 3, f = 30 Hz; r(v) and r = 0.7),
where the disks are and how hot, and the paper's claims about them."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from vibrobox import analysis as an
from vibrobox.reproduction.context import Context, Derived, point_dir
from vibrobox.reproduction.plotting import pyplot, save

__all__ = ["CASES", "claims", "draw", "tables"]

#: The two beds: panel title and restitution law.
CASES = [("(a) $r(v)$", "mcnamara-falcon"), ("(b) $r = 0.7$", "constant")]


def _snapshot_stats(snap: dict[str, Any], width: float) -> dict[str, Any]:
    """Where the disks of the last snapshot are: the fraction above mid-chamber, and how even
    they are across the box (CV of counts in 10 columns, and its value for random x)."""
    lid, piston = snap["lid_z"], snap["piston_z"]
    chamber_mid = 0.5 * ((piston or 0) + (lid or 0))
    return {
        "upper": float(np.mean(snap["z"] > chamber_mid)),
        "cv": an.horizontal_uniformity(snap["x"], width, bins=10),
        "cv_random": math.sqrt(10 / len(snap["z"])),
        "lid": lid, "piston": piston, "mid": chamber_mid,
    }


def _profile_stats(prof: pd.DataFrame, mid: float) -> dict[str, float]:
    """Kinetic energy and density of the lowest and highest quarter of the occupied bed, and
    the time-averaged fraction of disks above mid-chamber."""
    stats: dict[str, float] = {}
    occupied = prof[prof["density"] > 0.05 * prof["density"].max()]
    if len(occupied) >= 4:
        q = len(occupied) // 4
        lower, upper = occupied.iloc[:q], occupied.iloc[-q:]
        stats["ke_low"] = float(np.average(lower["kinetic_energy"], weights=lower["density"]))
        stats["ke_high"] = float(np.average(upper["kinetic_energy"], weights=upper["density"]))
        stats["rho_low"] = float(lower["density"].mean())
        stats["rho_high"] = float(upper["density"].mean())
    zc = prof["z"].to_numpy()
    rho = prof["density"].to_numpy()
    stats["upper_avg"] = float(rho[zc > mid].sum() / rho.sum()) if rho.sum() > 0 else math.nan
    return stats


def tables(ctx: Context) -> Derived:
    """``fig3-stats`` (one row per law), and for the drawing each bed's point directory."""
    table = ctx.tables["fig3"]
    width = float(table["system.width"].iloc[0])
    stats: dict[str, dict[str, Any]] = {}
    dirs: dict[str, Any] = {}
    for _title, law in CASES:
        d = point_dir(ctx, table, **{"collisions.law": law})
        if d is None:
            continue
        dirs[law] = d
        s = _snapshot_stats(an.read_snapshot(d, -1), width)
        prof, _ = an.read_profiles(d)
        s.update(_profile_stats(prof, s["mid"]))
        stats[law] = s
    rows = [{"law": law, **s} for law, s in stats.items()]
    return {"fig3-stats": pd.DataFrame(rows), "stats": stats, "dirs": dirs}


def claims(ctx: Context, derived: Derived) -> None:
    """(a) r(v): concentrated in the upper half, even across, hotter and thinner near the
    piston; (b) r = 0.7: a tight cluster by the lid."""
    stats = derived["stats"]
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


def draw(ctx: Context, derived: Derived) -> None:
    """``fig3.png``/``.pdf`` (the snapshots and the profiles) and ``fig3-phase`` (the
    phase-resolved profiles)."""
    plt = pyplot()
    from matplotlib.collections import EllipseCollection

    table = ctx.tables["fig3"]
    stats, dirs = derived["stats"], derived["dirs"]
    width = float(table["system.width"].iloc[0])
    diameter = float(table["system.diameter"].iloc[0])
    fig = plt.figure(figsize=(10, 6.2))
    grid = fig.add_gridspec(3, 2, height_ratios=[1.2, 1.2, 1.6])
    for row, (title, law) in enumerate(CASES):
        ax = fig.add_subplot(grid[row, :])
        if law not in dirs:
            ax.set_title(f"{title}: not run")
            continue
        snap = an.read_snapshot(dirs[law], -1)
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
    axp = fig.add_subplot(grid[2, 0])
    axt = fig.add_subplot(grid[2, 1])
    for (title, law), colour in zip(CASES, ("C0", "C3")):
        if law not in stats:
            continue
        prof, phase = an.read_profiles(dirs[law])
        low = phase[phase["phase"] == phase["phase"].min()]
        frac = prof["density"] * math.pi * diameter**2 / 4
        axp.plot(prof["z"] * 1e3, frac, color=colour, label=f"{title} time average")
        axp.plot(low["z"] * 1e3, low["density"] * math.pi * diameter**2 / 4, color=colour,
                 ls="--", lw=0.8, label=f"{title} piston lowest")
        axt.semilogy(prof["z"] * 1e3, prof["kinetic_energy"], color=colour,
                     label=f"{title} time average")
        axt.semilogy(low["z"] * 1e3, low["kinetic_energy"], color=colour, ls="--", lw=0.8,
                     label=f"{title} piston lowest")
    axp.set_xlabel("height z [mm]")
    axp.set_ylabel("area fraction")
    axp.legend(frameon=False)
    axt.set_xlabel("height z [mm]")
    axt.set_ylabel("kinetic energy per disk [J]")
    axt.legend(frameon=False)
    fig.suptitle("Fig. 3: n = 3, f = 30 Hz, g = 9.8 m/s², h − h0 = 15 mm; profiles "
                 "(area fraction, kinetic energy per disk) against height")
    save(ctx, fig, "fig3")
    _draw_phase_profiles(ctx, [(title, dirs[law]) for title, law in CASES if law in dirs],
                         diameter)


def _draw_phase_profiles(ctx: Context, cases: Sequence[tuple[str, Any]], diameter: float) -> None:
    """Phase-resolved profiles: area fraction and kinetic energy per disk against height and
    piston phase (phase 0: piston at its lowest point), one row per case."""
    plt = pyplot()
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
    save(ctx, fig, "fig3-phase")
