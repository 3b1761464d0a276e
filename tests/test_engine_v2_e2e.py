"""End to end with engine v2's features (issue 8): a real 3D bed and a sine-driven bed, through
``vibrobox run`` and through the Python API, the 3D snapshots read back by OVITO, VTK's reader
and vibrobox.

Each test needs its feature in the compiled engine and is skipped, saying so, while the engine
refuses a config that uses the feature (:func:`vibrobox.config.features.engine_features` asks the
engine itself).

What is checked: the run completes and writes every file; the summary's units in the
end-of-run table are per area in 3D; the snapshots are (N, 3) where they should be, inside the
box (0 <= y < L_y, above the piston) and bit for bit the same in the files as in process; the
piston follows its waveform at every sample, z_p(t) = -(A/2)(1 + cos 2 pi f t) for the sine;
and the momentum balance P_piston - P_lid = N m g / (L_x L_y) of docs/model.md holds within
15 % (a short run: the bed's momentum change over the window is not negligible; the engine's
validation tier checks it tightly).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from support import ROOT, requires_core, run_cli

import vibrobox as vb
from test_vtk_3d import check_ovito_3d, check_vtk_3d
from vibrobox.analysis import read_snapshot
from vibrobox.config.features import engine_features
from vibrobox.io.writers import OUTPUT_FILES

pytestmark = requires_core


def _needs(feature: str, what: str) -> pytest.MarkDecorator:
    return pytest.mark.skipif(
        feature not in engine_features(),
        reason=f"this build of the engine has no {what} yet (vibrobox._core refuses an engine "
               f"config that asks for it); rebuild with `pip install -e .` once it lands")


requires_3d = _needs("3d", "3D support")
requires_sine = _needs("sine", "sine piston")

#: examples/bed_3d.toml, shortened.
SHORT_3D = {"run.warmup_periods": 4, "run.measure_periods": 8, "output.snapshots": 3}
#: examples/sine_bed.toml, shortened.
SHORT_SINE = {"run.warmup_periods": 10, "run.measure_periods": 20, "output.snapshots": 2}


def set_args(overrides: dict) -> list[str]:
    return [arg for key, value in overrides.items() for arg in ("--set", f"{key}={value}")]


def cli_run(example: str, overrides: dict, out: Path) -> str:
    proc = run_cli("run", str(ROOT / "examples" / example), "--out", str(out),
                   *set_args(overrides), timeout=600)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    for name in OUTPUT_FILES:
        assert (out / name).is_file(), name
    return proc.stdout


def check_piston_follows_its_waveform(result: vb.Result) -> None:
    cfg = result.config
    a, f = cfg.resolved.amplitude, cfg.piston.frequency
    ts = result.timeseries
    t = ts["time"].to_numpy()
    if cfg.piston.waveform == "sine":
        expected = -(a / 2) * (1 + np.cos(2 * np.pi * f * t))
    else:  # two parabolas, t0 = T/4
        t0 = 1 / (4 * f)
        u = np.mod(t + t0, 4 * t0) - t0  # in [-t0, 3 t0)
        expected = np.where(u <= t0, (a / 2) * (u / t0) ** 2 - a,
                            -(a / 2) * ((u - 2 * t0) / t0) ** 2)
    np.testing.assert_allclose(ts["piston_z"].to_numpy(), expected, rtol=0, atol=1e-12 * a)


def check_momentum_balance(result: vb.Result, area: float) -> None:
    s, cfg = result.summary, result.config
    weight = s["particles"] * cfg.system.mass * cfg.system.gravity / area
    assert s["piston_pressure"] - s["lid_pressure"] == pytest.approx(weight, rel=0.15)


@requires_3d
def test_a_3d_bed_through_the_cli_and_the_api(tmp_path: Path) -> None:
    out = tmp_path / "out"
    stdout = cli_run("bed_3d.toml", SHORT_3D, out)
    assert "lid_pressure [N/m^2]" in stdout and "lid_pressure [N/m]" not in stdout

    cfg = vb.Config.from_toml(ROOT / "examples" / "bed_3d.toml").with_overrides(SHORT_3D)
    assert vb.Config.from_toml(out / "config.toml").engine_config() == cfg.engine_config()
    summary = json.loads((out / "summary.json").read_text())
    r = cfg.resolved
    assert summary["particles"] == r.particles == 300 and summary["partial"] is False

    result = vb.Simulation(cfg).run()
    for key in ("lid_pressure", "piston_pressure", "temperature", "collisions"):
        assert result.summary[key] == summary[key], key  # the same run, in process
    snaps = result.snapshots
    assert [s["time"] for s in snaps] == list(r.snapshot_times)
    assert r.depth is not None
    for snap in snaps:
        n = r.particles
        for key in ("x", "y", "z", "vx", "vy", "vz"):
            assert snap[key].shape == (n,), key
        assert snap["omega"].shape == (n, 3)
        assert np.all((snap["x"] >= 0) & (snap["x"] < cfg.system.width))
        assert np.all((snap["y"] >= 0) & (snap["y"] < r.depth))
        radius = cfg.system.diameter / 2
        assert np.all(snap["z"] >= snap["piston_z"] + radius * (1 - 1e-9))
        assert np.all(snap["z"] <= r.height - radius * (1 - 1e-9))
    radius = cfg.system.diameter / 2
    check_ovito_3d(out, snaps, radius)
    check_vtk_3d(out, snaps, r.height, width=cfg.system.width, depth=r.depth, radius=radius)
    for k, snap in enumerate(snaps):
        got = read_snapshot(out, k)
        assert got["dimensions"] == 3
        for key in ("x", "y", "z", "vx", "vy", "vz", "omega"):
            np.testing.assert_array_equal(got[key], snap[key], err_msg=key)
    back = vb.load_run(out)
    np.testing.assert_array_equal(back.snapshots[-1]["omega"], snaps[-1]["omega"])

    check_piston_follows_its_waveform(result)
    check_momentum_balance(result, cfg.system.width * r.depth)
    # temperature is the translational kinetic energy per particle, as in 2D.
    ts = result.timeseries
    measured = ts[ts["measuring"]]
    assert result.summary["temperature"] == pytest.approx(
        measured["kinetic_energy"].mean() / r.particles, rel=1e-9)


@requires_sine
def test_a_sine_bed_through_the_cli_and_the_api(tmp_path: Path) -> None:
    out = tmp_path / "out"
    stdout = cli_run("sine_bed.toml", SHORT_SINE, out)
    assert "lid_pressure [N/m]" in stdout
    cfg = vb.Config.from_toml(ROOT / "examples" / "sine_bed.toml").with_overrides(SHORT_SINE)
    assert cfg.engine_config()["waveform"] == "sine"
    result = vb.Simulation(cfg).run()
    summary = json.loads((out / "summary.json").read_text())
    assert result.summary["collisions"] == summary["collisions"] > 0
    check_piston_follows_its_waveform(result)
    # Snapshots at the piston's lowest point, -A, as for the two parabolas.
    for snap in result.snapshots:
        assert snap["piston_z"] == pytest.approx(-cfg.piston.amplitude, abs=1e-12)
    check_momentum_balance(result, cfg.system.width)


@requires_3d
@requires_sine
def test_a_3d_bed_on_a_sine(tmp_path: Path) -> None:
    cfg = vb.Config.from_toml(ROOT / "examples" / "bed_3d.toml").with_overrides(
        {**SHORT_3D, "piston.waveform": "sine"})
    result = vb.Simulation(cfg).run()
    assert not result.partial
    check_piston_follows_its_waveform(result)
    assert cfg.resolved.depth is not None
    check_momentum_balance(result, cfg.system.width * cfg.resolved.depth)
    assert math.isfinite(result.summary["lid_pressure"])
