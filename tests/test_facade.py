"""The Simulation facade, the writers and the CLI, driven by the real engine on short runs (a
bed of 100 disks for 0.3 s of simulated time takes a fraction of a second)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

import vibrobox as vb
from vibrobox import _core
from vibrobox._compat import tomllib
from vibrobox.cli import app, parse_set
from vibrobox.io.writers import OUTPUT_FILES, check_output_dir
from vibrobox.simulation import _engine_errors

SMALL = {"system": {"layers": 1.0}, "run": {"warmup_periods": 2, "measure_periods": 4,
                                            "samples_per_period": 8, "blocks": 4},
         "output": {"snapshots": 3}}


def small() -> vb.Config:
    return vb.Config.from_dict(SMALL)


# ----- --set parsing ------------------------------------------------------------------------


@pytest.mark.parametrize("item, expected", [
    ("system.layers=3", ("system.layers", 3)),
    ("system.layers=3.5", ("system.layers", 3.5)),
    ("run.sample_interval=1e-3", ("run.sample_interval", 1e-3)),
    ("collisions.law=constant", ("collisions.law", "constant")),
    ('collisions.law="constant"', ("collisions.law", "constant")),
    ("collisions.law = mcnamara-falcon", ("collisions.law", "mcnamara-falcon")),
    ("boundary.z=piston-lid", ("boundary.z", "piston-lid")),
    ("output.snapshots=4", ("output.snapshots", 4)),
    ("system.gravity=-9.8", ("system.gravity", -9.8)),
    ("system.gravity=0", ("system.gravity", 0)),
    ("flag=true", ("flag", True)),
    ("collisions.piston={law = 'constant', restitution = 0.5}",
     ("collisions.piston", {"law": "constant", "restitution": 0.5})),
    ("a.b=x=y", ("a.b", "x=y")),
])
def test_parse_set(item: str, expected: tuple) -> None:
    assert parse_set(item) == expected


@pytest.mark.parametrize("item", ["system.layers", "=3", "system.layers="])
def test_parse_set_refuses_malformed_items(item: str) -> None:
    with pytest.raises(vb.ConfigError):
        parse_set(item)


# ----- the facade ---------------------------------------------------------------------------


def test_run_returns_frames_and_a_full_summary() -> None:
    sim = vb.Simulation(small())
    assert sim.end_time == pytest.approx(0.3)
    result = sim.run()
    assert not result.partial
    s = result.summary
    for key in ("lid_pressure", "lid_pressure_err", "wall_seconds", "collisions_per_second",
                "events_per_second", "partial", "seed", "vibrobox_version", "particles"):
        assert key in s
    assert s["partial"] is False and s["seed"] == 1 and s["vibrobox_version"] == vb.__version__
    assert isinstance(result.timeseries, pd.DataFrame)
    assert len(result.timeseries) == (2 + 4) * 8 + 1
    # The measurement window is [warm-up, end): the sample at the end time enters no average.
    ts = result.timeseries
    assert list(ts["measuring"]) == [0.1 <= t < 0.3 - 1e-12 for t in ts["time"]]
    assert ts["measuring"].sum() == 4 * 8
    assert result.timeseries["measuring"].dtype == bool
    assert list(result.profiles.columns) == ["species", "z", "density", "kinetic_energy"]
    assert set(result.profiles["species"]) == {"all"}
    assert len(result.profiles) == 50
    assert list(result.profiles_phase.columns) == ["phase", "z", "density", "kinetic_energy"]
    assert len(result.profiles_phase) == 8 * 50
    assert len(result.snapshots) == 3
    assert [snap["time"] for snap in result.snapshots] == list(small().resolved.snapshot_times)
    snap = sim.snapshot()
    assert set(snap) == {"x", "z", "vx", "vz", "omega", "time", "piston_z"}
    assert snap["x"].dtype.name == "float64" and snap["x"].shape == (100,)
    sim.check()


def test_progress_is_reported_between_chunks() -> None:
    calls = []
    vb.Simulation(small()).run(progress=lambda t, end, rate: calls.append((t, end, rate)),
                               check_every=2_000)
    assert len(calls) > 3 and calls[-1][0] == pytest.approx(0.3)
    assert all(end == pytest.approx(0.3) for _, end, _ in calls)
    assert [t for t, _, _ in calls] == sorted(t for t, _, _ in calls)


def _interrupt_on_call(n: int):
    calls = []

    def progress(t: float, end: float, rate: float) -> None:
        calls.append(t)
        if len(calls) == n:
            raise KeyboardInterrupt

    return progress


def test_ctrl_c_returns_a_partial_result_and_run_resumes() -> None:
    sim = vb.Simulation(small())
    result = sim.run(progress=_interrupt_on_call(3), check_every=2_000)
    assert result.partial and result.summary["partial"] is True
    assert sim.time < sim.end_time
    again = sim.run()
    assert not again.partial and sim.time == pytest.approx(sim.end_time)


def test_a_stall_is_a_stall_error_with_its_data() -> None:
    stalling = small().with_overrides({"run.watchdog_events": 1000, "run.watchdog_seconds": 1.0})
    with pytest.raises(vb.StallError, match="stalled") as info:
        vb.Simulation(stalling).run()
    assert isinstance(info.value, vb.EngineError)
    assert info.value.events >= 1000 and info.value.window == 1.0
    assert 0 <= info.value.time <= 0.3
    assert info.value.contact_time == 1e-5


def test_a_stall_recommends_the_tc_model_only_when_it_is_off() -> None:
    """The watchdog's message (what vibrobox run prints): without the TC model it recommends
    t_c > 0; with t_c already positive it must not, and names what else to change."""
    strict = {"run.watchdog_events": 1000, "run.watchdog_seconds": 1.0}
    with pytest.raises(vb.StallError) as off:
        vb.Simulation(small().with_overrides({**strict, "collisions.contact_time": 0.0})).run()
    assert off.value.contact_time == 0.0
    assert "a contact time t_c > 0 (collisions.contact_time) usually cures it" in str(off.value)
    with pytest.raises(vb.StallError) as on:
        vb.Simulation(small().with_overrides(strict)).run()
    message = str(on.value)
    assert "t_c > 0" not in message
    assert "although the TC model is on (collisions.contact_time = 0.00001 s)" in message
    for key in ("increase collisions.contact_time", "collisions.restitution", "collisions.v0",
                "system.layers", "run.watchdog_events", "run.watchdog_seconds"):
        assert key in message, key


def test_an_engine_config_error_names_the_users_key(monkeypatch) -> None:
    """What only the engine refuses comes back as vibrobox.ConfigError naming the user's dotted
    key, built from the engine exception's attributes (the engine names its own fields)."""
    engine_json = vb.Config.engine_json

    def bad_diameter(self: vb.Config) -> str:
        cfg = json.loads(engine_json(self))
        cfg["diameter"] = -0.002
        return json.dumps(cfg)

    monkeypatch.setattr(vb.Config, "engine_json", bad_diameter)
    with pytest.raises(vb.ConfigError) as info:
        vb.Simulation(small())
    assert info.value.keys == ["system.diameter"]
    assert str(info.value).startswith("engine rejected the config: system.diameter = -0.002: ")
    cause = info.value.__cause__
    assert isinstance(cause, _core.ConfigError) and cause.value == "-0.002" and cause.allowed


