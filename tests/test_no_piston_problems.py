"""A box without a piston (boundary.z = "walls" or "periodic", or a piston-lid box with
amplitude 0) has no period: run lengths and sampling must be given in seconds. Every such
problem is reported at once, in one ConfigError and one exit-2 message, not one per attempt."""

from __future__ import annotations

import pytest
from support import run_cli

import vibrobox as vb


@pytest.mark.parametrize("z", ["walls", "periodic"])
def test_all_problems_of_a_box_without_piston_come_together(z: str) -> None:
    with pytest.raises(vb.ConfigError) as info:
        vb.Config.from_dict({
            "boundary": {"z": z, "height": 0.05},
            "piston": {"amplitude": 0.001},
            "run": {"measure_periods": 10, "samples_per_period": 4},
        })
    assert info.value.keys == ["piston.amplitude", "run.warmup_seconds", "run.measure_periods",
                               "run.samples_per_period"]
    lines = str(info.value).splitlines()
    assert len(lines) == 4
    assert lines[0].startswith("piston.amplitude = 0.001: must be 0")
    assert lines[1].startswith("run.warmup_seconds is required")
    assert "give the length in seconds: run.measure_seconds" in lines[2]
    assert "give the sampling in seconds: run.sample_interval" in lines[3]


def test_every_missing_seconds_key_is_named() -> None:
    with pytest.raises(vb.ConfigError) as info:
        vb.Config.from_dict({"boundary": {"z": "periodic", "height": 0.05}})
    assert info.value.keys == ["run.warmup_seconds", "run.measure_seconds",
                               "run.sample_interval"]


def test_the_cli_reports_them_all_with_exit_2(tmp_path) -> None:
    proc = run_cli("run", "--out", str(tmp_path / "o"), "--set", "boundary.z=walls",
                   "--set", "run.warmup_periods=3", "--set", "boundary.height=0.05")
    assert proc.returncode == 2
    for key in ("run.warmup_periods", "run.measure_seconds", "run.sample_interval"):
        assert key in proc.stderr, key
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "o").exists()


def test_a_complete_config_without_piston_is_accepted() -> None:
    cfg = vb.Config.from_dict({"boundary": {"z": "walls", "height": 0.05},
                               "run": {"warmup_seconds": 0.1, "measure_seconds": 1.0,
                                       "sample_interval": 0.01}})
    assert not cfg.resolved.has_piston and cfg.resolved.end_time == 1.1
