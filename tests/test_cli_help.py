"""The command line's help and the `vibrobox config` command (item 19): plain flags, whole
sentences, proper argument names, required options marked, the bench cases listed."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import vibrobox as vb
from vibrobox._compat import tomllib
from vibrobox.bench import CASES
from vibrobox.cli import app

runner = CliRunner()
COMMANDS = ["", "run", "config", "bench", "sweep", "reproduce"]


def _help(command: str, columns: int = 100) -> str:
    args = [command, "--help"] if command else ["--help"]
    res = runner.invoke(app, args, env={"COLUMNS": str(columns), "NO_COLOR": "1"})
    assert res.exit_code == 0, res.output
    return res.output


@pytest.mark.parametrize("command", COMMANDS)
def test_help_shows_plain_flags_and_named_arguments(command: str) -> None:
    text = _help(command)
    assert "<bool>" not in text
    assert "{" not in text and "}" not in text
    usage = next(line for line in text.splitlines() if "Usage:" in line)
    assert re.search(r"Usage: vibrobox( \w+)? \[OPTIONS\]", usage), usage


@pytest.mark.parametrize("command", COMMANDS)
def test_help_paragraphs_are_wrapped_whole(command: str) -> None:
    """No line of the help ends mid-sentence with room to spare: each docstring paragraph is
    one paragraph on screen (typer kept the source's line breaks)."""
    text = _help(command, columns=200)
    for line in text.splitlines():
        prose = line.strip(" │╭╮╰╯─")
        # At 200 columns a line that wraps is nearly full; one that stops after a word or a
        # comma with room to spare was broken where the source broke it.
        if re.search(r"[a-z,]$", prose) and "Usage" not in prose:
            assert len(line.rstrip(" │")) > 150, line
    for a, b in [("chunks of", "events"), ("point under DIR/points,", "then")]:
        assert not re.search(re.escape(a) + r"\s*\n\s*" + re.escape(b), text)


def test_usage_lines_name_the_arguments() -> None:
    assert "Usage: vibrobox sweep [OPTIONS] SWEEP_FILE" in _help("sweep")
    assert "Usage: vibrobox reproduce [OPTIONS] TARGETS..." in _help("reproduce")
    assert "Usage: vibrobox run [OPTIONS] [CONFIG]" in _help("run")
    assert "Usage: vibrobox config [OPTIONS] [CONFIG]" in _help("config")


@pytest.mark.parametrize("command", ["sweep", "reproduce"])
def test_a_required_out_is_marked_required(command: str) -> None:
    text = _help(command)
    block = text[text.index("--out"):text.index("--", text.index("--out") + 5)]
    assert "[required]" in block


def test_run_says_when_out_is_required() -> None:
    assert "Required, except with --resume or --dry-run." in " ".join(
        _help("run").replace("│", " ").split())


def test_bench_lists_its_cases_and_refuses_others() -> None:
    text = " ".join(_help("bench").replace("│", " ").split())
    for name in CASES:
        assert name in text
    res = runner.invoke(app, ["bench", "--case", "nope"])
    assert res.exit_code == 2
    assert "--case nope: no such bench case" in res.output
    assert all(name in res.output for name in CASES)


def test_config_prints_the_resolved_config_with_the_override(tmp_path: Path) -> None:
    res = runner.invoke(app, ["config", "--set", "system.layers=3"])
    assert res.exit_code == 0, res.output
    assert "# derived: N = 300 disks, n = 3 layers" in res.stdout
    parsed = tomllib.loads(res.stdout)
    assert parsed["system"]["layers"] == 3
    expected = vb.Config.default().with_overrides({"system.layers": 3}).to_toml()
    assert res.stdout.rstrip("\n") == expected.rstrip("\n")
    path = tmp_path / "c.toml"
    path.write_text("[system]\nlayers = 1.5\n")
    res = runner.invoke(app, ["config", str(path), "--set", "run.measure_periods=10"])
    assert res.exit_code == 0, res.output
    assert "N = 150 disks" in res.stdout and "measurement 0.5 s" in res.stdout


def test_config_of_a_bad_key_exits_2_naming_it(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "vibrobox", "config", "--set",
                           "system.layrs=3"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "system.layrs" in proc.stderr and proc.stdout == ""
    assert "Traceback" not in proc.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[system]\ndiameter = -0.002\n[run]\nblocks = 1\n")
    res = runner.invoke(app, ["config", str(bad)])
    assert res.exit_code == 2
    assert "system.diameter = -0.002" in res.output and "run.blocks = 1" in res.output
