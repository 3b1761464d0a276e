"""Analysis of sweep results: scaling exponents, pressure maxima, profiles, snapshots, and the
convergence of time averages with measurement length (docs/analysis.md lists every helper with
an example). A run directory is read back whole by ``vb.load_run(DIR)``, a sweep's table by
``vb.load_sweep(DIR)``.

- :func:`fit_power_law`, :func:`fit_exponents`: the exponents theta of X ~ V^theta.
- :func:`pressure_maxima`: where P(n) peaks, per frequency.
- :func:`read_profiles`, :func:`read_snapshot`: one point's profiles and snapshots.
- :func:`horizontal_uniformity`: how uniform the bed is across the box (clusters).
- :func:`convergence_table`, :func:`transient_table`: how long the measurement and the warm-up
  must be, from one long run's time series.

How the exponents are fitted (SPEC §3, paper Fig. 4): at fixed n (and whatever else is held
fixed), ln X = theta ln V + c by ordinary least squares over the frequencies, for
X in {T, N_c, dI, P} (``temperature``, ``lid_collision_rate``, ``lid_impulse``,
``lid_pressure``), with V = 4 A f the piston's peak speed. Two standard errors are given: from
the scatter of the points about the line (``theta_err``, the usual OLS one, which also grows
when ln X is not a straight line in ln V), and from the points' own statistical errors
propagated through the fit (``theta_err_stat``). The paper's omission rule: the exponents at an
n are shown only if |ln X_observed - ln X_fitted| < 0.25 for every run and every X at that n
(``shown``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibrobox.io.vtk import read_frame

__all__ = [
    "OMISSION_THRESHOLD",
    "QUANTITIES",
    "convergence_table",
    "fit_exponents",
    "fit_power_law",
    "horizontal_uniformity",
    "pressure_maxima",
    "read_profiles",
    "read_snapshot",
    "transient_table",
]

#: The quantities of Fig. 4: symbol -> results-table column.
QUANTITIES: dict[str, str] = {
    "T": "temperature",
    "N_c": "lid_collision_rate",
    "dI": "lid_impulse",
    "P": "lid_pressure",
}

#: The paper's omission rule: no exponent where a run is this far from the fitted line in ln X.
OMISSION_THRESHOLD = 0.25


def fit_power_law(v: Sequence[float], x: Sequence[float],
                  x_err: Sequence[float] | None = None) -> dict[str, float]:
    """Least squares of ln x on ln v.

    Returns:
        ``theta`` (slope), ``intercept``, ``theta_err`` (from the residuals), ``theta_err_stat``
        (from ``x_err``, NaN without it), ``max_residual`` (largest |ln x - fit|), ``points``.
    """
    lv = np.log(np.asarray(v, dtype=float))
    lx = np.log(np.asarray(x, dtype=float))
    n = lv.size
    if n < 2:
        nan = math.nan
        return {"theta": nan, "intercept": nan, "theta_err": nan, "theta_err_stat": nan,
                "max_residual": nan, "points": n}
    xm = lv.mean()
    sxx = float(np.sum((lv - xm) ** 2))
    theta = float(np.sum((lv - xm) * (lx - lx.mean())) / sxx)
    intercept = float(lx.mean() - theta * xm)
    res = lx - (theta * lv + intercept)
    theta_err = float(math.sqrt(np.sum(res**2) / (n - 2) / sxx)) if n > 2 else math.nan
    if x_err is not None:
        sigma = np.asarray(x_err, dtype=float) / np.asarray(x, dtype=float)
        weights = (lv - xm) / sxx
        theta_err_stat = float(math.sqrt(np.sum((weights * sigma) ** 2)))
    else:
        theta_err_stat = math.nan
    return {"theta": theta, "intercept": intercept, "theta_err": theta_err,
            "theta_err_stat": theta_err_stat, "max_residual": float(np.max(np.abs(res))),
            "points": n}


def fit_exponents(table: pd.DataFrame, *, by: Sequence[str] = ("system.layers",),
                  quantities: Mapping[str, str] = QUANTITIES,
                  threshold: float = OMISSION_THRESHOLD) -> pd.DataFrame:
    """theta_X for each group of rows (default: each n), fitted over the group's piston speeds.

    Only finished points enter a fit. A group whose points are not all finished, or where some
    X is not positive, has no exponents (``shown`` False, ``reason`` says why).

    Returns:
        one row per group and quantity: the ``by`` columns, ``quantity`` (``T``, ``N_c``,
        ``dI``, ``P``), ``theta``, ``theta_err``, ``theta_err_stat``, ``intercept``,
        ``max_residual``, ``points``, ``shown`` (the omission rule over every quantity of the
        group), ``reason``.
    """
    rows = []
    for key, group in table.groupby(list(by), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        done = group[group["status"] == "done"]
        fits = {}
        reason = ""
        if len(done) < len(group):
            reason = f"{len(group) - len(done)} of {len(group)} runs not finished"
        for sym, col in quantities.items():
            values = done[col].to_numpy(dtype=float)
            if len(done) < 2 or not np.all(values > 0):
                fits[sym] = fit_power_law([], [])
                reason = reason or f"{sym} not positive in every run"
                continue
            fits[sym] = fit_power_law(done["piston_speed"], values,
                                      done[f"{col}_err"].to_numpy(dtype=float))
        worst = max((f["max_residual"] for f in fits.values()), default=math.nan)
        shown = not reason and bool(worst < threshold)
        if not reason and not shown:
            worst_sym = max(fits, key=lambda s: fits[s]["max_residual"])
            reason = (f"|ln X - fit| = {worst:.2f} >= {threshold} for {worst_sym} "
                      f"(omission rule)")
        for sym, f in fits.items():
            rows.append({**dict(zip(by, key)), "quantity": sym, **f, "shown": shown,
                         "reason": reason})
    return pd.DataFrame(rows)


def pressure_maxima(table: pd.DataFrame, *, by: Sequence[str] = ("piston.frequency",),
                    n_col: str = "system.layers", y: str = "lid_pressure",
                    n_upto: float | None = None) -> pd.DataFrame:
    """Where P(n) peaks, for each group (default: each frequency), over n <= ``n_upto`` (all n
    when None).

    Returns:
        ``by`` columns, ``n_max`` (the n of the largest P on the grid), ``p_max``, ``interior``
        (the maximum is not at either end of the n grid), ``n_min``, ``n_max_grid``, and
        ``drop_after`` (P at the largest n over ``p_max``).
    """
    rows = []
    done = table[table["status"] == "done"]
    if n_upto is not None:
        done = done[done[n_col] <= n_upto]
    for key, group in done.groupby(list(by), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        g = group.sort_values(n_col)
        if g.empty:
            continue
        i = int(np.argmax(g[y].to_numpy()))
        n_values = g[n_col].to_numpy()
        p = g[y].to_numpy()
        rows.append({**dict(zip(by, key)), "n_max": float(n_values[i]), "p_max": float(p[i]),
                     "interior": 0 < i < len(g) - 1, "n_min": float(n_values[0]),
                     "n_max_grid": float(n_values[-1]), "drop_after": float(p[-1] / p[i])})
    return pd.DataFrame(rows)


# ----- point directories -----------------------------------------------------------------------


def read_profiles(point_dir: str | Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The time-averaged and the phase-resolved height profiles of one point (or run)
    directory: ``profiles.parquet`` (``z`` [m], ``density`` [1/m^2], ``kinetic_energy`` [J
    per disk]) and ``profiles_phase.parquet`` (the same with ``phase``, long form)."""
    d = Path(point_dir)
    return pd.read_parquet(d / "profiles.parquet"), pd.read_parquet(d / "profiles_phase.parquet")


