"""Sweeps: the sweep file, point identity, running on dask (a LocalCluster, and a real
``dask scheduler`` with ``dask worker`` processes on loopback), resume, failures, the results
table."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import pandas as pd
import pytest
from support import dask_cluster, requires_core, run_cli

import vibrobox as vb
from vibrobox import sweep as sw
from vibrobox.errors import ConfigError

SHORT = {"run.warmup_periods": 2.0, "run.measure_periods": 10.0, "run.blocks": 5}

SWEEP_TOML = """
name = "small"
[set]
"run.warmup_periods" = 2.0
"run.measure_periods" = 10.0
"run.blocks" = 5
[grid]
"system.layers" = [0.5, 1.0]
piston.frequency = [15.0, 25.0]
[[zip]]
"collisions.law" = ["mcnamara-falcon", "constant"]
"collisions.restitution" = [0.95, 0.7]
"""

#: How a point stopped by the engine's watchdog is recorded (StallError is an EngineError).
STALL = ("EngineError", "StallError")

# Columns that depend on the machine, not on the physics.
TIMING = {"wall_seconds", "collisions_per_second", "events_per_second", "cpu_seconds",
          "task_seconds", "worker"}


def write_sweep(tmp_path: Path, text: str = SWEEP_TOML) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(text)
    return path


# ----- the sweep file (no engine needed) -------------------------------------------------------


def test_grid_is_a_cartesian_product_and_zip_steps_together(tmp_path: Path) -> None:
    spec = sw.SweepSpec.from_toml(write_sweep(tmp_path))
    assert spec.name == "small"
    assert spec.swept_keys == ["system.layers", "piston.frequency", "collisions.law",
                               "collisions.restitution"]
    overrides = spec.overrides()
    assert len(overrides) == 2 * 2 * 2
    # The first grid key varies slowest, zip groups last and fastest.
    assert [(o["system.layers"], o["piston.frequency"], o["collisions.law"])
            for o in overrides[:3]] == [(0.5, 15.0, "mcnamara-falcon"), (0.5, 15.0, "constant"),
                                        (0.5, 25.0, "mcnamara-falcon")]
    assert all(o["run.measure_periods"] == 10.0 for o in overrides)
    assert {(o["collisions.law"], o["collisions.restitution"]) for o in overrides} == {
        ("mcnamara-falcon", 0.95), ("constant", 0.7)}
    points = spec.points()
    assert [p.index for p in points] == list(range(8))
    assert points[1].config.collisions.restitution == 0.7


def test_base_path_is_relative_to_the_sweep_file(tmp_path: Path) -> None:
    (tmp_path / "cfg").mkdir()
    (tmp_path / "cfg" / "bed.toml").write_text("[system]\nlayers = 3.0\n")
    path = tmp_path / "s.toml"
    path.write_text('base = "cfg/bed.toml"\n[grid]\n"piston.frequency" = [10.0, 20.0]\n')
    spec = sw.SweepSpec.from_toml(path)
    assert spec.base.resolved.particles == 300
    assert [p.config.piston.frequency for p in spec.points()] == [10.0, 20.0]


def test_inline_base_table(tmp_path: Path) -> None:
    spec = sw.SweepSpec.from_dict({"base": {"system": {"layers": 1.0}},
                                   "grid": {"system": {"gravity": [0.0, 9.8]}},
                                   "set": {"run.sample_interval": 0.001}})
    assert [p.config.system.gravity for p in spec.points()] == [0.0, 9.8]
    assert all(p.config.resolved.particles == 100 for p in spec.points())


@pytest.mark.parametrize("text, words", [
    ('colour = 1\n', "unknown key"),
    ('[grid]\n"system.layers" = 1.0\n', "non-empty list"),
    ('[grid]\n"system.layers" = []\n', "non-empty list"),
    ('[[zip]]\n"system.layers" = [1.0, 2.0]\n"piston.frequency" = [10.0]\n',
     "different lengths"),
    ('[set]\n"system.layers" = 1.0\n[grid]\n"system.layers" = [1.0]\n', "both"),
    ('[grid]\n"system.diamter" = [1.0]\n', "system.diamter"),
    ('[grid]\n"system.layers" = [1.0, -2.0]\n', "system.layers"),
    ('version = 2\n', "version"),
])
def test_bad_sweep_files_are_config_errors(tmp_path: Path, text: str, words: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=words):
        sw.SweepSpec.from_toml(path).points()


def test_point_id_is_the_md5_of_the_sorted_statepoint_and_ignores_how_it_was_given() -> None:
    a = vb.Config.default().with_overrides({"system.layers": 1, "piston.frequency": 20})
    b = vb.Config.from_dict({"system": {"particles": 100}})
    assert sw.statepoint(a) != sw.statepoint(b)  # layers vs particles: different inputs …
    c = vb.Config.from_dict({"piston": {"frequency": 20.0}, "system": {"layers": 1.0}})
    assert sw.point_id(sw.statepoint(a)) == sw.point_id(sw.statepoint(c))  # … same config
    sp = sw.statepoint(a)
    assert "vibrobox_version" not in sp
    assert sw.point_id(sp) == hashlib.md5(json.dumps(sp, sort_keys=True).encode()).hexdigest()
    # Stable across releases: the statepoint is the documented resolved config.
    assert sp["piston"] == {"amplitude": 0.025, "frequency": 20.0, "waveform": "two-parabola"}


def test_duplicate_points_appear_once() -> None:
    spec = sw.SweepSpec(name="d", base=vb.Config.default(),
                        grid={"system.layers": [1.0, 1.0, 2.0]})
    assert len(spec.points()) == 2


def test_sweep_file_round_trips(tmp_path: Path) -> None:
    spec = sw.SweepSpec.from_toml(write_sweep(tmp_path))
    again = tmp_path / "again.toml"
    again.write_text(spec.to_toml())
    assert [p.id for p in sw.SweepSpec.from_toml(again).points()] == [p.id for p in
                                                                       spec.points()]


# ----- running (compiled engine) ---------------------------------------------------------------


@requires_core
def test_sweep_runs_resumes_and_tabulates(tmp_path: Path) -> None:
    spec = sw.SweepSpec.from_toml(write_sweep(tmp_path))
    out = tmp_path / "out"
    seen = []
    report, table = sw.run_sweep(spec, out, workers=2, progress=lambda s: seen.append(
        (s.finished, s.done, s.failed, s.running)))
    assert (report.total, report.skipped, report.done, report.failed) == (8, 0, 8, 0)
    assert seen[-1][:3] == (8, 8, 0)
    assert report.cpu_seconds > 0

    # One directory per point, named by its id, with the files of `vibrobox run`.
    for p in spec.points():
        d = out / "points" / p.id
        for name in ("config.toml", "summary.json", "timeseries.parquet", "profiles.parquet",
                     "profiles_phase.parquet", "signac_statepoint.json", "point.json"):
            assert (d / name).is_file(), name
        assert json.loads((d / "signac_statepoint.json").read_text()) == p.statepoint
        assert vb.Config.from_toml(d / "config.toml").engine_config() == \
            p.config.engine_config()
    assert not [x for x in (out / "points").iterdir() if x.name.startswith(".")]

    # The table: one row per point, in order, parameters then values with their errors.
    loaded = vb.load_sweep(out)
    assert list(loaded["point_id"]) == [p.id for p in spec.points()]
    assert (loaded["status"] == "done").all()
    assert list(loaded.columns[:3]) == ["point_id", "status", "error"]
    for col in sw.PARAMETER_COLUMNS + sw.SUMMARY_COLUMNS:
        assert col in loaded.columns, col
    assert (loaded["lid_pressure"] > 0).all() and (loaded["lid_pressure_err"] > 0).all()
    assert list(loaded["system.particles"]) == [50] * 4 + [100] * 4
    assert loaded["piston_speed"].iloc[0] == pytest.approx(4 * 0.025 * 15.0)
    csv = pd.read_csv(out / "results.csv")
    assert list(csv.columns) == list(loaded.columns)
    summary = json.loads((out / "points" / loaded["point_id"].iloc[3] / "summary.json")
                         .read_text())
    assert loaded["lid_pressure"].iloc[3] == summary["lid_pressure"]

    # Resume: every point is skipped (counted), nothing is rewritten.
    stamps = {d.name: (d / "summary.json").stat().st_mtime_ns for d in (out / "points").iterdir()}
    report2, table2 = sw.run_sweep(spec, out, workers=1)
    assert (report2.skipped, report2.done, report2.failed) == (8, 0, 0)
    assert {d.name: (d / "summary.json").stat().st_mtime_ns
            for d in (out / "points").iterdir()} == stamps
    pd.testing.assert_frame_equal(table2, table)

    # A finished point that is lost is run again; the others are skipped.
    lost = spec.points()[5].id
    import shutil

    shutil.rmtree(out / "points" / lost)
    report3, _ = sw.run_sweep(spec, out, workers=1)
    assert (report3.skipped, report3.done) == (7, 1)
    assert vb.load_sweep(out).set_index("point_id").loc[lost, "lid_pressure"] == \
        table.set_index("point_id").loc[lost, "lid_pressure"]


@requires_core
def test_a_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path: Path) -> None:
    # watchdog_events = 1000 within watchdog_seconds = 10 s: the bed makes far more events than
    # that, so the engine stops with a watchdog error at once.
    spec = sw.SweepSpec(name="f", base=vb.Config.default().with_overrides(SHORT),
                        zips=({"run.watchdog_seconds": [1e-9, 10.0],
                               "run.watchdog_events": [1_000_000, 1000]},))
    out = tmp_path / "out"
    report, table = sw.run_sweep(spec, out, workers=2)
    assert (report.done, report.failed) == (1, 1)
    bad = spec.points()[1].id
    # The watchdog's error: EngineError, or its subclass StallError where the engine names it.
    assert bad in report.errors and report.errors[bad].startswith(STALL)
    info = json.loads((out / "points" / bad / "point.json").read_text())
    assert info["status"] == "failed" and info["error"]["type"] in STALL
    assert (out / "points" / bad / "signac_statepoint.json").is_file()
    assert not (out / "points" / bad / "summary.json").exists()
    assert list(table["status"]) == ["done", "failed"]
    assert table["error"].iloc[1].startswith(STALL) and pd.isna(table["lid_pressure"].iloc[1])
    # A rerun skips the finished point and runs the failed one again.
    report2, _ = sw.run_sweep(spec, out, workers=1)
    assert (report2.skipped, report2.done, report2.failed) == (1, 0, 1)


@requires_core
def test_cli_sweep_dry_run_and_exit_codes(tmp_path: Path) -> None:
    path = write_sweep(tmp_path)
    out = tmp_path / "out"
    proc = run_cli("sweep", str(path), "--out", str(out), "--dry-run")
    assert proc.returncode == 0, proc.stderr
    assert "8 points" in proc.stdout and "missing" in proc.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text('[grid]\n"system.layers" = [-1.0]\n')
    proc = run_cli("sweep", str(bad), "--out", str(out))
    assert proc.returncode == 2 and "system.layers" in proc.stderr


@requires_core
def test_sweep_through_a_real_scheduler_matches_the_local_cluster(tmp_path: Path) -> None:
    """`dask scheduler` and `dask worker` processes on loopback, `vibrobox sweep --scheduler`:
    the same results, bit for bit, as a LocalCluster (the engine is deterministic)."""
    path = write_sweep(tmp_path)
    local = tmp_path / "local"
    proc = run_cli("sweep", str(path), "--out", str(local), "--workers", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr

    with dask_cluster(tmp_path / "dask-logs", workers=2) as address:
        remote = tmp_path / "remote"
        # A relative --out: the workers, started elsewhere, write where the client reads.
        proc = run_cli("sweep", str(path), "--out", "remote", "--scheduler", address,
                       "--quiet", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        a, b = vb.load_sweep(local), vb.load_sweep(remote)
        physics = [c for c in a.columns if c not in TIMING]
        pd.testing.assert_frame_equal(a[physics], b[physics])
        workers = set(b["worker"])
        assert len(workers) >= 1 and all(w and ":" in w for w in workers)
        # The points ran in the scheduler's workers, not in the client.
        client_pid = str(os.getpid())
        assert all(not w.endswith(f":{client_pid}") for w in workers)

        # The fallback for workers without the client's file system: the results travel back
        # and the client writes the points; the same table.
        back = tmp_path / "back"
        proc = run_cli("sweep", str(path), "--out", str(back), "--scheduler", address,
                       "--write-points", "client", "--quiet")
        assert proc.returncode == 0, proc.stderr
        c = vb.load_sweep(back)
        pd.testing.assert_frame_equal(a[physics], c[physics])
        for pid in c["point_id"]:
            assert sw.verify_point(back / "points" / pid).status == "done"