@pytest.mark.parametrize("engine_key, user_key", [
    ("diameter", "system.diameter"), ("system.diameter", "system.diameter"),
    ("piston_law.r0", "collisions.piston.r0"), ("pair_law.restitution", "collisions.restitution"),
    ("phase_bins", "run.samples_per_period"), ("snapshot_times", "output.snapshots"),
    ("lid_tangential_restitution", "collisions.lid.tangential_restitution"),
    # Already the user's keys (what the engine said before it named its own fields).
    ("boundary.height", "boundary.height"), ("seed", "seed"),
    ("collisions.piston.r0", "collisions.piston.r0"),
])
def test_engine_fields_map_to_user_keys(engine_key: str, user_key: str) -> None:
    from vibrobox.config.engine_keys import user_key as translate

    assert translate(engine_key) == user_key


def test_every_engine_field_has_a_user_key() -> None:
    from vibrobox.config.engine_keys import ENGINE_KEYS

    engine = json.loads(vb.Simulation(small())._engine.config_json())
    assert set(engine) - {"neighbours"} <= set(ENGINE_KEYS)
    assert set(_core.limits()) - {"restitution", "r0", "v0"} <= set(ENGINE_KEYS)


@pytest.mark.parametrize("panic", [_core.InternalError, _core.PanicException])
def test_panics_are_recognised_by_type(panic: type[BaseException]) -> None:
    with pytest.raises(vb.EngineError, match="internal engine error: boom"), \
            _engine_errors(_core):
        raise panic("boom")


