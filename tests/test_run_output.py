"""`vibrobox run` never loses results: a bad --out is refused before running, results that
cannot be written at the end go to a fallback directory, --force keeps the old results until
the new ones are complete (also through Ctrl-C and --resume), --dry-run writes nothing, and
progress without a terminal is a plain line every few seconds. Real processes, real signals."""

from __future__ import annotations

import glob
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support import cli_env, requires_core, run_cli

from vibrobox.io.writers import OUTPUT_FILES

pytestmark = requires_core

# About six minutes of computing: a test that sees it end quickly knows it never ran.
_LONG = ["--set", "run.measure_periods=100000"]
# Some seconds (about 10 at 5 M events/s): long enough to be stopped half-way.
_SHORT = ["--set", "system.layers=1.5", "--set", "run.measure_periods=10000",
          "--set", "run.samples_per_period=8"]


def _start(*args: str, cwd: Path | None = None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "vibrobox", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=cli_env(), cwd=cwd,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _wait_for(path_glob: Path, proc: subprocess.Popen, timeout: float = 60) -> Path:
    deadline = time.monotonic() + timeout
    while True:
        found = sorted(glob.glob(str(path_glob)))
        if found:
            return Path(found[0])
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, f"{path_glob} did not appear"
        time.sleep(0.05)


# ----- item 1: a bad --out is found before running -----------------------------------------


def test_out_under_a_file_exits_2_before_running(tmp_path: Path) -> None:
    (tmp_path / "F").write_text("not a directory")
    started = time.monotonic()
    proc = run_cli("run", "--out", str(tmp_path / "F" / "x"), "-q", *_LONG, timeout=120)
    assert time.monotonic() - started < 60, "the run went ahead"
    assert proc.returncode == 2, proc.stderr
    assert str(tmp_path / "F") in proc.stderr and "is a file" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert (tmp_path / "F").read_text() == "not a directory"


@pytest.mark.skipif(not Path("/sys").is_dir(), reason="no /sys")
def test_out_where_nothing_can_be_created_exits_2(tmp_path: Path) -> None:
    # /sys refuses new directories even to root: a stand-in for a read-only file system.
    target = Path("/sys/vibrobox-test-output/run")
    proc = run_cli("run", "--out", str(target), "-q", *_LONG, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert str(target) in proc.stderr and "cannot create" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a 0o500 directory anyway; the "
                                              "/sys and file cases cover the refusal")
def test_out_in_a_read_only_directory_exits_2(tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        proc = run_cli("run", "--out", str(locked / "x"), "-q", *_LONG, timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert str(locked) in proc.stderr and "not writable" in proc.stderr
        assert list(locked.iterdir()) == []
    finally:
        locked.chmod(0o700)


def test_missing_parents_are_created(tmp_path: Path) -> None:
    out = tmp_path / "a" / "b" / "run"
    proc = run_cli("run", "--out", str(out), "-q", "--set", "run.measure_periods=20")
    assert proc.returncode == 0, proc.stderr
    assert (out / "summary.json").is_file()


def test_results_go_to_a_fallback_when_out_breaks_during_the_run(tmp_path: Path) -> None:
    parent, work = tmp_path / "parent", tmp_path / "work"
    work.mkdir()
    out = parent / "run"
    proc = _start("run", "--out", str(out), "-q", "--checkpoint-every", "0.2", *_SHORT,
                  cwd=work)
    _wait_for(out / "checkpoint.vbx", proc)
    # The output location breaks under the running job: its parent becomes a file.
    shutil.rmtree(parent)
    parent.write_text("in the way")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 1, err
    assert "Traceback" not in err
    fallbacks = list(work.glob("run.fallback-*"))
    assert len(fallbacks) == 1, (err, list(work.iterdir()))
    assert str(fallbacks[0]) in err and "written to" in err
    summary = json.loads((fallbacks[0] / "summary.json").read_text())
    assert summary["partial"] is False
    for name in OUTPUT_FILES:
        assert (fallbacks[0] / name).is_file(), name


def test_interrupted_run_whose_out_broke_can_be_resumed_from_the_fallback(
        tmp_path: Path) -> None:
    parent, work = tmp_path / "parent", tmp_path / "work"
    work.mkdir()
    parent.mkdir()
    proc = _start("run", "--out", str(parent / "run"), "-q", "--checkpoint-every", "0.5",
                  *_SHORT, cwd=work)
    _wait_for(parent / "run" / "checkpoint.vbx", proc)
    shutil.rmtree(parent)
    parent.write_text("in the way")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    (fallback,) = work.glob("run.fallback-*")
    assert f"vibrobox run --resume {fallback}" in err
    assert (fallback / "checkpoint.vbx").is_file()
    assert json.loads((fallback / "summary.json").read_text())["partial"] is True
    proc = _start("run", "--resume", str(fallback), "-q")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert json.loads((fallback / "summary.json").read_text())["partial"] is False
    assert not (fallback / "checkpoint.vbx").exists()


# ----- item 2: --force keeps the old results until the new ones are complete ----------------


def test_force_then_ctrl_c_keeps_the_old_results_and_resume_replaces_them(
        tmp_path: Path) -> None:
    old = tmp_path / "old"
    proc = run_cli("run", "--out", str(old), "-q", "--set", "run.measure_periods=20")
    assert proc.returncode == 0, proc.stderr
    (old / "notes.txt").write_text("a week of computing")
    before = {p.name: p.read_bytes() for p in old.iterdir()}

    proc = _start("run", "--out", str(old), "--force", "-q", "--checkpoint-every", "0.5",
                  *_SHORT)
    _wait_for(tmp_path / "old.partial-*" / "checkpoint.vbx", proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert {p.name: p.read_bytes() for p in old.iterdir()} == before, "old results touched"
    partials = list(tmp_path.glob("old.partial-*"))
    assert len(partials) == 1, list(tmp_path.iterdir())
    work = partials[0]
    assert f"vibrobox run --resume {work}" in err and "untouched" in err
    assert json.loads((work / "summary.json").read_text())["partial"] is True
    assert (work / "checkpoint.vbx").is_file() and (work / "resume.json").is_file()

    proc = _start("run", "--resume", str(work), "-q")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert not work.exists(), "the work directory stays after the results replaced OUT"
    assert not (old / "notes.txt").exists()
    summary = json.loads((old / "summary.json").read_text())
    assert summary["partial"] is False and summary["simulated_seconds"] == 502.5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old"]


def test_force_without_interruption_replaces_and_leaves_nothing_beside(tmp_path: Path) -> None:
    old = tmp_path / "old"
    old.mkdir()
    (old / "notes.txt").write_text("old")
    proc = run_cli("run", "--out", str(old), "--force", "-q", "--checkpoint-every", "0.1",
                   "--set", "run.measure_periods=200")
    assert proc.returncode == 0, proc.stderr
    assert (old / "summary.json").is_file() and not (old / "notes.txt").exists()
    assert not (old / "checkpoint.vbx").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old"]


# ----- item 19: --dry-run -------------------------------------------------------------------


def test_dry_run_prints_the_numbers_and_the_cost_and_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "a" / "b" / "run"
    started = time.monotonic()
    proc = run_cli("run", "--dry-run", "--out", str(out), *_LONG, timeout=120)
    assert time.monotonic() - started < 60
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    for needle in ("particles N", "200", "end time [s]", "5002.5", "estimated cost", "events",
                   "collisions", "wall time", "calibration", "can be written"):
        assert needle in text, needle
    events = float(re.search(r"│ events\s*│\s*([0-9.e+]+)", text).group(1))
    assert 1e7 < events < 1e10
    assert list(tmp_path.iterdir()) == [], "a dry run wrote something"


def test_dry_run_checks_the_output_location_and_the_config(tmp_path: Path) -> None:
    (tmp_path / "F").write_text("")
    proc = run_cli("run", "--dry-run", "--out", str(tmp_path / "F" / "x"))
    assert proc.returncode == 2 and "is a file" in proc.stderr
    full = tmp_path / "full"
    full.mkdir()
    (full / "x").write_text("")
    proc = run_cli("run", "--dry-run", "--out", str(full))
    assert proc.returncode == 2 and "--force" in proc.stderr
    proc = run_cli("run", "--dry-run", "--set", "system.diameter=-1")
    assert proc.returncode == 2 and "system.diameter" in proc.stderr
    proc = run_cli("run", "--dry-run", "--set", "run.measure_periods=5")
    assert proc.returncode == 0 and "no --out given" in proc.stdout
    assert "measured" in proc.stdout  # the calibration covered the whole short run


# ----- item 19: progress without a terminal --------------------------------------------------

_LINE = re.compile(r"^progress: (warm-up|measuring) t = (\S+) / (\S+) s \(([\d.]+) %\), "
                   r"([\d.]+) M events/s, (\d+:\d\d:\d\d) elapsed, "
                   r"(time left: estimating|(\d+:\d\d:\d\d) left)$")


def _seconds(hms: str) -> int:
    h, m, s = (int(x) for x in hms.split(":"))
    return 3600 * h + 60 * m + s


def test_progress_without_a_terminal_is_a_line_every_few_seconds(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "vibrobox", "run", "--out", str(tmp_path / "o"), "--log-every",
         "1", "--set", "system.layers=1.5", "--set", "run.measure_periods=12000",
         "--set", "run.samples_per_period=2"],
        capture_output=True, text=True, env=cli_env(), timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("progress:")]
    assert len(lines) >= 4, proc.stderr
    assert "\x1b" not in proc.stderr and "━" not in proc.stderr, "a bar drawn into a pipe"
    parsed = [_LINE.match(line) for line in lines]
    assert all(parsed), lines
    fractions = [float(m.group(4)) for m in parsed]
    assert fractions == sorted(fractions) and fractions[-1] == 100.0
    total = _seconds(parsed[-1].group(6))
    for m in parsed:
        elapsed = _seconds(m.group(6))
        if m.group(8) is None:
            continue
        # An estimate appears only after 5 s of measured progress, and it is sane.
        assert elapsed >= 5, lines
        assert _seconds(m.group(8)) <= 3 * max(total - elapsed, 1) + 5, lines
    assert any(m.group(8) is None for m in parsed[:3]), "an estimate from the first seconds"


def test_progress_bar_on_a_terminal_shows_no_early_estimate(tmp_path: Path) -> None:
    import pty

    master, slave = pty.openpty()
    env = cli_env()
    env["COLUMNS"] = "160"
    proc = subprocess.Popen(
        [sys.executable, "-m", "vibrobox", "run", "--out", str(tmp_path / "o"),
         "--set", "system.layers=1.5", "--set", "run.measure_periods=12000",
         "--set", "run.samples_per_period=2"],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=slave, env=env)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:  # the terminal closed: the process is done
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    assert proc.wait(timeout=300) == 0
    screen = b"".join(chunks).decode("utf-8", "replace")
    screen = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", screen)
    assert "━" in screen, "no live bar on a terminal"
    assert "-:--:-- left" in screen, "no 'estimating' state before the first estimate"
    estimates = [_seconds(h) for h in re.findall(r"(\d+:\d\d:\d\d) left", screen)]
    assert estimates and max(estimates) < 600, estimates
