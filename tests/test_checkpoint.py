"""Checkpoints: a run saved mid-way and continued is bit-identical to one that never stopped.

Reference: exact event-driven dynamics is deterministic, so the continued run must reproduce
every summary value and every stored disk state to the last bit (no tolerance).
"""

from __future__ import annotations

import pytest

import vibrobox as vb

_CLOCK_KEYS = {"wall_seconds", "collisions_per_second", "events_per_second", "partial"}


def _config() -> vb.Config:
    return vb.Config.default().with_overrides(
        {"system.layers": 1.5, "run.warmup_periods": 5, "run.measure_periods": 20})


def _physics(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in _CLOCK_KEYS}


def test_continued_run_is_bit_identical(tmp_path):
    whole = vb.Simulation(_config())
    reference = whole.run()

    first = vb.Simulation(_config())
    first.advance(0.4 * first.end_time, 10**9)
    path = first.save_checkpoint(tmp_path / "state.ckpt")
    resumed = vb.Simulation.from_checkpoint(path)
    resumed.check()
    result = resumed.run()

    assert _physics(result.summary) == _physics(reference.summary)
    final, expected = resumed.snapshot(), whole.snapshot()
    for key in ("x", "z", "vx", "vz", "omega"):
        assert (final[key] == expected[key]).all(), key
    assert result.timeseries.equals(reference.timeseries)


def test_foreign_file_is_refused(tmp_path):
    bad = tmp_path / "not.ckpt"
    bad.write_bytes(b"hello")
    with pytest.raises(vb.EngineError, match="not a vibrobox checkpoint"):
        vb.Simulation.from_checkpoint(bad)


def test_other_version_is_refused(tmp_path):
    sim = vb.Simulation(_config())
    path = sim.save_checkpoint(tmp_path / "state.ckpt")
    blob = path.read_bytes().replace(vb.__version__.encode(), b"9.9.9", 1)
    path.write_bytes(blob)
    with pytest.raises(vb.EngineError, match="written by vibrobox 9.9.9"):
        vb.Simulation.from_checkpoint(path)
