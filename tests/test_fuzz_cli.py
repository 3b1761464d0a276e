"""Fuzz tests of ``vibrobox run`` (issue 4): random ``--set key=value`` arguments and random
config files.

What must hold, whatever the arguments:

- the exit code is 0 (a valid config: the run completes and writes every file, and its
  ``config.toml`` reproduces the config), or 2 with a message that names the key (or says the
  TOML is malformed, or that the output directory is taken); 1 only for a watchdog stall of a
  valid config (an engine error, not a config problem); never an uncaught exception (a Python
  traceback);
- an existing non-empty output directory is never modified: its listing and file contents are
  the same before and after.

The CLI runs in process (typer's CliRunner) with the compiled engine; runs are kept tiny by
overrides appended after the random ones (at most 50 disks, 0.05 s of warm-up and 0.1 s of
measurement). A few cases run ``python -m vibrobox`` in a subprocess, to see what a user sees.

Bugs found here have reproductions at the end, kept as regression tests now fixed (P3, P4, P5
and engine bug E, described in tests/test_fuzz_config.py); the properties leave those inputs
to them.
"""

from __future__ import annotations

import hashlib
import tempfile
import traceback
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from hypothesis import HealthCheck, event, given, reject, settings
from hypothesis import strategies as st
from support import requires_core, run_cli
from typer.testing import CliRunner

import vibrobox as vb
from test_fuzz_config import (
    VALUE_KEYS,
    check_error,
    identifiers,
    mutated_defaults,
    small_base,
    table_then_key_inside,
    toml_text,
)
from vibrobox.cli import app, parse_set
from vibrobox.config import Config
from vibrobox.io.writers import OUTPUT_FILES

pytestmark = requires_core

runner = CliRunner()

#: Appended after the random overrides, so that a valid config always makes a tiny run.
TINY = ["run.warmup_seconds=0.05", "run.measure_seconds=0.1", "run.blocks=2",
        "run.watchdog_events=20000"]

# ----- arguments -------------------------------------------------------------------------------

#: Values as a user types them: TOML values, bare words, and things that are neither.
hostile_raw = st.sampled_from([
    "nan", "inf", "-inf", "+inf", "0", "-0", "0.0", "-0.0", "-1", "1", "2", "0.5", "1e-300",
    "1e300", "1e400", "18446744073709551616", "18446744073709551615", "-9223372036854775809",
    "true", "false", '"text"', "'single'", "constant", "walls", "periodic", "piston-lid",
    "mcnamara-falcon", "[1, 2]", "[]", "{a = 1}", "{}", "1979-05-27", "07:32:00",
    "1979-05-27T07:32:00Z", "0x10", "1_000", "= =", "\"unterminated", "[", "}", "a b",
])

#: Plausible values by key: mostly valid, so that the runs get exercised.
PLAUSIBLE: dict[str, st.SearchStrategy[str]] = {
    "system.particles": st.integers(1, 50).map(str),
    "system.layers": st.sampled_from(["0.1", "0.2", "0.25"]),
    "system.diameter": st.sampled_from(["0.002", "0.003", "0.0015"]),
    "system.width": st.sampled_from(["0.05", "0.1", "0.2"]),
    "system.gravity": st.sampled_from(["0", "9.8", "-3.5", "20.0"]),
    "boundary.z": st.sampled_from(["piston-lid", "walls", "periodic", '"walls"']),
    "boundary.lid_gap": st.sampled_from(["0.005", "0.015", "0.0"]),
    "boundary.height": st.sampled_from(["0.01", "0.02", "0.05"]),
    "piston.amplitude": st.sampled_from(["0", "0.0", "0.005", "0.025"]),
    "piston.frequency": st.sampled_from(["10", "20.0", "45.5"]),
    "collisions.law": st.sampled_from(["constant", "mcnamara-falcon"]),
    "collisions.restitution": st.sampled_from(["0.7", "0.95", "1", "1.0"]),
    "collisions.r0": st.sampled_from(["0.8", "0.95"]),
    "collisions.v0": st.sampled_from(["0.1", "0.3"]),
    "collisions.tangential_restitution": st.sampled_from(["-1", "-1.0", "0.0", "0.5", "1.0"]),
    "collisions.contact_time": st.sampled_from(["1e-5", "1e-4", "0.00001"]),
    "collisions.piston.law": st.sampled_from(["constant", "mcnamara-falcon"]),
    "collisions.lid.restitution": st.sampled_from(["0.5", "0.9"]),
    "initial.speed": st.sampled_from(["0.1", "0.5", "1"]),
    "run.samples_per_period": st.sampled_from(["8", "16", "32"]),
    "run.sample_interval": st.sampled_from(["0.005", "0.01"]),
    "output.snapshots": st.sampled_from(["0", "1", "2"]),
    "output.profile_bins": st.sampled_from(["1", "10", "50"]),
    "seed": st.sampled_from(["0", "1", "12345", "18446744073709551615"]),
}

