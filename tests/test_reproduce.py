"""The reproduction: exponent fits and the omission rule on synthetic data, and
`vibrobox reproduce --quick` end to end (the quick tier's versions of the issue's assertions).

The quick runs use the reduced scale of vibrobox.reproduction.studies.QUICK (20 + 100 periods,
few n); they do not depend on the full reproduction having been run.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from support import requires_core, run_cli

from vibrobox import analysis as an
from vibrobox.reproduction import studies
from vibrobox.reproduction.fig1 import restitution

# ----- analysis on synthetic data --------------------------------------------------------------


def test_power_law_fit_recovers_the_exponent_and_its_errors() -> None:
    v = 4 * 0.025 * np.arange(10, 31, 2.0)
    x = 3.0 * v**1.5
    fit = an.fit_power_law(v, x, 0.01 * x)
    assert fit["theta"] == pytest.approx(1.5, abs=1e-12)
    assert fit["intercept"] == pytest.approx(math.log(3.0))
    assert fit["theta_err"] == pytest.approx(0.0, abs=1e-9)
    assert fit["max_residual"] == pytest.approx(0.0, abs=1e-12)
    # 1 % errors on 11 points spread over ln V in [ln 1, ln 3]: SE = 0.01 / sqrt(Sxx).
    lv = np.log(v)
    assert fit["theta_err_stat"] == pytest.approx(0.01 / math.sqrt(np.sum((lv - lv.mean())**2)))


def _synthetic_table(theta: dict[str, float], bump: float = 0.0) -> pd.DataFrame:
    rows = []
    for n in (1.0, 3.0):
        for f in studies.FREQUENCIES:
            v = 4 * 0.025 * f
            row = {"status": "done", "system.layers": n, "piston.frequency": f,
                   "piston_speed": v}
            for sym, col in an.QUANTITIES.items():
                value = v ** theta[sym]
                if n == 3.0 and f == 20.0:
                    value *= math.exp(bump)
                row[col] = value
                row[f"{col}_err"] = 0.01 * value
            rows.append(row)
    return pd.DataFrame(rows)


def test_exponents_and_the_omission_rule() -> None:
    theta = {"T": 2.0, "N_c": 1.0, "dI": 1.0, "P": 2.0}
    e = an.fit_exponents(_synthetic_table(theta, bump=0.3))
    one = e[e["system.layers"] == 1.0].set_index("quantity")
    for sym, value in theta.items():
        assert one.loc[sym, "theta"] == pytest.approx(value)
    assert one["shown"].all()
    # One run 0.3 off the power law in every X at n = 3: the paper does not show that n.
    three = e[e["system.layers"] == 3.0]
    assert not three["shown"].any()
    assert "omission rule" in three["reason"].iloc[0]
    # Just under the threshold it is shown.
    e2 = an.fit_exponents(_synthetic_table(theta, bump=0.2))
    assert e2[e2["system.layers"] == 3.0]["shown"].all()


def test_pressure_maxima_find_the_peak_of_p_of_n() -> None:
    n = np.array([0.25, 0.5, 1.0, 2.0, 4.0])
    table = pd.DataFrame({"status": "done", "system.layers": n, "piston.frequency": 20.0,
                          "lid_pressure": n * np.exp(-n)})
    m = an.pressure_maxima(table)
    assert m["n_max"].iloc[0] == 1.0 and bool(m["interior"].iloc[0])
    assert m["drop_after"].iloc[0] == pytest.approx(4 * math.exp(-4) / math.exp(-1))


def test_convergence_table_from_a_time_series() -> None:
    f, n_disks, width = 20.0, 10, 0.2
    t = np.arange(0, 100 / f + 1e-9, 1 / (32 * f))  # samples up to the end, inclusive
    rng = np.random.default_rng(1)
    rate = 0.3 * width  # P = 0.3 N/m exactly on average
    ts = pd.DataFrame({"time": t, "lid_momentum": rate * t,
                       "kinetic_energy": n_disks * (1e-5 + 1e-7 * rng.standard_normal(t.size))})
    c = an.convergence_table(ts, frequency=f, particles=n_disks, width=width, warmup_periods=10,
                             lengths_periods=[10, 50, 90, 200])
    assert list(c["periods"]) == [10, 50, 90]  # 200 periods do not fit in the series
    assert c["P"].to_numpy() == pytest.approx(0.3)
    assert c["T"].to_numpy() == pytest.approx(1e-5, rel=1e-3)
    assert (c["T_rel_err"] < 0.01).all()


@requires_core
def test_restitution_law_of_fig1() -> None:
    """Fig. 1 draws the engine's own r(v) (through the binding): Eq. (1) with r0 = 0.95 at
    v0 = 0.3 m/s."""
    assert restitution(np.array([0.3]))[0] == pytest.approx(0.95)
    assert restitution(np.array([1.0]))[0] == pytest.approx(0.703, abs=1e-3)
    assert restitution(np.array([0.0]))[0] == 1.0


def test_every_target_has_sweeps_that_validate() -> None:
    for scale in (studies.QUICK, studies.FULL):
        for target in studies.TARGETS:
            for spec in studies.sweeps_for(target, scale):
                assert spec.points(), (scale.name, target, spec.name)


def test_gap_and_reference_curves_reuse_fig2_points() -> None:
    s = studies.FULL
    fig2 = {p.id for spec in studies.fig2_sweeps(s) for p in spec.points()}
    gap15 = [p.id for p in studies.gap_sweeps(s)[0].points()
             if p.config.boundary.lid_gap == 0.015]
    assert gap15 and set(gap15) <= fig2
    fig4cd = [p.id for spec in studies.fig4_sweeps(s)[2:] for p in spec.points()]
    assert set(fig4cd) <= fig2


# ----- vibrobox reproduce --quick (compiled engine) -------------------------------------------


def _exponents(out: Path, name: str) -> pd.DataFrame:
    return pd.read_csv(out / "tables" / f"{name}-exponents.csv")


@requires_core
def test_reproduce_quick_fig2_fig4(tmp_path: Path) -> None:
    """The issue's quick assertions: Fig. 4(a) exponents at n = 1 are 2, 1, 1, 2 for P, dI,
    N_c, T within 0.05 (dimensional analysis at g = 0 and constant r), and the r(v) curve of
    Fig. 2(b) at f = 20 Hz peaks between n = 0.5 and n = 2; a rerun reuses every point."""
    out = tmp_path / "repro"
    proc = run_cli("reproduce", "fig2", "fig4", "--quick", "--out", str(out), "--workers", "2",
                   "--quiet", timeout=600)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    for stem in ("fig2", "fig4"):
        for suffix in (".png", ".pdf"):
            assert (out / f"{stem}{suffix}").stat().st_size > 1000
        assert not (out / f"{stem}.error.txt").exists()

    a = _exponents(out, "fig4a-g0-r095")
    at1 = a[np.isclose(a["system.layers"], 1.0)].set_index("quantity")
    for sym, expected in {"P": 2.0, "dI": 1.0, "N_c": 1.0, "T": 2.0}.items():
        assert at1.loc[sym, "theta"] == pytest.approx(expected, abs=0.05), sym
        assert bool(at1.loc[sym, "shown"])

    maxima = pd.read_csv(out / "tables" / "fig2-maxima.csv")
    rv20 = maxima[(maxima["law"] == "rv") & (maxima["piston.frequency"] == 20.0)]
    assert 0.5 <= float(rv20["n_max"].iloc[0]) <= 2.0
    assert bool(rv20["interior"].iloc[0])

    claims = json.loads((out / "claims.json").read_text())
    assert {c["target"] for c in claims} == {"fig2", "fig4"}
    assert all(c["verdict"] in ("agrees", "partly", "disagrees", "n/a") for c in claims)
    tables = {p.name for p in (out / "tables").glob("*.csv")}
    assert {"fig2-rv.csv", "fig4b-g0-rv.csv", "fig4a-g0-r095-exponents.csv"} <= tables
    assert (out / "sweeps" / "fig2-rv.toml").is_file()
    assert (out / ".gitignore").read_text().strip().endswith("runs/")

    # Resume: the rerun runs nothing (every point counted as skipped) and redraws.
    timing = json.loads((out / "timing.json").read_text())
    first = {t: r["points"] for t, r in timing["targets"].items()}
    proc = run_cli("reproduce", "fig2", "fig4", "--quick", "--out", str(out), "--workers", "1",
                   "--quiet", timeout=300)
    assert proc.returncode == 0, proc.stderr
    timing = json.loads((out / "timing.json").read_text())
    for target, points in first.items():
        assert timing["targets"][target]["skipped"] == points
        assert timing["targets"][target]["run"] == 0


@requires_core
def test_reproduce_quick_every_other_target_draws(tmp_path: Path) -> None:
    """Every other target at the quick scale runs and draws its figure (so none can rot)."""
    out = tmp_path / "repro"
    targets = ["fig1", "fig3", "convergence", "tc", "gap", "width", "rough", "gamma", "dim3",
               "waveform"]
    proc = run_cli("reproduce", *targets, "--quick", "--out", str(out), "--workers", "2",
                   "--quiet", timeout=600)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    for target in targets:
        assert not (out / f"{target}.error.txt").exists(), \
            (out / f"{target}.error.txt").read_text()
        assert (out / f"{target}.png").is_file() and (out / f"{target}.pdf").is_file()
    claims = json.loads((out / "claims.json").read_text())
    assert {c["target"] for c in claims} == set(targets)
    assert (out / "claims.md").read_text().startswith("| target |")
    # The 3D bed balances momentum per area at every point (a 5 % criterion, met by far).
    dim3 = {c["key"]: c for c in claims if c["target"] == "dim3"}
    assert dim3["dim3.momentum"]["verdict"] == "agrees", dim3["dim3.momentum"]
    assert {"dim3.max", "dim3.theta", "dim3.box"} <= set(dim3)
    wave = {c["key"]: c for c in claims if c["target"] == "waveform"}
    assert wave["waveform.momentum"]["verdict"] == "agrees", wave["waveform.momentum"]
    assert {"waveform.same_v", "waveform.theta", "waveform.max.v"} <= set(wave)


def test_unknown_target_is_a_usage_error(tmp_path: Path) -> None:
    proc = run_cli("reproduce", "fig9", "--out", str(tmp_path / "x"))
    assert proc.returncode == 2 and "fig9" in proc.stderr
