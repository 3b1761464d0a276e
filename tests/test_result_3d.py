"""The user's side of a 3D result, without the engine: snapshot dicts with y, vy and the omega
vector, a run directory written and read back (``load_run``), the units of the summary (per
area in 3D: docs/model.md), the end-of-run table and ``vibrobox config`` of a 3D bed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from support import ROOT, run_cli

import vibrobox as vb
from test_vtk_3d import synthetic_3d
from vibrobox.observables import SUMMARY, mean_names, unit_in
from vibrobox.result import Result, load_run, snapshot_dict

BED_3D = {"system": {"dimensions": 3, "width": 0.02, "depth": 0.03, "layers": 1.0},
          "run": {"warmup_periods": 1, "measure_periods": 2}, "output": {"snapshots": 2}}


def test_a_3d_engine_snapshot_becomes_arrays_with_y_and_the_omega_vector() -> None:
    raw = synthetic_3d(7)
    raw["omega"] = raw["omega"].tolist()  # whatever sequence the engine returns
    snap = snapshot_dict(raw)
    for key in ("x", "y", "z", "vx", "vy", "vz"):
        assert snap[key].dtype == np.float64 and snap[key].shape == (7,)
    assert snap["omega"].shape == (7, 3)
    np.testing.assert_array_equal(snap["omega"], np.asarray(raw["omega"]))
    two_d = snapshot_dict({"x": [0.1], "z": [0.2], "vx": [0.0], "vz": [1.0], "omega": [3.0],
                           "time": 1.0, "piston_z": -0.01})
    assert set(two_d) == {"x", "z", "vx", "vz", "omega", "time", "piston_z"}
    assert two_d["omega"].shape == (1,)


def test_a_3d_run_directory_reads_back(tmp_path: Path) -> None:
    cfg = vb.Config.from_dict(BED_3D)
    n = cfg.resolved.particles
    snaps = []
    for k, t in enumerate(cfg.resolved.snapshot_times):
        s = synthetic_3d(n, k)
        s["time"] = t
        snaps.append(s)
    summary = {"particles": n, "partial": False}
    empty = pd.DataFrame({"z": pd.Series(dtype=float)})
    result = Result(config=cfg, summary=summary, timeseries=empty, profiles=empty,
                    profiles_phase=empty, snapshots=snaps)
    out = result.write(tmp_path / "run")
    back = load_run(out)
    assert back.config.resolved.dimensions == 3
    assert len(back.snapshots) == 2
    for got, snap in zip(back.snapshots, snaps, strict=True):
        for key in ("x", "y", "z", "vx", "vy", "vz", "omega"):
            np.testing.assert_array_equal(got[key], snap[key], err_msg=key)
        assert got["piston_z"] == snap["piston_z"]


def test_pressures_are_per_length_in_2d_and_per_area_in_3d() -> None:
    for name in ("lid_pressure", "piston_pressure", "virial_pressure"):
        assert unit_in(name, 2) == SUMMARY[name].unit == "N/m"
        assert unit_in(name, 3) == "N/m^2"
        assert unit_in(f"{name}_err", 3) == "N/m^2"
    for name in ("temperature", "lid_impulse", "lid_collision_rate", "power_injected"):
        assert unit_in(name, 3) == unit_in(name, 2) == SUMMARY[name].unit
    with pytest.raises(KeyError):
        unit_in("no_such_value", 3)


def test_the_end_of_run_table_gives_3d_units() -> None:
    from vibrobox.cli.run import _summary_table

    summary = {name: 1.0 for name in mean_names()} | {f"{n}_err": 0.1 for n in mean_names()}
    labels = {dim: list(_summary_table(summary, dim).columns[0]._cells) for dim in (2, 3)}
    assert "lid_pressure [N/m]" in labels[2] and "lid_pressure [N/m^2]" in labels[3]
    assert "temperature [J]" in labels[3]


def test_vibrobox_config_prints_a_3d_bed() -> None:
    proc = run_cli("config", str(ROOT / "examples" / "bed_3d.toml"))
    assert proc.returncode == 0, proc.stderr
    assert "# derived: 3D, N = " in proc.stdout and "volume fraction" in proc.stdout
    again = vb.Config.from_toml_str(proc.stdout)
    assert again.to_dict() == vb.Config.from_toml(ROOT / "examples" / "bed_3d.toml").to_dict()


def test_vibrobox_config_names_a_bad_dimension() -> None:
    proc = run_cli("config", "--set", "system.dimensions=4")
    assert proc.returncode == 2
    assert "system.dimensions = 4" in proc.stderr + proc.stdout


def synthetic_observers_3d(cfg: vb.Config, seed: int = 0) -> tuple[dict, dict, dict]:
    """What the engine's velocities(), fields() and fields_phase() give for a 3D bed, computed
    here from Gaussian velocities as the engine computes them (the 3D engine is not built yet):
    histograms of vx, vy, vz and the speed per band, and fields averaged over y."""
    rng = np.random.default_rng(seed)
    o, r = cfg.output, cfg.resolved
    z_lo, z_hi = -r.amplitude, r.height
    n = 5000
    v = rng.normal(0.0, 0.3, size=(n, 3))
    z = rng.uniform(z_lo, z_hi, size=n)
    band_of = np.minimum(((z - z_lo) / (z_hi - z_lo) * o.velocity_bands).astype(int),
                         o.velocity_bands - 1)
    cols: dict[str, list] = {k: [] for k in ("band", "z_min", "z_max", "component", "v_lo",
                                             "v_hi", "v", "density", "count", "samples",
                                             "outside", "mean", "variance", "kurtosis")}
    h = (z_hi - z_lo) / o.velocity_bands
    for band in range(-1, o.velocity_bands):
        rows = np.ones(n, bool) if band < 0 else band_of == band
        z0, z1 = (z_lo, z_hi) if band < 0 else (z_lo + band * h, z_lo + (band + 1) * h)
        for k, comp in enumerate(("vx", "vy", "vz", "speed")):
            x = v[rows, k] if k < 3 else np.linalg.norm(v[rows], axis=1)
            lo, hi = (-2.4, 2.4) if k < 3 else (0.0, 2.4)
            edges = np.linspace(lo, hi, o.velocity_bins + 1)
            count, _ = np.histogram(x, edges)
            c = x - x.mean()
            for name, value in (("band", band), ("z_min", z0), ("z_max", z1),
                                ("component", comp)):
                cols[name] += [value] * o.velocity_bins
            cols["v_lo"] += list(edges[:-1])
            cols["v_hi"] += list(edges[1:])
            cols["v"] += list(0.5 * (edges[:-1] + edges[1:]))
            cols["density"] += list(count / (x.size * np.diff(edges)))
            cols["count"] += list(count)
            cols["samples"] += [x.size] * o.velocity_bins
            cols["outside"] += [x.size - int(count.sum())] * o.velocity_bins
            cols["mean"] += [x.mean()] * o.velocity_bins
            cols["variance"] += [c.var()] * o.velocity_bins
            cols["kurtosis"] += [np.mean(c**4) / c.var() ** 2] * o.velocity_bins
    nx, nz = o.fields or (1, 1)
    cell = np.arange(nx * nz)
    grid = {"x": (cell % nx + 0.5) * cfg.system.width / nx,
            "z": z_lo + (cell // nx + 0.5) * (z_hi - z_lo) / nz}
    quantities = ("density", "vx", "vy", "vz", "temperature", "temperature_xx",
                  "temperature_yy", "temperature_zz")
    fields = dict(grid)
    for q in quantities:
        fields[q] = rng.uniform(0.1, 1.0, nx * nz)
        fields[f"{q}_err"] = rng.uniform(0.0, 0.01, nx * nz)
    phase = {"phase": np.repeat(np.arange(r.phase_bins) / r.phase_bins, nx * nz),
             "x": np.tile(grid["x"], r.phase_bins), "z": np.tile(grid["z"], r.phase_bins)}
    for q in quantities:
        phase[q] = rng.uniform(0.1, 1.0, nx * nz * r.phase_bins)
    return cols, fields, phase


def test_a_3d_run_with_velocities_and_fields_reads_back_and_plots(tmp_path: Path) -> None:
    """The 3D layout (vy among the components, temperature_yy among the fields, cells that
    are slabs through the depth) is what load_run verifies and the plots draw."""
    import vibrobox.plots as vp
    from vibrobox.result import field_frame, velocity_frame

    cfg = vb.Config.from_dict({**BED_3D, "output": {"velocity_histograms": True,
                                                    "velocity_bands": 2, "velocity_bins": 24,
                                                    "fields": [4, 3]}})
    velocities, fields, phase = synthetic_observers_3d(cfg)
    summary = {"particles": cfg.resolved.particles, "partial": False, "sonine_a2": 0.01,
               "sonine_a2_err": 0.02}
    ts = pd.DataFrame({"time": [0.1], "piston_phase": [0.5], "piston_z": [0.0],
                       "measuring": [True]})
    empty = pd.DataFrame({"z": pd.Series(dtype=float)})
    result = Result(config=cfg, summary=summary, timeseries=ts, profiles=empty,
                    profiles_phase=empty, velocities=velocity_frame(velocities),
                    fields=field_frame(fields), fields_phase=field_frame(phase))
    out = result.write(tmp_path / "run")
    back = load_run(out, snapshots=False)
    for name in ("velocities", "fields", "fields_phase"):
        pd.testing.assert_frame_equal(getattr(back, name), getattr(result, name),
                                      check_exact=True)
    labels = [t.get_text() for t in vp.velocities(out).axes[0].get_legend().get_texts()]
    assert [t.split(":")[0] for t in labels] == ["Maxwellian", "vx", "vy", "vz"]
    assert "averaged over y" in vp.fields(out).axes[0].get_title(loc="left")
    assert vp.fields(out, quantity="temperature_yy") is not None
