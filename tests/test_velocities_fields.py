"""Velocity distributions and coarse-grained fields (issue 10) from TOML keys to files and back:
the config keys and their errors, what a real run records (histograms that integrate to one,
fields that hold every disk), load_run's verification of the files, and sweep points that
need them. The physics (a Maxwellian in equilibrium, fat tails in a bed) is tested against the
engine in crates/vibrobox-core/tests/velocity_distributions.rs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from support import requires_core

import vibrobox as vb
from vibrobox.result import RunDirectoryError

pytestmark = requires_core

BED = {
    "system": {"particles": 40, "width": 0.05},
    "run": {"warmup_periods": 2, "measure_periods": 4, "samples_per_period": 8, "blocks": 4},
}
OBSERVED = {**BED, "output": {"velocity_histograms": True, "velocity_bands": 3,
                              "velocity_bins": 40, "fields": [5, 4]}}


def config(**output: object) -> vb.Config:
    return vb.Config.from_dict({**BED, "output": output})


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[vb.Result, Path]:
    result = vb.Simulation(vb.Config.from_dict(OBSERVED)).run(handle_signals=False)
    return result, result.write(tmp_path_factory.mktemp("observed") / "run")


# ----- the config ---------------------------------------------------------------------------


@pytest.mark.parametrize(("output", "key", "words"), [
    ({"fields": [4]}, "output.fields", "must be two numbers of cells, [nx, nz]"),
    ({"fields": [0, 4]}, "output.fields", "each number of cells must be in 1 ... 100000"),
    ({"fields": [2000, 2000]}, "output.fields", "must be at most 2000000: use fewer cells"),
    ({"fields": [4.0, 2]}, "output.fields.0", "output.fields.0 = 4.0: must be an integer"),
    ({"velocity_bands": 2}, "output.velocity_bands",
     "give it with output.velocity_histograms = true"),
    ({"velocity_histograms": True, "velocity_bins": 1}, "output.velocity_bins",
     "output.velocity_bins = 1: must be an integer in [2, 100000]"),
    ({"velocity_histograms": True, "velocity_bands": 0}, "output.velocity_bands",
     "output.velocity_bands = 0: must be an integer in [1, 1000]"),
])
def test_bad_observer_keys_are_refused_by_name(output: dict, key: str, words: str) -> None:
    with pytest.raises(vb.ConfigError) as info:
        config(**output)
    assert key in info.value.keys
    assert words in str(info.value)


def test_the_keys_reach_the_engine_only_when_in_use() -> None:
    plain = config()
    engine = plain.engine_config()
    assert not {"velocity_histograms", "velocity_bands", "velocity_bins", "fields"} & set(engine)
    assert not {"velocity_histograms", "velocity_bands", "velocity_bins",
                "fields"} & set(plain.to_dict()["output"])
    observed = vb.Config.from_dict(OBSERVED)
    engine = observed.engine_config()
    assert (engine["velocity_histograms"], engine["velocity_bands"], engine["velocity_bins"],
            engine["fields"]) == (True, 3, 40, [5, 4])
    assert observed.to_dict()["output"]["fields"] == [5, 4]
    assert vb.Config.from_dict(observed.to_dict()).to_dict() == observed.to_dict()
    assert vb.Config.from_toml_str(observed.to_toml()).to_dict() == observed.to_dict()


# ----- what a run records -------------------------------------------------------------------


def test_histograms_integrate_to_one_less_what_fell_outside(
        written: tuple[vb.Result, Path]) -> None:
    result, _ = written
    table = result.velocities
    assert table is not None
    assert len(table) == 4 * 3 * 40  # (box + 3 bands) x (vx, vz, speed) x 40 bins
    for (band, component), group in table.groupby(["band", "component"]):
        samples, outside = int(group["samples"].iloc[0]), int(group["outside"].iloc[0])
        if samples == 0:
            continue
        integral = float((group["density"] * (group["v_hi"] - group["v_lo"])).sum())
        assert abs(integral + outside / samples - 1.0) < 1e-12, (band, component)
    box = table[table["band"] == -1]
    assert int(box["samples"].iloc[0]) == 40 * 4 * 8  # N disks in each measured sample
    s = result.summary
    for key in ("kurtosis_vx", "kurtosis_vz", "sonine_a2"):
        assert np.isfinite(s[key]) and np.isfinite(s[f"{key}_err"]), key
    assert "kurtosis_vy" not in s


def test_the_fields_hold_every_disk(written: tuple[vb.Result, Path]) -> None:
    result, _ = written
    cfg = result.config
    r = cfg.resolved
    area = cfg.system.width / 5 * (r.height + r.amplitude) / 4
    assert result.fields is not None and result.fields_phase is not None
    assert len(result.fields) == 20
    assert abs(float(result.fields["density"].sum()) * area - 40) < 1e-12 * 40
    assert len(result.fields_phase) == 8 * 20
    for _, group in result.fields_phase.groupby("phase"):
        assert abs(float(group["density"].sum()) * area - 40) < 1e-12 * 40


# ----- files --------------------------------------------------------------------------------


def _broken(out: Path, tmp_path: Path) -> Path:
    broken = tmp_path / "broken"
    shutil.copytree(out, broken)
    return broken


@pytest.mark.parametrize(("name", "edit", "words"), [
    ("velocities.parquet", None, "velocities.parquet is missing"),
    ("fields_phase.parquet", None, "fields_phase.parquet is missing"),
    ("velocities.parquet", lambda t: t.iloc[1:], "rows, expected 12 groups of 40 bins"),
    ("velocities.parquet", lambda t: t.assign(density=t["density"] * 1.01),
     "the density is not count / (samples x width)"),
    ("velocities.parquet", lambda t: t.assign(count=t["count"] + 1),
     "do not add up to the samples"),
    ("velocities.parquet", lambda t: t.drop(columns="kurtosis"), "columns"),
    ("velocities.parquet", lambda t: t.assign(band=t["band"][::-1].to_numpy()),
     "are not band -1 vx"),
    ("fields.parquet", lambda t: t.assign(x=t["x"] + 1e-3), "its cells are not the 5 x 4 grid"),
    ("fields.parquet", lambda t: t.iloc[:10], "10 rows, expected 1 x 5 x 4"),
    ("fields.parquet", lambda t: t.drop(columns="vx_err"), "columns"),
])
def test_load_run_refuses_tables_that_are_not_the_configs(
        written: tuple[vb.Result, Path], tmp_path: Path, name: str, edit, words: str) -> None:
    _, out = written
    broken = _broken(out, tmp_path)
    if edit is None:
        (broken / name).unlink()
    else:
        edit(pd.read_parquet(broken / name)).to_parquet(broken / name, index=False)
    with pytest.raises(RunDirectoryError) as info:
        vb.load_run(broken, snapshots=False)
    assert words in str(info.value)
    assert name in str(info.value)


def test_a_sweep_point_needs_the_tables_its_config_asks_for(
        written: tuple[vb.Result, Path], tmp_path: Path) -> None:
    from vibrobox.sweep.identity import point_id, statepoint
    from vibrobox.sweep.spec import SweepPoint
    from vibrobox.sweep.store import verify_point, write_manifest, write_point

    result, _ = written
    sp = statepoint(result.config)
    point = SweepPoint(index=0, overrides={}, config=result.config, statepoint=sp,
                       id=point_id(sp))
    points = tmp_path / "points"
    points.mkdir()
    assert write_point(points, point, {"result": result}) == "done"
    d = points / point.id
    assert verify_point(d).status == "done"
    (d / "velocities.parquet").unlink()
    write_manifest(d)  # a manifest that agrees with the files left: still not a whole point
    state = verify_point(d)
    assert state.status == "damaged"
    assert state.reason == "velocities.parquet is missing from the manifest"
    assert json.loads((d / "signac_statepoint.json").read_text())["output"][
        "velocity_histograms"] is True