def read_snapshot(point_dir: str | Path, frame: int = -1) -> dict[str, Any]:
    """One snapshot of a point, read back from its VTK files (ASCII or binary).

    Returns:
        ``x``, ``z`` (disk centres [m]), ``vx``, ``vz`` [m/s], ``omega`` [rad/s], ``id``,
        ``radius`` [m], ``time`` [s], ``piston_z`` and ``lid_z`` (heights of the piston and the
        lid [m], None when absent).
    """
    return read_frame(point_dir, frame)


def horizontal_uniformity(x: np.ndarray, width: float, bins: int = 10) -> float:
    """Coefficient of variation of the number of disks in ``bins`` equal columns across the
    box: about 1/sqrt(N/bins) for disks spread at random, much larger for a cluster."""
    counts, _ = np.histogram(np.mod(x, width), bins=bins, range=(0.0, width))
    mean = counts.mean()
    return float(counts.std() / mean) if mean > 0 else math.nan


# ----- convergence -----------------------------------------------------------------------------


def _window(ts: pd.DataFrame, start: float, stop: float, particles: int, width: float,
            blocks: int) -> dict[str, float]:
    """P and T over [start, stop) with block standard errors (blocks of equal length)."""
    t = ts["time"].to_numpy()
    mom = ts["lid_momentum"].to_numpy()
    ke = ts["kinetic_energy"].to_numpy() / particles
    edges = np.linspace(start, stop, blocks + 1)
    idx = np.searchsorted(t, edges - 1e-12 * max(stop, 1.0))
    idx = np.clip(idx, 0, len(t) - 1)
    dt = (stop - start) / blocks
    p_blocks = np.diff(mom[idx]) / dt / width
    t_blocks = np.array([ke[a:b].mean() if b > a else math.nan
                         for a, b in itertools.pairwise(idx)])
    p = float((mom[idx[-1]] - mom[idx[0]]) / (stop - start) / width)
    temp = float(ke[idx[0]:idx[-1]].mean())
    return {"P": p, "P_err": float(p_blocks.std(ddof=1) / math.sqrt(blocks)),
            "T": temp, "T_err": float(np.nanstd(t_blocks, ddof=1) / math.sqrt(blocks))}


