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
