"""`vibrobox sweep SPEC --out DIR` writes only into a new or empty DIR, or one holding the same
sweep (the same resolved base config, and no point of it dropped: a rerun or a grown grid).
Over another sweep, a `vibrobox run` directory or other files it stops with exit code 2, naming
DIR and what is in it, and changes nothing; `--force` replaces only sweep.toml and the tables,
and the finished points the new sweep shares are not run again. Real `vibrobox` processes and a
real dask scheduler with worker processes on loopback."""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from pathlib import Path

import pytest
from support import dask_cluster, requires_core, run_cli

import vibrobox as vb
from vibrobox import sweep as sw
from vibrobox.errors import OutputExistsError

pytestmark = requires_core

SET = """
[set]
"run.warmup_periods" = 2.0
"run.measure_periods" = 10.0
"run.blocks" = 4
"system.layers" = 1.0
"""

A = 'name = "a"\n' + SET + '[grid]\n"piston.frequency" = [15.0, 25.0]\n'


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    with dask_cluster(tmp_path_factory.mktemp("dask-logs"), workers=2) as address:
        yield address


def _file(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _sweep(scheduler: str, spec: Path, out: Path, *extra: str):
    return run_cli("sweep", str(spec), "--out", str(out), "--scheduler", scheduler, *extra)


def _fingerprint(out: Path) -> dict[str, str]:
    """Every file under ``out`` by path, with its sha256."""
    return {str(p.relative_to(out)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(out.rglob("*")) if p.is_file()}


def _mtimes(out: Path) -> dict[str, int]:
    return {p.parent.name: p.stat().st_mtime_ns for p in (out / "points").glob("*/summary.json")}


@pytest.fixture
def sweep_a(tmp_path: Path, scheduler: str) -> Path:
    """DIR holding the finished sweep 'a' (two points)."""
    out = tmp_path / "out"
    proc = _sweep(scheduler, _file(tmp_path, "a.toml", A), out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    return out


def test_another_sweep_on_another_base_is_refused_and_nothing_changes(
        tmp_path: Path, scheduler: str, sweep_a: Path) -> None:
    before = _fingerprint(sweep_a)
    other = _file(tmp_path, "b.toml", 'name = "b"\nbase = { system = { width = 0.05 } }\n' + SET
                  + '[grid]\n"piston.frequency" = [15.0, 25.0]\n')
    proc = _sweep(scheduler, other, sweep_a)
    assert proc.returncode == 2, proc.stderr
    message = proc.stderr
    assert f"'{sweep_a}' holds another sweep, 'a' (2 points) on another base config" in message
    assert "system.width" in message and "--force" in message
    assert "Traceback" not in message
    assert _fingerprint(sweep_a) == before
    # The API refuses the same way, before writing anything.
    with pytest.raises(OutputExistsError, match="another sweep"):
        sw.run_sweep(sw.SweepSpec.from_toml(other), sweep_a, scheduler=scheduler)
    assert _fingerprint(sweep_a) == before


def test_a_sweep_that_drops_points_is_refused(tmp_path: Path, scheduler: str,
                                              sweep_a: Path) -> None:
    before = _fingerprint(sweep_a)
    fewer = _file(tmp_path, "fewer.toml", 'name = "a"\n' + SET
                  + '[grid]\n"piston.frequency" = [15.0, 35.0]\n')
    proc = _sweep(scheduler, fewer, sweep_a)
    assert proc.returncode == 2, proc.stderr
    assert ("1 of its points are not in this sweep (e.g. piston.frequency = 25.0)"
            in proc.stderr)
    # A changed [set] value changes every point: refused too.
    changed = _file(tmp_path, "changed.toml", A.replace('"run.blocks" = 4', '"run.blocks" = 5'))
    proc = _sweep(scheduler, changed, sweep_a)
    assert proc.returncode == 2 and "2 of its points are not in this sweep" in proc.stderr
    # --dry-run refuses as well: the states it would list are another sweep's.
    proc = _sweep(scheduler, changed, sweep_a, "--dry-run")
    assert proc.returncode == 2
    assert _fingerprint(sweep_a) == before


def test_a_run_directory_and_other_files_are_refused(tmp_path: Path, scheduler: str) -> None:
    cfg = _file(tmp_path, "cfg.toml", '[run]\nwarmup_periods = 2.0\nmeasure_periods = 5.0\n'
                                      'blocks = 2\n[system]\nlayers = 1.0\n')
    run_dir = tmp_path / "run"
    proc = run_cli("run", str(cfg), "--out", str(run_dir), "--quiet")
    assert proc.returncode == 0, proc.stderr
    before = _fingerprint(run_dir)
    spec = _file(tmp_path, "a.toml", A)
    proc = _sweep(scheduler, spec, run_dir)
    assert proc.returncode == 2, proc.stderr
    assert f"'{run_dir}' holds the results of `vibrobox run` (config.toml" in proc.stderr
    assert _fingerprint(run_dir) == before

    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine\n")
    proc = _sweep(scheduler, spec, other)
    assert proc.returncode == 2
    assert f"'{other}' is not empty (notes.txt) and holds no sweep" in proc.stderr
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]

    # An empty directory is fine.
    empty = tmp_path / "empty"
    empty.mkdir()
    assert _sweep(scheduler, spec, empty, "--quiet").returncode == 0


def test_the_same_sweep_and_a_grown_grid_continue_in_the_directory(
        tmp_path: Path, scheduler: str, sweep_a: Path) -> None:
    stamps = _mtimes(sweep_a)
    # The sweep as run, from its own sweep.toml.
    proc = _sweep(scheduler, sweep_a / "sweep.toml", sweep_a)
    assert proc.returncode == 0, proc.stderr
    assert "2 points: 2 already done, 0 run" in proc.stdout

    # More values on the grid.
    grown = _file(tmp_path, "grown.toml", 'name = "grown"\n' + SET
                  + '[grid]\n"piston.frequency" = [15.0, 25.0, 35.0]\n')
    proc = _sweep(scheduler, grown, sweep_a)
    assert proc.returncode == 0, proc.stderr
    assert "this sweep adds 1 point to it" in proc.stderr
    assert "3 points: 2 already done, 1 run" in proc.stdout

    # A [set] key moved to the grid with more values: the old points are still points of it.
    wider = _file(tmp_path, "wider.toml", 'name = "wider"\n'
                  + SET.replace('"run.blocks" = 4\n', "")
                  + '[grid]\n"piston.frequency" = [15.0, 25.0, 35.0]\n"run.blocks" = [4, 5]\n')
    proc = _sweep(scheduler, wider, sweep_a)
    assert proc.returncode == 0, proc.stderr
    assert "6 points: 3 already done, 3 run" in proc.stdout
    table = vb.load_sweep(sweep_a)
    assert len(table) == 6 and (table["status"] == "done").all()
    assert sw.SweepSpec.from_toml(sweep_a / "sweep.toml").name == "wider"
    # The points finished first were not written again.
    assert {k: v for k, v in _mtimes(sweep_a).items() if k in stamps} == stamps


def test_force_replaces_the_sweep_and_keeps_the_finished_points(
        tmp_path: Path, scheduler: str, sweep_a: Path) -> None:
    stamps = _mtimes(sweep_a)
    a_points = sw.SweepSpec.from_toml(sweep_a / "sweep.toml").points()
    other = _file(tmp_path, "b.toml", 'name = "b"\n' + SET
                  + '[grid]\n"piston.frequency" = [25.0, 35.0]\n')
    assert _sweep(scheduler, other, sweep_a).returncode == 2
    proc = _sweep(scheduler, other, sweep_a, "--force")
    assert proc.returncode == 0, proc.stderr
    # The shared point (25 Hz) is kept and not run again; only 35 Hz runs.
    assert "2 points: 1 already done, 1 run" in proc.stdout
    shared = a_points[1].id
    assert _mtimes(sweep_a)[shared] == stamps[shared]
    # Nothing else is removed: the old sweep's other point is still there, whole.
    assert sw.point_status(sweep_a / "points", a_points[0].id) == "done"
    # sweep.toml and the tables are the new sweep's.
    assert sw.SweepSpec.from_toml(sweep_a / "sweep.toml").name == "b"
    spec = sw.SweepSpec.from_toml(other)
    assert list(vb.load_sweep(sweep_a)["point_id"]) == [p.id for p in spec.points()]
    # From now on DIR holds sweep b: a rerun needs no --force.
    assert _sweep(scheduler, other, sweep_a, "--quiet").returncode == 0


def test_force_over_a_run_directory_leaves_the_run_alone(tmp_path: Path,
                                                         scheduler: str) -> None:
    cfg = _file(tmp_path, "cfg.toml", '[run]\nwarmup_periods = 2.0\nmeasure_periods = 5.0\n'
                                      'blocks = 2\n[system]\nlayers = 1.0\n')
    out = tmp_path / "run"
    assert run_cli("run", str(cfg), "--out", str(out), "--quiet").returncode == 0
    before = _fingerprint(out)
    proc = _sweep(scheduler, _file(tmp_path, "a.toml", A), out, "--force", "--quiet")
    assert proc.returncode == 0, proc.stderr
    after = _fingerprint(out)
    assert {k: after[k] for k in before} == before
    assert (vb.load_sweep(out)["status"] == "done").all()