def test_checkpoint_refusals_are_checkpoint_errors(tmp_path: Path) -> None:
    sim = vb.Simulation(small())
    sim.advance(0.05)
    path = sim.save_checkpoint(tmp_path / "c.vbx")
    blob = bytearray(path.read_bytes())
    blob[-100] ^= 0x10
    (tmp_path / "flipped.vbx").write_bytes(bytes(blob))
    with pytest.raises(vb.CheckpointError, match="flipped.vbx"):
        vb.Simulation.from_checkpoint(tmp_path / "flipped.vbx")
    # The header's config is outside the engine's checksum: it must match the engine's.
    text = path.read_bytes().replace(b"seed = 1", b"seed = 3", 1)
    (tmp_path / "header.vbx").write_bytes(text)
    with pytest.raises(vb.CheckpointError, match="header.vbx.*not the one"):
        vb.Simulation.from_checkpoint(tmp_path / "header.vbx")
    with pytest.raises(vb.CheckpointError, match="missing.vbx"):
        vb.Simulation.from_checkpoint(tmp_path / "missing.vbx")


def test_simulation_accepts_paths_dicts_and_none(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text(small().to_toml())
    assert vb.Simulation(path).config.engine_config() == small().engine_config()
    assert vb.Simulation(SMALL).config.resolved.particles == 100
    assert vb.Simulation().config.resolved.particles == 200
    with pytest.raises(TypeError):
        vb.Simulation(42)  # type: ignore[arg-type]


# ----- writers ------------------------------------------------------------------------------


def test_result_write_makes_every_file(tmp_path: Path) -> None:
    result = vb.Simulation(small()).run()
    out = result.write(tmp_path / "out")
    for name in OUTPUT_FILES + ("snapshots.pvd",):
        assert (out / name).is_file(), name
    assert len(list((out / "snapshots").glob("frame_*.vtp"))) == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 1 and summary["partial"] is False
    config = tomllib.loads((out / "config.toml").read_text())
    assert config["vibrobox_version"] == vb.__version__
    assert vb.Config.from_toml(out / "config.toml").engine_config() == small().engine_config()
    assert len(pd.read_parquet(out / "timeseries.parquet")) == len(result.timeseries)
    assert list(pd.read_parquet(out / "profiles_phase.parquet").columns) == [
        "phase", "z", "density", "kinetic_energy"]
    # No leftovers of the temporary directory.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_nan_in_summary_is_written_as_null(tmp_path: Path) -> None:
    # Stopped within the first block of the measurement: no standard errors yet.
    sim = vb.Simulation(small())
    sim.advance(sim.warmup_end)
    result = sim.run(progress=_interrupt_on_call(1), check_every=1_000)
    assert result.partial
    out = result.write(tmp_path / "out")
    assert json.loads((out / "summary.json").read_text())["lid_pressure_err"] is None


def test_existing_output_dir_is_refused_then_replaced_with_force(
                                                                 tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "precious.txt").write_text("keep me")
    result = vb.Simulation(small()).run()
    with pytest.raises(vb.OutputExistsError, match="--force"):
        result.write(out)
    assert (out / "precious.txt").read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    result.write(out, force=True)
    assert not (out / "precious.txt").exists() and (out / "summary.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_empty_output_dir_is_fine(tmp_path: Path) -> None:
    (tmp_path / "out").mkdir()
    vb.Simulation(small()).run().write(tmp_path / "out")
    assert (tmp_path / "out" / "summary.json").is_file()


def test_output_path_that_is_a_file(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("")
    with pytest.raises(NotADirectoryError):
        check_output_dir(tmp_path / "f", force=True)


# ----- the CLI, in process ------------------------------------------------------------------

runner = CliRunner()


def write_small(tmp_path: Path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(small().to_toml())
    return path


def test_cli_run_writes_everything(tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = runner.invoke(app, ["run", str(write_small(tmp_path)), "--out", str(out),
                              "--set", "system.layers=1.5", "--set", "collisions.law=constant"])
    assert res.exit_code == 0, res.output
    for name in OUTPUT_FILES + ("snapshots.pvd",):
        assert (out / name).is_file()
    cfg = vb.Config.from_toml(out / "config.toml")
    assert cfg.resolved.particles == 150 and cfg.collisions.law == "constant"


SHORT_SET = ["--set", "run.warmup_periods=1", "--set", "run.measure_periods=2"]


def test_cli_without_config_runs_the_default(tmp_path: Path) -> None:
    res = runner.invoke(app, ["run", "--out", str(tmp_path / "o"), "--quiet", *SHORT_SET])
    assert res.exit_code == 0, res.output
    assert vb.Config.from_toml(tmp_path / "o" / "config.toml").to_dict() == \
        vb.Config.default().with_overrides({"run.warmup_periods": 1,
                                            "run.measure_periods": 2}).to_dict()


def test_cli_config_errors_exit_2_naming_the_key(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[system]\ndiameter = -0.002\n")
    res = runner.invoke(app, ["run", str(bad), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2
    assert "system.diameter = -0.002: must be > 0" in res.output
    assert "Traceback" not in res.output
    assert not (tmp_path / "o").exists()
    res = runner.invoke(app, ["run", "--out", str(tmp_path / "o"), "--set", "system.diamter=1"])
    assert res.exit_code == 2 and "unknown key 'system.diamter'" in res.output
    res = runner.invoke(app, ["run", "--out", str(tmp_path / "o"), "--set", "nonsense"])
    assert res.exit_code == 2
    res = runner.invoke(app, ["run", str(tmp_path / "missing.toml"), "--out",
                              str(tmp_path / "o")])
    assert res.exit_code == 2 and "cannot read config file" in res.output


def test_cli_refuses_a_non_empty_output_dir(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("old")
    res = runner.invoke(app, ["run", str(write_small(tmp_path)), "--out", str(out)])
    assert res.exit_code == 2 and "--force" in res.output
    assert sorted(p.name for p in out.iterdir()) == ["old.txt"]
    res = runner.invoke(app, ["run", str(write_small(tmp_path)), "--out", str(out), "--force",
                              "--quiet"])
    assert res.exit_code == 0, res.output
    assert not (out / "old.txt").exists() and (out / "summary.json").is_file()


def test_cli_engine_errors_exit_1(tmp_path: Path) -> None:
    stall = ["--set", "run.watchdog_events=1000", "--set", "run.watchdog_seconds=1.0"]
    res = runner.invoke(app, ["run", str(write_small(tmp_path)), "--out", str(tmp_path / "o"),
                              *stall])
    assert res.exit_code == 1
    assert "engine error: simulation stalled" in res.output
    assert "Traceback" not in res.output
    res = runner.invoke(app, ["run", str(write_small(tmp_path)), "--out", str(tmp_path / "o"),
                              "--debug", *stall])
    assert res.exit_code == 1 and "Traceback" in res.output
    assert not (tmp_path / "o").exists()


def test_cli_ctrl_c_writes_partial_results(tmp_path: Path, monkeypatch) -> None:
    from vibrobox.simulation import Simulation

    chunk = Simulation._chunk
    calls = []

    def interrupted(self, until: float, limit: int) -> bool:
        calls.append(limit)
        if len(calls) == 3:
            raise KeyboardInterrupt  # Ctrl-C arriving while the engine runs
        return chunk(self, until, min(limit, 2_000))

    monkeypatch.setattr(Simulation, "_chunk", interrupted)
    res = runner.invoke(app, ["run", str(write_small(tmp_path)), "--out", str(tmp_path / "o")])
    assert res.exit_code == 130, res.output
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["partial"] is True


def test_cli_version() -> None:
    res = runner.invoke(app, ["--version"])
    assert res.exit_code == 0 and vb.__version__ in res.output


def test_bench_configs_are_what_they_claim() -> None:
    from vibrobox.bench import CASES

    for n in (1_000, 10_000, 100_000):
        gas = CASES[f"gas-2d-{n}"].build(False)
        assert gas.boundary.z == "periodic" and gas.system.gravity == 0.0
        assert gas.resolved.particles == n
        assert gas.system.width == pytest.approx(gas.resolved.height)
        assert gas.resolved.area_fraction == pytest.approx(0.5)
        assert gas.resolved.pair_law == {"law": "constant", "restitution": 1.0}
        assert gas.collisions.contact_time == 0.0
    gas3 = CASES["gas-3d-10976"].build(False)
    assert gas3.system.dimensions == 3 and gas3.resolved.particles == 10_976
    assert gas3.resolved.volume_fraction == pytest.approx(0.45)
    assert gas3.system.width == pytest.approx(gas3.resolved.height)
    assert gas3.system.depth == pytest.approx(gas3.system.width)
    for n in (1, 2, 4, 8):
        bed = CASES[f"bed-2d-n{n}"].build(False)
        assert bed.resolved.layers == n and bed.piston.frequency == 20.0
        assert bed.resolved.pair_law["law"] == "mcnamara-falcon" and bed.system.gravity == 9.8
    bed3 = CASES["bed-3d-n2"].build(False)
    assert bed3.system.dimensions == 3 and bed3.resolved.layers == 2.0
    assert bed3.resolved.pair_law["law"] == "mcnamara-falcon"


def test_a_box_without_walls_writes_its_wall_values_as_null(tmp_path: Path) -> None:
    """A periodic box has no piston and no lid: their six values (and errors) are NaN, null in
    summary.json, not 0; a box with walls reports numbers."""
    gas = {"boundary": {"z": "periodic", "height": 0.03},
           "system": {"particles": 60, "gravity": 0.0, "width": 0.03},
           "piston": {"amplitude": 0.0},
           "collisions": {"law": "constant", "restitution": 1.0, "contact_time": 0.0},
           "run": {"warmup_seconds": 0.01, "measure_seconds": 0.02, "sample_interval": 0.002,
                   "blocks": 4}}
    out = vb.Simulation(gas).run().write(tmp_path / "gas")
    summary = json.loads((out / "summary.json").read_text())
    for wall in ("lid", "piston"):
        for name in ("pressure", "collision_rate", "impulse"):
            assert summary[f"{wall}_{name}"] is None and summary[f"{wall}_{name}_err"] is None
    assert summary["temperature"] > 0 and summary["virial_pressure"] > 0
    bed = vb.Simulation(small()).run().summary
    assert bed["lid_pressure"] >= 0 and bed["piston_pressure"] > 0
