"""Regression (issue 7, item 7): every file vibrobox writes follows the user's umask.

The bug: ``results.parquet``, ``results.csv`` and ``checkpoint.vbx`` were created with mode
0600 (``tempfile.mkstemp``) while every other output was 0644, so colleagues in a shared group
directory could not read the results. Expected: files ``0o666 & ~umask``, directories
``0o777 & ~umask``, whatever wrote them. Checked on the real command line, under the two usual
umasks, for a run with a checkpoint (interrupted, then resumed) and a small sweep.
"""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support import cli_env, requires_core

pytestmark = requires_core

_RUN = ["--set", "system.layers=1", "--set", "run.warmup_periods=10",
        "--set", "run.measure_periods=4000", "--set", "run.samples_per_period=8",
        "--set", "output.snapshots=2", "-q"]

_SWEEP = """
name = "modes"
[base.system]
layers = 0.5
[base.run]
warmup_periods = 2.0
measure_periods = 10.0
blocks = 5
[grid]
"piston.frequency" = [20.0, 25.0]
"""


def _vibrobox(mask: int, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "vibrobox", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=cli_env(), umask=mask)


def _wrong_modes(root: Path, mask: int) -> list[str]:
    """Every file and directory under ``root`` (itself included) whose mode is not the one
    the umask gives."""
    wrong = []
    for path in [root, *sorted(root.rglob("*"))]:
        mode = stat.S_IMODE(path.lstat().st_mode)
        want = (0o777 if path.is_dir() else 0o666) & ~mask
        if mode != want:
            wrong.append(f"{path.relative_to(root.parent)}: {mode:04o}, expected {want:04o}")
    return wrong


@pytest.mark.parametrize("mask", [0o002, 0o022], ids=["umask002", "umask022"])
def test_every_output_follows_the_umask(tmp_path: Path, mask: int) -> None:
    run_dir = tmp_path / "runs" / "cut"
    proc = _vibrobox(mask, "run", "--out", str(run_dir), "--checkpoint-every", "0.1", *_RUN)
    deadline = time.monotonic() + 60
    while not (run_dir / "checkpoint.vbx").exists() and proc.poll() is None:
        assert time.monotonic() < deadline, "no checkpoint within 60 s"
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    names = {p.name for p in run_dir.iterdir()}
    assert "checkpoint.vbx" in names and "summary.json" in names
    assert _wrong_modes(tmp_path / "runs", mask) == []

    resumed = _vibrobox(mask, "run", "--resume", str(run_dir), "-q")
    _, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, err
    assert (run_dir / "snapshots.pvd").is_file()
    assert _wrong_modes(tmp_path / "runs", mask) == []

    spec = tmp_path / "modes.toml"
    spec.write_text(_SWEEP, encoding="utf-8")
    os.chmod(spec, 0o666 & ~mask)
    sweep_dir = tmp_path / "sweeps" / "modes"
    sweep = _vibrobox(mask, "sweep", str(spec), "--out", str(sweep_dir), "--workers", "1", "-q")
    _, err = sweep.communicate(timeout=600)
    assert sweep.returncode == 0, err
    for name in ("results.parquet", "results.csv", "sweep.toml", "points"):
        assert (sweep_dir / name).exists(), name
    assert _wrong_modes(tmp_path / "sweeps", mask) == []
