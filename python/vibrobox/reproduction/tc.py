"""The TC model's contact time t_c (not in the paper): P and T when t_c changes tenfold each
way from 1e-5 s, and whether the results depend on it."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from vibrobox.reproduction.context import Context, Derived, done, point_label
from vibrobox.reproduction.plotting import pyplot, save

__all__ = ["claims", "draw", "tables"]


def tables(ctx: Context) -> Derived:
    """``tc-study``: per point and t_c, P and T and their change from t_c = 1e-5 s (with
    errors), and the fraction of collisions the TC model made elastic."""
    table = done(pd.concat([t for name, t in ctx.tables.items() if name.startswith("tc")],
                            ignore_index=True)).copy()
    table["point"] = table.apply(point_label, axis=1)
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
    return {"tc-study": res}


def claims(ctx: Context, derived: Derived) -> None:
    """t_c = 1e-7 s (reported); t_c = 1e-6 and 1e-4 s change nothing beyond 3 standard
    errors."""
    res = derived["tc-study"]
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


def draw(ctx: Context, derived: Derived) -> None:
    """``tc.png``/``.pdf``: the change of P and T per point and t_c."""
    plt = pyplot()
    res = derived["tc-study"]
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
    save(ctx, fig, "tc")
