"""Reading results back: ``vb.load_run(DIR)`` returns the :class:`Result` that wrote DIR — its
summary, tables and snapshots exactly — and refuses a directory whose files do not parse,
naming the file."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from support import requires_core

import vibrobox as vb
from vibrobox.result import RunDirectoryError

pytestmark = requires_core

SMALL = {"system": {"particles": 30, "width": 0.05}}
CASES = {
    "piston-binary": {
        **SMALL,
        "run": {"warmup_periods": 1, "measure_periods": 2, "samples_per_period": 8,
                "blocks": 2},
        "output": {"frames_per_period": 2, "snapshot_warmup": True},
    },
    "walls-ascii": {
        **SMALL, "boundary": {"z": "walls"},
        "run": {"warmup_seconds": 0.01, "measure_seconds": 0.02, "sample_interval": 0.001,
                "blocks": 2},
        "output": {"snapshot_interval": 0.005, "snapshot_format": "ascii"},
    },
    "periodic": {
        **SMALL, "boundary": {"z": "periodic", "height": 0.02}, "system": {
            "particles": 30, "width": 0.05, "gravity": 0.0},
        "collisions": {"law": "constant", "restitution": 1.0},
        "run": {"warmup_seconds": 0.01, "measure_seconds": 0.02, "sample_interval": 0.001,
                "blocks": 2},
        "output": {"snapshots": 3},
    },
    "observed": {
        **SMALL,
        "run": {"warmup_periods": 1, "measure_periods": 2, "samples_per_period": 8,
                "blocks": 2},
        "output": {"snapshots": 2, "velocity_histograms": True, "velocity_bands": 2,
                   "fields": [3, 2]},
    },
}


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


def assert_results_equal(got: vb.Result, want: vb.Result) -> None:
    assert got.config.to_dict() == want.config.to_dict()
    assert set(got.summary) == set(want.summary)
    for key, value in want.summary.items():
        assert _same(got.summary[key], value), (key, got.summary[key], value)
    for name in ("timeseries", "profiles", "profiles_phase", "velocities", "fields",
                 "fields_phase"):
        if getattr(want, name) is None:
            assert getattr(got, name) is None, name
        else:
            pd.testing.assert_frame_equal(getattr(got, name), getattr(want, name),
                                          check_exact=True)
    assert len(got.snapshots) == len(want.snapshots)
    for mine, theirs in zip(got.snapshots, want.snapshots):
        assert set(mine) == set(theirs)
        for key in ("x", "z", "vx", "vz", "omega"):
            assert mine[key].dtype == theirs[key].dtype
            assert np.array_equal(mine[key], theirs[key]), key
        assert mine["time"] == theirs["time"]
        assert _same(mine["piston_z"], theirs["piston_z"])
    for key, value in got.counters.items():
        assert want.counters[key] == value


@pytest.fixture(scope="module", params=sorted(CASES))
def written(request: pytest.FixtureRequest,
            tmp_path_factory: pytest.TempPathFactory) -> tuple[vb.Result, Path]:
    result = vb.Simulation(vb.Config.from_dict(CASES[request.param])).run(handle_signals=False)
    out = result.write(tmp_path_factory.mktemp(request.param) / "run")
    return result, out


def test_load_run_gives_the_result_that_wrote_the_directory(
        written: tuple[vb.Result, Path]) -> None:
    result, out = written
    loaded = vb.load_run(out)
    assert isinstance(loaded, vb.Result)
    assert_results_equal(loaded, result)
    assert loaded.snapshots  # every case has some
    assert set(loaded.counters) >= {"events", "collisions", "tc_elastic_collisions"}


def test_what_load_run_gives_writes_the_same_files(written: tuple[vb.Result, Path],
                                                   tmp_path: Path) -> None:
    _, out = written
    again = vb.load_run(out).write(tmp_path / "again")
    for path in sorted(p for p in out.rglob("*") if p.is_file()):
        assert (again / path.relative_to(out)).read_bytes() == path.read_bytes(), path.name


def test_without_snapshots_it_reads_the_tables_only(written: tuple[vb.Result, Path]) -> None:
    _, out = written
    assert vb.load_run(out, snapshots=False).snapshots == []


@pytest.mark.parametrize(("name", "damage", "words"), [
    ("summary.json", "{not json", "summary.json' does not parse as a JSON summary"),
    ("config.toml", "seed = [", "config.toml' does not parse as a vibrobox config"),
    ("timeseries.parquet", "PAR1 garbage", "timeseries.parquet' does not parse as a Parquet"),
    ("snapshots/frame_0001.vtp", "<VTKFile", "frame_0001.vtp' does not parse as VTK PolyData"),
    ("snapshots.pvd", "<VTKFile", "snapshots.pvd' does not parse as a VTK collection"),
    ("profiles.parquet", None, "not a complete vibrobox run directory: profiles.parquet is "
                               "missing"),
])
def test_a_directory_whose_files_do_not_parse_is_refused_naming_the_file(
        written: tuple[vb.Result, Path], tmp_path: Path, name: str, damage: str | None,
        words: str) -> None:
    _, out = written
    broken = tmp_path / "broken"
    shutil.copytree(out, broken)
    if damage is None:
        (broken / name).unlink()
    else:
        (broken / name).write_text(damage)
    with pytest.raises(RunDirectoryError) as info:
        vb.load_run(broken)
    assert words in str(info.value)
    assert str(broken) in str(info.value)


def test_snapshots_that_are_not_the_configs_are_refused(written: tuple[vb.Result, Path],
                                                        tmp_path: Path) -> None:
    _, out = written
    broken = tmp_path / "fewer"
    shutil.copytree(out, broken)
    pvd = broken / "snapshots.pvd"
    lines = pvd.read_text().splitlines()
    pvd.write_text("\n".join(line for line in lines if "frame_0000" not in line))
    with pytest.raises(RunDirectoryError, match="snapshots that are not the"):
        vb.load_run(broken)
