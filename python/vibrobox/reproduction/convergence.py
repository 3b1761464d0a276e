"""Run lengths: the warm-up transient from t = 0 and the block errors against the measurement
length at representative points, and whether the chosen lengths are enough."""

from __future__ import annotations

import math

import pandas as pd

from vibrobox import analysis as an
from vibrobox.reproduction.context import Context, Derived, done, point_label
from vibrobox.reproduction.plotting import pyplot, save

__all__ = ["LENGTHS_PERIODS", "claims", "draw", "tables"]

#: Measurement lengths [periods] at which the block errors are evaluated.
LENGTHS_PERIODS = [10, 20, 50, 100, 200, 400, 800, 1600]


def tables(ctx: Context) -> Derived:
    """``convergence-lengths`` (P, T and their relative errors against the measurement length,
    per point) and ``convergence-transient`` (P and T in 5-period windows from t = 0, also
    relative to the long-run value)."""
    table = done(ctx.tables["convergence"])
    warm = ctx.scale.warmup_periods
    conv_rows, trans_rows = [], []
    for _, row in table.iterrows():
        ts = pd.read_parquet(ctx.points_dir / str(row["point_id"]) / "timeseries.parquet")
        kw = {"frequency": row["piston.frequency"], "particles": int(row["system.particles"]),
              "width": row["system.width"]}
        c = an.convergence_table(ts, warmup_periods=warm, lengths_periods=LENGTHS_PERIODS, **kw)
        tr = an.transient_table(ts, window_periods=5, upto_periods=150, **kw)
        label = point_label(row)
        late = an.convergence_table(ts, warmup_periods=warm,
                                    lengths_periods=[c["periods"].max()], **kw)
        p_inf, t_inf = float(late["P"].iloc[0]), float(late["T"].iloc[0])
        conv_rows.append(c.assign(point=label))
        trans_rows.append(tr.assign(point=label, P_rel=tr["P"] / p_inf, T_rel=tr["T"] / t_inf))
    conv = pd.concat(conv_rows, ignore_index=True) if conv_rows else pd.DataFrame()
    trans = pd.concat(trans_rows, ignore_index=True) if trans_rows else pd.DataFrame()
    return {"convergence-lengths": conv, "convergence-transient": trans}


def claims(ctx: Context, derived: Derived) -> None:
    """The chosen measurement gives errors below about 2 %; the warm-up outlasts the
    transient."""
    conv, trans = derived["convergence-lengths"], derived["convergence-transient"]
    warm = ctx.scale.warmup_periods
    chosen = ctx.scale.measure_periods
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


def draw(ctx: Context, derived: Derived) -> None:
    """``convergence.png``/``.pdf``: the transient, and the errors of P and T against length."""
    plt = pyplot()
    conv, trans = derived["convergence-lengths"], derived["convergence-transient"]
    warm = ctx.scale.warmup_periods
    chosen = ctx.scale.measure_periods
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), layout="constrained")
    labels = list(dict.fromkeys(conv["point"])) if len(conv) else []
    for label in labels:
        tr = trans[trans["point"] == label]
        c = conv[conv["point"] == label]
        axes[0].plot(tr["start_periods"] + 2.5, tr["P_rel"], marker=".", lw=0.8, label=label)
        axes[1].loglog(c["periods"], c["P_rel_err"], marker="o", ms=3, lw=0.8, label=label)
        axes[2].loglog(c["periods"], c["T_rel_err"], marker="o", ms=3, lw=0.8, label=label)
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
    save(ctx, fig, "convergence")