bad_keys = st.one_of(
    st.sampled_from(["", ".", "system.", ".layers", "system..layers", "seed.x", "system",
                     "collisions.piston", "nonsense", "system.diamter", "run.x.y"]),
    identifiers,
    st.builds(lambda k, w: f"{k}.{w}", st.sampled_from(VALUE_KEYS), identifiers),
)


@st.composite
def set_items(draw, plausible: bool) -> list[str]:
    """Arguments of ``--set``: key=value pairs, and now and then one that is not a pair."""
    items = []
    for _ in range(draw(st.integers(0, 4))):
        if plausible:
            key = draw(st.sampled_from(sorted(PLAUSIBLE)))
            raw = draw(st.one_of(PLAUSIBLE[key], PLAUSIBLE[key], hostile_raw))
        else:
            key = draw(st.one_of(st.sampled_from(VALUE_KEYS), bad_keys))
            raw = draw(st.one_of(hostile_raw, st.text(max_size=6)))
        form = draw(st.sampled_from(["k=v", "k=v", "k=v", "k = v", "k", "=v", "k="]))
        items.append({"k=v": f"{key}={raw}", "k = v": f"{key} = {raw}", "k": key,
                      "=v": f"={raw}", "k=": f"{key}="}[form])
    return items


# ----- running the CLI ---------------------------------------------------------------------------


def invoke(args: list[str]):
    res = runner.invoke(app, args)
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        tb = "".join(traceback.format_exception(res.exception))
        pytest.fail(f"vibrobox {' '.join(args)!r} raised (a traceback for the user):\n{tb}")
    assert "Traceback" not in res.output, res.output
    return res


def expected(config_file: Path | None, sets: list[str]) -> Config | vb.ConfigError | None:
    """What the CLI should make of these arguments: the config, or the ConfigError; None for
    inputs that hit a known bug (which the property then leaves alone)."""
    try:
        cfg = Config.from_toml(config_file) if config_file is not None else Config.default()
        overrides = dict(parse_set(item) for item in sets)
        if table_then_key_inside(overrides):
            return None  # config bug P4
        cfg = cfg.with_overrides(overrides) if sets else cfg
    except vb.ConfigError as exc:
        return exc
    except (OverflowError, RecursionError):
        return None  # config bugs P5, P3
    r, d = cfg.resolved, cfg.system.diameter
    if (cfg.system.width / d) * ((r.height + r.amplitude) / d) > 1e6:
        return None  # engine bug E
    return cfg


def snapshot_dir(path: Path) -> dict[str, str]:
    """Every file under ``path`` (relative name → sha256 of its bytes; directories as 'dir')."""
    out = {}
    for p in sorted(path.rglob("*")):
        rel = str(p.relative_to(path))
        out[rel] = "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def printable(text: str) -> str:
    """Text as the terminal shows it: control characters dropped (rich drops them), runs of
    white space (line wrapping) as one space."""
    kept = "".join(c for c in text if c in "\n\t " or c.isprintable())
    return " ".join(kept.split())