def convergence_table(ts: pd.DataFrame, *, frequency: float, particles: int, width: float,
                      warmup_periods: float, lengths_periods: Sequence[float],
                      blocks: int = 20) -> pd.DataFrame:
    """P and T with their block errors for measurements of increasing length, all starting
    after ``warmup_periods``, from one long run's time series (cumulative lid momentum and
    sampled kinetic energy).

    Returns:
        ``periods``, ``P``, ``P_err``, ``P_rel_err``, ``T``, ``T_err``, ``T_rel_err``.
    """
    period = 1.0 / frequency
    t_end = float(ts["time"].iloc[-1])
    rows = []
    for m in lengths_periods:
        start = warmup_periods * period
        stop = start + m * period
        if stop > t_end * (1 + 1e-9):
            continue
        w = _window(ts, start, stop, particles, width, blocks)
        rows.append({"periods": float(m), **w, "P_rel_err": w["P_err"] / w["P"],
                     "T_rel_err": w["T_err"] / w["T"]})
    return pd.DataFrame(rows)


def transient_table(ts: pd.DataFrame, *, frequency: float, particles: int, width: float,
                    window_periods: float = 5, upto_periods: float = 150) -> pd.DataFrame:
    """P and T over consecutive windows from t = 0: the warm-up transient.

    Returns:
        ``start_periods`` (window start), ``P``, ``T``.
    """
    period = 1.0 / frequency
    t_end = float(ts["time"].iloc[-1])
    rows = []
    start = 0.0
    while (start + window_periods) * period <= min(upto_periods * period, t_end) * (1 + 1e-9):
        w = _window(ts, start * period, (start + window_periods) * period, particles, width, 2)
        rows.append({"start_periods": start, "P": w["P"], "T": w["T"]})
        start += window_periods
    return pd.DataFrame(rows)
