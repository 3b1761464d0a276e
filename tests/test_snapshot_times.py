"""Snapshots at any time: ``output.snapshot_interval``, ``output.frames_per_period`` and
``output.snapshot_warmup`` give exactly the frames docs/config.md documents, in the files a run
writes (``snapshots.pvd``) and read back; their limits are ConfigErrors naming the key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from support import requires_core

import vibrobox as vb
from vibrobox.analysis import read_snapshot
from vibrobox.config.resolve import MAX_FRAME_DISKS, MAX_FRAMES
from vibrobox.io.vtk import read_pvd

# A small bed: 20 disks, f = 20 Hz (T = 0.05 s), 1 period of warm-up, 2 of measurement.
BED = {
    "system": {"particles": 20, "width": 0.04},
    "run": {"warmup_periods": 1, "measure_periods": 2, "samples_per_period": 8, "blocks": 2},
}


def _cfg(**output: object) -> vb.Config:
    return vb.Config.from_dict({**BED, "output": output})


def test_frames_per_period_are_on_the_grid_of_the_period() -> None:
    cfg = _cfg(frames_per_period=4)
    dt = 0.05 / 4
    # The measurement [0.05, 0.15] holds k = 4 ... 12.
    assert cfg.resolved.snapshot_times == tuple(k * dt for k in range(4, 13))
    warm = _cfg(frames_per_period=4, snapshot_warmup=True)
    assert warm.resolved.snapshot_times == tuple(k * dt for k in range(0, 13))


def test_snapshot_interval_is_a_grid_from_t0() -> None:
    # 0.03 s: the measurement [0.05, 0.15] holds k = 2 ... 5 (0.06 ... 0.15).
    cfg = _cfg(snapshot_interval=0.03)
    assert cfg.resolved.snapshot_times == tuple(k * 0.03 for k in range(2, 6))
    warm = _cfg(snapshot_interval=0.03, snapshot_warmup=True)
    assert warm.resolved.snapshot_times == tuple(k * 0.03 for k in range(0, 6))


def test_lowest_points_with_the_warmup() -> None:
    assert _cfg(snapshots=3).resolved.snapshot_times == (0.05, 0.1, 0.15)
    assert _cfg(snapshots=4, snapshot_warmup=True).resolved.snapshot_times == (
        0.0, 0.05, 0.1, 0.15)


def test_the_resolved_config_writes_the_keys_in_use_and_reads_back() -> None:
    cfg = _cfg(frames_per_period=4, snapshot_warmup=True)
    text = cfg.to_toml()
    assert "frames_per_period = 4" in text and "snapshot_warmup = true" in text
    assert "snapshot_interval" not in text and "movie" not in text
    assert "# derived: 13 snapshots from t = 0 s to 0.15 s, every 0.0125 s" in text
    again = vb.Config.from_toml_str(text)
    assert again.resolved.snapshot_times == cfg.resolved.snapshot_times
    # A config using none of the new keys writes none of them.
    plain = _cfg(snapshots=2).to_dict()["output"]
    assert set(plain) == {"snapshots", "snapshot_format", "profile_bins"}


@pytest.mark.parametrize(("output", "key", "words"), [
    ({"snapshots": 2, "frames_per_period": 4}, "output.frames_per_period",
     "give at most one of output.snapshots, output.snapshot_interval and "
     "output.frames_per_period"),
    ({"snapshot_interval": 0.01, "frames_per_period": 4}, "output.frames_per_period",
     "give at most one of"),
    ({"snapshot_interval": 1e-7}, "output.snapshot_interval",
     f"snapshots over the measurement; at most {MAX_FRAMES} are allowed"),
    ({"frames_per_period": 10**6}, "output.frames_per_period",
     f"at most {MAX_FRAMES} are allowed"),
    ({"snapshot_interval": 0.0}, "output.snapshot_interval", "must be > 0"),
    ({"frames_per_period": 0}, "output.frames_per_period", "must be an integer >= 1"),
    ({"snapshot_warmup": 1}, "output.snapshot_warmup", "true or false"),
])
def test_limits_name_the_key_the_value_and_what_is_allowed(output: dict, key: str,
                                                           words: str) -> None:
    with pytest.raises(vb.ConfigError) as info:
        _cfg(**output)
    message = str(info.value)
    assert message.startswith(f"{key} = "), message
    assert words in message, message


def test_frames_times_disks_are_bounded() -> None:
    frames = 2000
    particles = MAX_FRAME_DISKS // frames + 1
    with pytest.raises(vb.ConfigError) as info:
        vb.Config.from_dict({"system": {"particles": particles, "width": 200.0},
                             "run": {"warmup_periods": 0, "measure_periods": 1,
                                     "samples_per_period": 32, "blocks": 2},
                             "output": {"frames_per_period": frames - 1}})
    assert str(info.value).startswith(f"output.frames_per_period = {frames - 1}: gives "
                                      f"{frames} snapshots of {particles} disks")
    assert f"at most {MAX_FRAME_DISKS:.0e}" in str(info.value)


def test_frames_per_period_needs_a_piston() -> None:
    with pytest.raises(vb.ConfigError, match=r"^output.frames_per_period = 4: there is no "
                                             r"piston \(boundary.z = \"walls\"\)"):
        vb.Config.from_dict({"system": {"particles": 20, "width": 0.04},
                             "boundary": {"z": "walls"},
                             "run": {"warmup_seconds": 0.01, "measure_seconds": 0.02,
                                     "sample_interval": 0.001, "blocks": 2},
                             "output": {"frames_per_period": 4}})


@requires_core
def test_a_run_writes_and_reads_back_exactly_those_frames(tmp_path: Path) -> None:
    cfg = _cfg(frames_per_period=4, snapshot_warmup=True)
    expected = [k * (0.05 / 4) for k in range(13)]
    result = vb.Simulation(cfg).run(handle_signals=False)
    assert [s["time"] for s in result.snapshots] == expected
    out = result.write(tmp_path / "run")
    entries = read_pvd(out / "snapshots.pvd")
    assert [e.time for e in entries] == expected
    assert len(list((out / "snapshots").glob("frame_*.vtp"))) == 13
    assert [e.time for e in read_pvd(out / "walls.pvd")] == expected
    for k in (0, 5, 12):
        frame = read_snapshot(out, k)
        assert frame["time"] == expected[k]
        assert frame["x"].tolist() == result.snapshots[k]["x"].tolist()
        assert frame["piston_z"] == result.snapshots[k]["piston_z"]
    # The piston is at its lowest point (-A) at the frames k = 0, 4, 8, 12.
    for k in (0, 4, 8, 12):
        assert math.isclose(result.snapshots[k]["piston_z"], -0.025, abs_tol=1e-12)


@requires_core
def test_a_box_without_piston_takes_snapshots_by_interval(tmp_path: Path) -> None:
    cfg = vb.Config.from_dict({
        "system": {"particles": 20, "width": 0.04}, "boundary": {"z": "walls"},
        "run": {"warmup_seconds": 0.01, "measure_seconds": 0.02, "sample_interval": 0.001,
                "blocks": 2},
        "output": {"snapshot_interval": 0.005}})
    expected = [k * 0.005 for k in range(2, 7)]
    assert list(cfg.resolved.snapshot_times) == expected
    out = vb.Simulation(cfg).run(handle_signals=False).write(tmp_path / "walls")
    assert [e.time for e in read_pvd(out / "snapshots.pvd")] == expected