def assert_names_the_problem(output: str, exc: vb.ConfigError) -> None:
    check_error(exc)
    for _, message in exc.problems:
        assert printable(message) in printable(output), (
            f"{message!r} not in the output:\n{output}")


occupied_files = st.dictionaries(
    st.sampled_from(["summary.json", "config.toml", "notes.txt", "a/b.bin", ".hidden",
                     "snapshots/frame_0.vtp", "x"]),
    st.binary(max_size=64), min_size=1, max_size=4)

def cli_settings(examples: int) -> settings:
    return settings(max_examples=examples, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# ----- properties --------------------------------------------------------------------------------


@cli_settings(300)
@given(sets=set_items(plausible=False), data=st.none() | mutated_defaults(),
       files=occupied_files, quiet=st.booleans())
def test_an_occupied_output_directory_is_never_touched(
        sets: list[str], data: dict[str, Any] | None, files: dict[str, bytes],
        quiet: bool) -> None:
    # Any arguments, any config file: the CLI stops with 2 before running (on the config, or
    # on the directory), and the directory is as it was.
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        config_file = None
        if data is not None:
            text = toml_text(data)
            if text is None:
                reject()
            config_file = tmp / "config in.toml"
            config_file.write_text(text, encoding="utf-8")
        out = tmp / "out"
        for name, content in files.items():
            (out / name).parent.mkdir(parents=True, exist_ok=True)
            (out / name).write_bytes(content)
        want = expected(config_file, sets)
        if want is None:
            reject()
        before = snapshot_dir(out)
        args = ["run", *([str(config_file)] if config_file else []), "--out", str(out)]
        args += [a for item in sets for a in ("--set", item)] + (["--quiet"] if quiet else [])
        res = invoke(args)
        assert res.exit_code == 2, res.output
        if isinstance(want, vb.ConfigError):
            event("config error")
            assert_names_the_problem(res.output, want)
        else:
            event("valid config, occupied directory")
            assert "exists and is not empty" in res.output and "--force" in res.output
        assert snapshot_dir(out) == before


@cli_settings(100)
@given(sets=set_items(plausible=True), particles=st.integers(1, 50),
       with_file=st.booleans(), file_sets=set_items(plausible=True))
def test_tiny_runs_finish_or_name_the_problem(sets: list[str], particles: int,
                                             with_file: bool, file_sets: list[str]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        config_file = None
        if with_file:
            # A config file of its own: the small base with other plausible overrides.
            base = expected(None, file_sets)
            if not isinstance(base, Config):
                reject()
            config_file = tmp / "cfg.toml"
            config_file.write_text(base.to_toml(), encoding="utf-8")
        sets = sets + TINY + [f"system.particles={particles}"]
        want = expected(config_file, sets)
        if want is None:
            reject()
        out = tmp / "out"
        args = ["run", *([str(config_file)] if config_file else []), "--out", str(out), "--quiet"]
        res = invoke(args + [a for item in sets for a in ("--set", item)])
        if isinstance(want, vb.ConfigError):
            event("config error")
            assert res.exit_code == 2, res.output
            assert_names_the_problem(res.output, want)
            assert not out.exists()
        elif res.exit_code == 0:
            event("ran")
            for name in OUTPUT_FILES:
                assert (out / name).is_file(), name
            if want.output.snapshots:
                assert (out / "snapshots.pvd").is_file()
            again = Config.from_toml(out / "config.toml")
            assert again.engine_config() == want.engine_config()
        elif res.exit_code == 2:
            # Valid for the config, refused by the engine: the message names the key.
            event("refused by the engine")
            assert "engine rejected the config:" in res.output, res.output
            text = res.output.split("engine rejected the config:", 1)[1]
            assert any(key in text for key in VALUE_KEYS if "." in key), res.output
            assert not out.exists()
        else:
            event("engine error")
            assert res.exit_code == 1, res.output
            assert "engine error: simulation stalled" in res.output, res.output
            assert not out.exists()


@cli_settings(150)
@given(sets=set_items(plausible=False))
def test_config_errors_on_the_command_line_exit_2(sets: list[str]) -> None:
    # A fresh output directory: nothing is created when the config is refused.
    sets = [s for s in sets if "=" in s]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        want = expected(None, sets + TINY + ["system.particles=5"])
        if not isinstance(want, vb.ConfigError):
            reject()
        args = ["run", "--out", str(out), "--quiet"]
        res = invoke(args + [a for item in sets + TINY + ["system.particles=5"]
                             for a in ("--set", item)])
        assert res.exit_code == 2, res.output
        assert_names_the_problem(res.output, want)
        assert not out.exists()


# ----- a handful of cases as the user runs them ------------------------------------------------


@pytest.mark.parametrize("sets, code, words", [
    (["system.diameter=nan"], 2, "system.diameter = nan"),
    (["system.diamter=1"], 2, "unknown key 'system.diamter'"),
    (["collisions.law=elastic"], 2, "collisions.law = \"elastic\""),
    (["output.profile_bins=1e400"], 2, "output.profile_bins = inf"),
    (["nonsense"], 2, "expected section.key=value"),
    (["system.particles=20", "piston.frequency=30"], 0, ""),
])
def test_subprocess_cases(tmp_path: Path, sets: list[str], code: int, words: str) -> None:
    out = tmp_path / "out"
    args = ["run", "--out", str(out), "--quiet"]
    args += [a for item in sets + TINY for a in ("--set", item)]
    proc = run_cli(*args, timeout=120)
    assert proc.returncode == code, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    assert words in proc.stdout + proc.stderr
    if code == 0:
        assert all((out / name).is_file() for name in OUTPUT_FILES)


def test_subprocess_occupied_directory(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    proc = run_cli("run", "--out", str(out), "--quiet", *[a for s in TINY for a in ("--set", s)])
    assert proc.returncode == 2 and "exists and is not empty" in proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert (out / "keep.txt").read_text() == "mine"


# ----- reproductions of the bugs found ---------------------------------------------------------


def test_overriding_a_table_then_a_key_in_it_exits_2(tmp_path: Path) -> None:
    proc = run_cli("run", "--out", str(tmp_path / "o"), "--set", "system=3",
                   "--set", "system.layers=2")
    # Today: "AttributeError: 'int' object has no attribute 'pop'", exit 1.
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr


def test_a_subnormal_diameter_exits_2(tmp_path: Path) -> None:
    proc = run_cli("run", "--out", str(tmp_path / "o"), "--set", "system.diameter=1e-320")
    # Today: "OverflowError: cannot convert float infinity to integer", exit 1.
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr


def test_a_deeply_nested_config_file_exits_2(tmp_path: Path) -> None:
    bad = tmp_path / "deep.toml"
    bad.write_text("a = " + "[" * 600 + "]" * 600 + "\n")
    proc = run_cli("run", str(bad), "--out", str(tmp_path / "o"))
    # Today: "RecursionError: maximum recursion depth exceeded", exit 1.
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr


def test_a_tall_box_is_not_an_internal_error(tmp_path: Path) -> None:
    proc = run_cli("run", "--out", str(tmp_path / "o"), "--quiet", "--set",
                   "boundary.lid_gap=1e300", "--set", "system.particles=5",
                   *[a for s in TINY for a in ("--set", s)])
    # Today: "error: engine error: internal error in vibrobox-core: capacity overflow", exit 1.
    assert proc.returncode in (0, 2), proc.stderr


def test_the_tiny_overrides_make_a_valid_run_of_the_base() -> None:
    # The properties above rely on TINY turning the defaults into a small valid run.
    data = small_base()
    cfg = Config.from_toml_str(tomli_w.dumps(data)).with_overrides(
        dict(parse_set(item) for item in TINY + ["system.particles=50"]))
    assert cfg.resolved.particles == 50 and cfg.resolved.end_time == pytest.approx(0.15)
