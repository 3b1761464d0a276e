"""A sweep point is done only if its files verify: every point directory ends with
manifest.json (name, size and sha256 of every other file, written last), checked together with
its JSON before the point counts as done. A truncated file, a flipped byte, a deleted file, a
deleted manifest, JSON that does not parse: `load_sweep` reports the point as damaged, never as
done, and a rerun says so and runs it again. Real `vibrobox sweep` processes and a real dask
scheduler with worker processes on loopback."""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Callable, Iterator
from pathlib import Path

import pandas as pd
import pytest
from support import dask_cluster, requires_core, run_cli

import vibrobox as vb
from vibrobox import sweep as sw

pytestmark = requires_core

SPEC = """
name = "integrity"
[set]
"run.warmup_periods" = 2.0
"run.measure_periods" = 10.0
"run.blocks" = 4
"system.layers" = 1.0
[grid]
"piston.frequency" = [14.0, 16.0, 18.0, 20.0, 22.0, 24.0]
"""

# Columns that depend on the machine, not on the physics.
TIMING = {"wall_seconds", "collisions_per_second", "events_per_second", "cpu_seconds",
          "task_seconds", "worker"}


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    with dask_cluster(tmp_path_factory.mktemp("dask-logs"), workers=2) as address:
        yield address


def _truncate(d: Path) -> None:
    path = d / "summary.json"
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _flip_a_byte(d: Path) -> None:
    path = d / "timeseries.parquet"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))


def _delete_a_file(d: Path) -> None:
    (d / "profiles.parquet").unlink()


def _delete_the_manifest(d: Path) -> None:
    (d / sw.MANIFEST_FILE).unlink()


def _bad_json_with_a_matching_manifest(d: Path) -> None:
    # Even a manifest that agrees with the files does not make unreadable JSON a result.
    path = d / "summary.json"
    path.write_text('{"lid_pressure": ')
    manifest = json.loads((d / sw.MANIFEST_FILE).read_text())
    manifest["files"]["summary.json"] = {"size": path.stat().st_size,
                                         "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}
    (d / sw.MANIFEST_FILE).write_text(json.dumps(manifest))


#: How each of the first five points is damaged, and what the report says about it.
DAMAGE: list[tuple[Callable[[Path], None], str]] = [
    (_truncate, "summary.json has "),
    (_flip_a_byte, "timeseries.parquet does not match its sha256 in the manifest"),
    (_delete_a_file, "profiles.parquet is missing"),
    (_delete_the_manifest, "no manifest.json"),
    (_bad_json_with_a_matching_manifest, "summary.json is not valid JSON"),
]


def test_every_point_has_a_manifest_of_its_files(tmp_path: Path, scheduler: str) -> None:
    spec_path = tmp_path / "s.toml"
    spec_path.write_text(SPEC)
    out = tmp_path / "out"
    proc = run_cli("sweep", str(spec_path), "--out", str(out), "--scheduler", scheduler, "-q")
    assert proc.returncode == 0, proc.stderr
    for point in sw.SweepSpec.from_toml(spec_path).points():
        d = out / "points" / point.id
        manifest = json.loads((d / sw.MANIFEST_FILE).read_text())
        files = {p.relative_to(d).as_posix() for p in d.rglob("*") if p.is_file()}
        assert set(manifest["files"]) == files - {sw.MANIFEST_FILE}
        for name, entry in manifest["files"].items():
            data = (d / name).read_bytes()
            assert entry == {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}
        assert sw.point_status(out / "points", point.id) == "done"


def test_damaged_points_are_reported_and_run_again(tmp_path: Path, scheduler: str) -> None:
    spec_path = tmp_path / "s.toml"
    spec_path.write_text(SPEC)
    out = tmp_path / "out"
    proc = run_cli("sweep", str(spec_path), "--out", str(out), "--scheduler", scheduler, "-q")
    assert proc.returncode == 0, proc.stderr
    original = vb.load_sweep(out)
    points = sw.SweepSpec.from_toml(spec_path).points()
    for point, (damage, _) in zip(points, DAMAGE):
        damage(out / "points" / point.id)
    intact = points[len(DAMAGE)]

    # load_sweep checks the points again: the damaged ones are damaged, with what is wrong,
    # and no values; the table on disk said "done".
    assert (pd.read_parquet(out / "results.parquet")["status"] == "done").all()
    table = vb.load_sweep(out).set_index("point_id")
    for point, (_, reason) in zip(points, DAMAGE):
        row = table.loc[point.id]
        assert row["status"] == "damaged", reason
        assert row["error"].startswith("damaged: ") and reason in row["error"]
        assert pd.isna(row["lid_pressure"]) and pd.isna(row["temperature"])
        assert sw.point_status(out / "points", point.id) == "damaged"
    assert table.loc[intact.id, "status"] == "done"
    assert (vb.load_sweep(out, verify=False)["status"] == "done").all()

    # The rerun says which points are damaged and why, and runs each of them again.
    proc = run_cli("sweep", str(spec_path), "--out", str(out), "--scheduler", scheduler)
    assert proc.returncode == 0, proc.stderr
    for point, (_, reason) in zip(points, DAMAGE):
        line = re.search(rf"point {point.id} is damaged \((.*)\); running it again", proc.stderr)
        assert line and reason in line.group(1), proc.stderr
    assert intact.id not in proc.stderr
    assert (f"{len(points)} points: 1 already done, {len(DAMAGE)} run, 0 failed, "
            f"{len(DAMAGE)} damaged and run again") in proc.stdout
    again = vb.load_sweep(out)
    assert (again["status"] == "done").all()
    # The same numbers as the first time (the engine is deterministic).
    physics = [c for c in original.columns if c not in TIMING]
    pd.testing.assert_frame_equal(again[physics], original[physics])
    for point in points:
        assert sw.point_status(out / "points", point.id) == "done"


def test_run_points_reports_damaged_points(tmp_path: Path, scheduler: str) -> None:
    spec = sw.SweepSpec.from_toml(_write(tmp_path))
    points = spec.points()[:2]
    report = sw.run_points(points, tmp_path / "points", scheduler=scheduler)
    assert report.done == 2
    _truncate(tmp_path / "points" / points[0].id)
    lines: list[str] = []
    report = sw.run_points(points, tmp_path / "points", scheduler=scheduler, log=lines.append)
    assert (report.skipped, report.done, report.damaged) == (1, 1, 1)
    assert list(report.damaged_points) == [points[0].id]
    assert len(lines) == 1 and "is damaged (summary.json has" in lines[0]


def _write(tmp_path: Path) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(SPEC)
    return path
