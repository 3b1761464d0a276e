"""``initial.from``: a run that starts from the last state of another (a finished run
directory's ``final_state.parquet``, or a checkpoint) under its own config, for frequency ramps
and hysteresis (docs/config.md, ``[initial]``). The state is the engine's, bit for bit; the
resolved config records the file and its SHA-256; nothing read is trusted (a changed file, a
state of another size or dimension, a missing file are refused, naming the key)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomllib
from support import requires_core, run_cli

import vibrobox as vb
from vibrobox.config import Config
from vibrobox.io.state import STATE_FILE, write_state

pytestmark = requires_core

SHORT = {"run": {"warmup_periods": 2, "measure_periods": 4}}


@pytest.fixture(scope="module")
def first(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, vb.Result]:
    out = tmp_path_factory.mktemp("ramp") / "f20"
    data = {**SHORT, "collisions": {"tangential_restitution": 0.5}}
    result = vb.Simulation(Config.from_dict(data)).run(handle_signals=False)
    result.write(out)
    return out, result


def _ramp(source: Path | str, **more: Any) -> dict[str, Any]:
    return {**SHORT, "piston": {"frequency": 25.0}, "collisions": {"tangential_restitution": 0.5},
            "initial": {"from": str(source), **more}}


def _same_state(snap: dict[str, Any], state: dict[str, Any]) -> None:
    for key in ("x", "z", "vx", "vz", "omega", *(("y", "vy") if "y" in state else ())):
        np.testing.assert_array_equal(np.asarray(snap[key]), np.asarray(state[key]), err_msg=key)


def test_a_run_starts_from_the_last_state_of_another(first: tuple[Path, vb.Result]) -> None:
    out, result = first
    assert (out / STATE_FILE).is_file()
    back = vb.load_run(out).final_state
    assert back is not None
    _same_state(back, result.final_state or {})
    sim = vb.Simulation(Config.from_dict(_ramp(out)))
    assert sim.time == 0.0
    _same_state(sim.snapshot(), result.final_state or {})
    sim.check()
    ramped = sim.run(handle_signals=False)
    assert ramped.summary["collisions"] > 0 and not ramped.partial


def test_the_resolved_config_records_the_state_and_refuses_a_changed_one(
        first: tuple[Path, vb.Result], tmp_path: Path) -> None:
    out, result = first
    source = tmp_path / "source"
    source.mkdir()
    (source / STATE_FILE).write_bytes((out / STATE_FILE).read_bytes())
    done = run_cli("run", "--set", f"initial.from={str(source)!r}", "--set",
                   "piston.frequency=25.0", "--set", "run.warmup_periods=2", "--set",
                   "run.measure_periods=4", "--out", str(tmp_path / "b"), "--quiet")
    assert done.returncode == 0, done.stderr
    written = tomllib.loads((tmp_path / "b" / "config.toml").read_text())["initial"]
    assert written["from"] == str((source / STATE_FILE).absolute())
    assert len(written["from_sha256"]) == 64
    # The recorded config runs again as long as the file is the same ...
    Config.from_toml(tmp_path / "b" / "config.toml")
    # ... and is refused, naming the digest, once it is not.
    changed = dict(result.final_state or {})
    changed["vx"] = np.asarray(changed["vx"]) * 1.0000001
    write_state(source / STATE_FILE, changed)
    again = run_cli("run", str(tmp_path / "b" / "config.toml"), "--out", str(tmp_path / "c"))
    assert again.returncode == 2
    assert "initial.from_sha256" in again.stderr + again.stdout


def test_a_checkpoint_starts_a_run_too(first: tuple[Path, vb.Result], tmp_path: Path) -> None:
    sim = vb.Simulation(Config.from_dict(SHORT))
    sim.advance(0.2)
    ckpt = sim.save_checkpoint(tmp_path / "state.vbx")
    ramped = vb.Simulation(Config.from_dict(_ramp(ckpt)))
    _same_state(ramped.snapshot(), {k: v for k, v in sim.snapshot().items()})


@pytest.mark.parametrize(("change", "key", "words"), [
    ({"system": {"layers": 1.0}}, "initial.from", "100 particles"),
    ({"system": {"dimensions": 3, "width": 0.02}}, "initial.from", "2D state"),
    ({"boundary": {"lid_gap": 0.001}}, "initial.from", "outside the box"),
])
def test_a_state_that_does_not_fit_is_refused_naming_the_key(
        first: tuple[Path, vb.Result], change: dict[str, Any], key: str, words: str) -> None:
    out, _ = first
    data = {**_ramp(out), **change}
    with pytest.raises(vb.ConfigError) as info:
        vb.Simulation(Config.from_dict(data))
    assert key in [k for k, _ in info.value.problems], info.value.problems
    assert words in str(info.value), str(info.value)


def test_a_missing_source_is_refused_naming_the_key(tmp_path: Path) -> None:
    for source in (tmp_path / "nothing", tmp_path):
        with pytest.raises(vb.ConfigError) as info:
            Config.from_dict(_ramp(source))
        assert [k for k, _ in info.value.problems] == ["initial.from"]
    with pytest.raises(vb.ConfigError) as info:
        Config.from_dict({"initial": {"from_sha256": "00"}})
    assert [k for k, _ in info.value.problems] == ["initial.from_sha256"]


def test_a_3d_run_starts_from_a_3d_state(tmp_path: Path) -> None:
    bed = {"system": {"dimensions": 3, "width": 0.02, "layers": 2.0}, **SHORT}
    a = vb.Simulation(Config.from_dict(bed)).run(handle_signals=False)
    a.write(tmp_path / "a")
    b = vb.Simulation(Config.from_dict({**bed, "piston": {"frequency": 15.0},
                                        "initial": {"from": str(tmp_path / "a")}}))
    snap = b.snapshot()
    assert snap["omega"].shape == (a.config.resolved.particles, 3)
    _same_state(snap, a.final_state or {})
    b.run(handle_signals=False)
