"""Interrupting a real `vibrobox run` process with SIGTERM and resuming it loses nothing.

Reference: the engine is exact and deterministic, so a run stopped by SIGTERM (a cluster's
walltime kill), checkpointed and continued with `vibrobox run --resume` must give the same
summary and the same time series, to the last bit, as the same run left alone. No tolerance.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

_CLOCK = {"wall_seconds", "collisions_per_second", "events_per_second", "partial"}
_ARGS = ["--set", "system.layers=1.5", "--set", "run.warmup_periods=20",
         "--set", "run.measure_periods=6000", "--set", "run.samples_per_period=8", "-q"]


def _vibrobox(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "vibrobox", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def _physics(run_dir: Path) -> dict:
    summary = json.loads((run_dir / "summary.json").read_text())
    return {k: v for k, v in summary.items() if k not in _CLOCK}


def test_sigterm_then_resume_is_bit_identical(tmp_path: Path) -> None:
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    reference = _vibrobox("run", "--out", str(whole), *_ARGS)
    interrupted = _vibrobox("run", "--out", str(cut), "--checkpoint-every", "0.2", *_ARGS)
    # Let it get going (its first checkpoint appears), then kill it as a cluster would.
    deadline = time.monotonic() + 60
    while not (cut / "checkpoint.vbx").exists() and interrupted.poll() is None:
        assert time.monotonic() < deadline, "no checkpoint within 60 s"
        time.sleep(0.05)
    interrupted.send_signal(signal.SIGTERM)
    out, err = interrupted.communicate(timeout=120)
    assert interrupted.returncode == 130, \
        f"the run was not interrupted (rc {interrupted.returncode}): {err}"
    assert "--resume" in err
    partial = json.loads((cut / "summary.json").read_text())
    assert partial["partial"] is True
    assert partial["simulated_seconds"] < 300.0

    resumed_at = time.monotonic()
    resumed = _vibrobox("run", "--resume", str(cut), "-q")
    _, err = resumed.communicate(timeout=300)
    resumed_wall = time.monotonic() - resumed_at
    assert resumed.returncode == 0, err
    _, err = reference.communicate(timeout=300)
    assert reference.returncode == 0, err

    assert _physics(cut) == _physics(whole)
    assert json.loads((cut / "summary.json").read_text())["partial"] is False
    a = pd.read_parquet(cut / "timeseries.parquet")
    b = pd.read_parquet(whole / "timeseries.parquet")
    assert a.equals(b)
    assert not (cut / "checkpoint.vbx").exists(), "a finished run keeps no checkpoint"

    # wall_seconds is the total over both sessions: the first session's time, which the
    # checkpoint carries, plus the second's (no more than the resumed process lived).
    total = json.loads((cut / "summary.json").read_text())["wall_seconds"]
    assert partial["wall_seconds"] > 0
    assert partial["wall_seconds"] < total <= partial["wall_seconds"] + resumed_wall


def test_resume_refuses_a_checkpoint_of_another_version(tmp_path: Path) -> None:
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "checkpoint.vbx").write_bytes(b"vibrobox checkpoint\n" + (2).to_bytes(8, "little")
                                         + b"{}" + b"state")
    proc = _vibrobox("run", "--resume", str(cut))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert "checkpoint format" in err and "Traceback" not in err


def test_resume_of_an_empty_directory_says_so(tmp_path: Path) -> None:
    proc = _vibrobox("run", "--resume", str(tmp_path))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert "nothing to resume" in err


def _checkpoint_dir(tmp_path: Path) -> Path:
    import vibrobox as vb

    cut = tmp_path / "cut"
    sim = vb.Simulation({"system": {"layers": 1.0},
                         "run": {"warmup_periods": 1, "measure_periods": 2}})
    sim.advance(0.02)
    sim.save_checkpoint(cut / "checkpoint.vbx")
    return cut


def test_resume_refuses_a_corrupted_checkpoint_naming_the_file(tmp_path: Path) -> None:
    """A flipped bit and a truncation: exit 2, one line naming the file and what is wrong."""
    cut = _checkpoint_dir(tmp_path)
    path = cut / "checkpoint.vbx"
    good = path.read_bytes()
    for damaged in (good[:-200] + bytes([good[-200] ^ 0x04]) + good[-199:],
                    good[: len(good) // 2]):
        path.write_bytes(damaged)
        proc = _vibrobox("run", "--resume", str(cut))
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 2, err
        assert str(path) in err and "checksum mismatch" in err, err
        assert "Traceback" not in err and err.count(str(path)) == 1
        assert not (cut / "summary.json").exists()
