"""The config: defaults, resolution, round trips, overrides and every error naming its key."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vibrobox as vb
from vibrobox._compat import tomllib
from vibrobox.config import MAX_AREA_FRACTION, Config


def error_for(overrides: dict, base: Config | None = None) -> vb.ConfigError:
    with pytest.raises(vb.ConfigError) as info:
        (base or Config.default()).with_overrides(overrides)
    return info.value


# ----- defaults and resolution ------------------------------------------------------------


def test_default_is_the_papers_bed() -> None:
    cfg = Config.default()
    r = cfg.resolved
    assert r.particles == 200  # n = 2 layers of 2 mm disks across 20 cm
    assert r.layers == 2.0
    assert r.rest_height == pytest.approx(0.004)
    assert r.height == pytest.approx(0.019)  # h0 + 15 mm
    assert r.has_piston and r.amplitude == 0.025 and r.period == pytest.approx(0.05)
    assert r.warmup_seconds == pytest.approx(2.5)
    assert r.measure_seconds == pytest.approx(10.0)
    assert r.sample_interval == pytest.approx(0.05 / 32)
    assert r.phase_bins == 32
    assert r.snapshot_times == ()
    mf = {"law": "mcnamara-falcon", "r0": 0.95, "v0": 0.3}
    assert r.pair_law == r.piston_law == r.lid_law == mf


def test_engine_config_has_the_contract_keys() -> None:
    engine = Config.default().engine_config()
    assert set(engine) == {
        "seed", "particles", "diameter", "mass", "width", "gravity", "boundary", "height",
        "amplitude", "frequency", "pair_law", "piston_law", "lid_law",
        "pair_tangential_restitution", "piston_tangential_restitution",
        "lid_tangential_restitution", "contact_time", "initial_speed", "warmup_seconds",
        "measure_seconds", "sample_interval", "phase_bins", "snapshot_times", "profile_bins",
        "blocks", "watchdog_events", "watchdog_seconds",
    }
    assert engine["particles"] == 200 and engine["boundary"] == "piston-lid"
    assert engine["height"] == pytest.approx(0.019)
    assert engine["contact_time"] == 1e-5 and engine["initial_speed"] == 0.5
    assert engine["profile_bins"] == 50 and engine["blocks"] == 20
    assert engine["watchdog_events"] == 1_000_000 and engine["watchdog_seconds"] == 1e-9
    json.loads(Config.default().engine_json())


def test_particles_give_layers_and_rest_height() -> None:
    r = Config.from_dict({"system": {"particles": 150}}).resolved
    assert r.particles == 150
    assert r.layers == pytest.approx(1.5)
    assert r.rest_height == pytest.approx(0.003)
    assert r.height == pytest.approx(0.018)


def test_layers_round_to_the_nearest_disk() -> None:
    assert Config.from_dict({"system": {"layers": 0.025}}).resolved.particles == 3  # 2.5 -> 3
    assert Config.from_dict({"system": {"layers": 1.004}}).resolved.particles == 100


def test_height_is_absolute_and_lid_gap_relative() -> None:
    assert Config.from_dict({"boundary": {"height": 0.03}}).resolved.height == 0.03
    cfg = Config.from_dict({"system": {"layers": 3}, "boundary": {"lid_gap": 0.005}})
    assert cfg.resolved.height == pytest.approx(0.011)


def test_constant_law_and_sub_table_overrides() -> None:
    cfg = Config.from_dict({
        "collisions": {"law": "constant", "restitution": 0.7, "tangential_restitution": 0.5,
                       "piston": {"restitution": 0.9},
                       "lid": {"law": "mcnamara-falcon", "r0": 0.8,
                               "tangential_restitution": -1.0}},
    })
    engine = cfg.engine_config()
    assert engine["pair_law"] == {"law": "constant", "restitution": 0.7}
    assert engine["piston_law"] == {"law": "constant", "restitution": 0.9}
    assert engine["lid_law"] == {"law": "mcnamara-falcon", "r0": 0.8, "v0": 0.3}
    assert engine["pair_tangential_restitution"] == 0.5
    assert engine["piston_tangential_restitution"] == 0.5
    assert engine["lid_tangential_restitution"] == -1.0


def test_overriding_the_pair_law_reaches_the_walls() -> None:
    cfg = Config.default().with_overrides({"collisions.law": "constant"})
    assert cfg.resolved.piston_law == {"law": "constant", "restitution": 0.95}
    assert cfg.resolved.lid_law == {"law": "constant", "restitution": 0.95}


def test_samples_in_seconds_switch_off_phase_bins() -> None:
    r = Config.from_dict({"run": {"sample_interval": 0.01}}).resolved
    assert r.sample_interval == 0.01 and r.phase_bins == 0


def test_run_lengths_in_seconds() -> None:
    r = Config.from_dict({"run": {"warmup_seconds": 1, "measure_seconds": 3}}).resolved
    assert (r.warmup_seconds, r.measure_seconds, r.end_time) == (1.0, 3.0, 4.0)


def test_walls_and_periodic_have_no_piston() -> None:
    run = {"warmup_seconds": 0.1, "measure_seconds": 1.0, "sample_interval": 0.01}
    for z in ("walls", "periodic"):
        cfg = Config.from_dict({"boundary": {"z": z, "height": 0.05}, "run": run})
        assert not cfg.resolved.has_piston
        assert cfg.engine_config()["amplitude"] == 0.0
        assert cfg.engine_config()["phase_bins"] == 0
        assert cfg.to_dict()["piston"]["amplitude"] == 0.0
    # An explicit zero amplitude is accepted (it is what to_toml writes).
    Config.from_dict({"boundary": {"z": "walls"}, "piston": {"amplitude": 0.0}, "run": run})


def test_static_floor_needs_seconds() -> None:
    # Every problem of a box without a piston at once (tests/test_no_piston_problems.py).
    err = error_for({"piston.amplitude": 0.0})
    assert err.keys == ["run.warmup_seconds", "run.measure_seconds", "run.sample_interval"]
    err = error_for({"piston.amplitude": 0.0, "run.warmup_periods": 3})
    assert err.keys == ["run.warmup_periods", "run.measure_seconds", "run.sample_interval"]
    err = error_for({"piston.amplitude": 0.0, "run.warmup_seconds": 1,
                     "run.measure_seconds": 1})
    assert err.keys == ["run.sample_interval"]
    cfg = Config.default().with_overrides({"piston.amplitude": 0.0, "run.warmup_seconds": 1,
                                           "run.measure_seconds": 1,
                                           "run.sample_interval": 0.01})
    assert cfg.resolved.period is None


# ----- snapshots --------------------------------------------------------------------------


def test_snapshots_at_the_pistons_lowest_points() -> None:
    cfg = Config.default().with_overrides({"output.snapshots": 4})
    times = cfg.resolved.snapshot_times
    assert len(times) == 4
    period = cfg.resolved.period
    for t in times:
        assert t / period == pytest.approx(round(t / period), abs=1e-9)
        assert cfg.resolved.warmup_seconds <= t <= cfg.resolved.end_time
    assert times[0] == pytest.approx(2.5) and times[-1] == pytest.approx(12.5)
    assert list(times) == sorted(set(times))


def test_one_snapshot_is_the_last_lowest_point() -> None:
    cfg = Config.default().with_overrides({"output.snapshots": 1, "run.measure_periods": 10.5})
    assert cfg.resolved.snapshot_times == (pytest.approx(3.0),)


@given(k=st.integers(1, 40), warm=st.floats(0, 20), measure=st.floats(0.5, 60))
@settings(max_examples=60, deadline=None)
def test_snapshots_are_distinct_lowest_points_in_the_window(k: int, warm: float,
                                                            measure: float) -> None:
    base = Config.default().with_overrides({"run.warmup_periods": warm,
                                            "run.measure_periods": measure,
                                            "run.blocks": 2})
    try:
        cfg = base.with_overrides({"output.snapshots": k})
    except vb.ConfigError as exc:
        assert exc.keys == ["output.snapshots"]
        return
    r = cfg.resolved
    periods = [t * 20.0 for t in r.snapshot_times]
    assert len(periods) == k
    assert all(abs(p - round(p)) < 1e-6 for p in periods)
    assert len({round(p) for p in periods}) == k
    assert all(r.warmup_seconds - 1e-12 <= t <= r.end_time + 1e-12 for t in r.snapshot_times)


def test_periodic_box_is_at_least_three_diameters_high() -> None:
    run = {"warmup_seconds": 0.1, "measure_seconds": 1.0, "sample_interval": 0.01}
    with pytest.raises(vb.ConfigError) as info:
        Config.from_dict({"boundary": {"z": "periodic", "height": 0.005}, "run": run})
    assert info.value.keys == ["boundary.height"] and "3 diameters" in str(info.value)


def test_snapshots_without_piston_span_the_measurement() -> None:
    cfg = Config.from_dict({"boundary": {"z": "periodic", "height": 0.05},
                            "system": {"gravity": 0.0},
                            "run": {"warmup_seconds": 1, "measure_seconds": 2,
                                    "sample_interval": 0.01},
                            "output": {"snapshots": 3}})
    assert cfg.resolved.snapshot_times == (1.0, 2.0, 3.0)


def test_too_many_snapshots() -> None:
    err = error_for({"output.snapshots": 1000})
    assert err.keys == ["output.snapshots"]
    assert "201" in str(err)


# ----- round trips and overrides ----------------------------------------------------------


def roundtrip(cfg: Config) -> Config:
    return Config.from_toml_str(cfg.to_toml())


def test_default_round_trips_through_toml() -> None:
    cfg = Config.default()
    again = roundtrip(cfg)
    assert again.to_dict() == cfg.to_dict()
    assert again.engine_config() == cfg.engine_config()
    assert again.to_toml() == cfg.to_toml()


def test_resolved_toml_is_complete() -> None:
    data = tomllib.loads(Config.default().to_toml())
    assert data["vibrobox_version"] == vb.__version__
    assert data["seed"] == 1 and data["version"] == 1
    assert set(data["system"]) == {"layers", "diameter", "mass", "width", "gravity"}
    assert set(data["boundary"]) == {"z", "lid_gap"}
    assert set(data["run"]) == {"warmup_periods", "measure_periods", "samples_per_period",
                                "blocks", "watchdog_events", "watchdog_seconds"}
    assert set(data["collisions"]) == {"law", "r0", "v0", "restitution",
                                       "tangential_restitution", "contact_time"}
    assert set(data["output"]) == {"snapshots", "snapshot_format", "profile_bins"}


def test_resolved_toml_keeps_the_key_in_use() -> None:
    cfg = Config.from_dict({"system": {"particles": 120}, "boundary": {"height": 0.03},
                            "run": {"warmup_seconds": 1.0, "measure_seconds": 2.0,
                                    "sample_interval": 0.002},
                            "collisions": {"piston": {"restitution": 0.5}}})
    data = tomllib.loads(cfg.to_toml())
    assert data["system"]["particles"] == 120 and "layers" not in data["system"]
    assert data["boundary"] == {"z": "piston-lid", "height": 0.03}
    assert data["run"]["warmup_seconds"] == 1.0 and "warmup_periods" not in data["run"]
    assert data["collisions"]["piston"] == {"restitution": 0.5}
    assert "lid" not in data["collisions"]
    assert roundtrip(cfg).engine_config() == cfg.engine_config()


override_values = st.fixed_dictionaries({}, optional={
    "seed": st.integers(0, 2**64 - 1),
    "system.layers": st.floats(0.05, 6),
    "system.diameter": st.sampled_from([0.001, 0.002, 0.003]),
    "system.gravity": st.floats(-20, 20),
    "boundary.lid_gap": st.floats(0.005, 0.05),
    "piston.amplitude": st.floats(0.001, 0.03),
    "piston.frequency": st.floats(5, 50),
    "collisions.law": st.sampled_from(["mcnamara-falcon", "constant"]),
    "collisions.r0": st.floats(0.1, 1.0),
    "collisions.restitution": st.floats(0.1, 1.0),
    "collisions.tangential_restitution": st.floats(-1, 1),
    "collisions.contact_time": st.floats(0, 1e-3),
    "collisions.lid.law": st.sampled_from(["mcnamara-falcon", "constant"]),
    "run.warmup_periods": st.floats(0, 100),
    "run.measure_periods": st.floats(1, 100),
    "run.samples_per_period": st.integers(1, 64),
    "output.snapshots": st.integers(0, 3),
})


@given(overrides=override_values)
@settings(max_examples=150, deadline=None)
def test_any_valid_config_round_trips(overrides: dict) -> None:
    try:
        cfg = Config.default().with_overrides(overrides)
    except vb.ConfigError:
        return  # some combinations are invalid (e.g. too few samples for the blocks)
    again = roundtrip(cfg)
    assert again.to_dict() == cfg.to_dict()
    assert again.engine_config() == cfg.engine_config()


def test_overrides_return_a_new_config() -> None:
    base = Config.default()
    cfg = base.with_overrides({"system.layers": 3, "piston.frequency": 30})
    assert cfg.resolved.particles == 300 and cfg.piston.frequency == 30.0
    assert base.resolved.particles == 200 and base.piston.frequency == 20.0


def test_override_of_an_exclusive_key_drops_its_partner() -> None:
    base = Config.from_dict({"system": {"layers": 3}, "run": {"measure_periods": 10}})
    cfg = base.with_overrides({"system.particles": 50, "run.measure_seconds": 1.0})
    assert cfg.resolved.particles == 50
    assert cfg.resolved.measure_seconds == 1.0
    back = cfg.with_overrides({"system.layers": 1})
    assert back.resolved.particles == 100


def test_override_of_a_whole_table() -> None:
    cfg = Config.default().with_overrides({"collisions.piston": {"law": "constant",
                                                                 "restitution": 0.6}})
    assert cfg.resolved.piston_law == {"law": "constant", "restitution": 0.6}


def test_numpy_values_are_accepted() -> None:
    np = pytest.importorskip("numpy")
    cfg = Config.default().with_overrides({"system.particles": np.int64(40),
                                           "piston.frequency": np.float64(25.0)})
    assert cfg.resolved.particles == 40


def test_from_toml_reads_a_file(tmp_path) -> None:
    path = tmp_path / "c.toml"
    path.write_text("seed = 7\n[system]\nlayers = 1\n")
    cfg = Config.from_toml(path)
    assert cfg.seed == 7 and cfg.resolved.particles == 100


def test_configs_are_immutable() -> None:
    cfg = Config.default()
    with pytest.raises(ValueError):  # pydantic's frozen-instance error
        cfg.seed = 3  # type: ignore[misc]


# ----- errors name their key --------------------------------------------------------------


@pytest.mark.parametrize("overrides, key, text", [
    ({"system.diameter": -0.002}, "system.diameter", "system.diameter = -0.002: must be > 0"),
    ({"system.mass": 0}, "system.mass", "must be > 0"),
    ({"system.width": -1.0}, "system.width", "must be > 0"),
    ({"system.width": 0.005}, "system.width", "3 diameters"),
    ({"system.layers": 0.0}, "system.layers", "must be > 0"),
    ({"system.layers": 0.001}, "system.layers", "at least 1"),
    ({"system.particles": 0}, "system.particles", "must be an integer in [1, "),
    ({"system.particles": 2.5}, "system.particles", "must be an integer"),
    ({"system.gravity": "down"}, "system.gravity", "must be a number"),
    ({"system.gravity": math.inf}, "system.gravity", "finite"),
    ({"collisions.r0": 1.2}, "collisions.r0", "collisions.r0 = 1.2: must be in (0, 1]"),
    ({"collisions.r0": 0.0}, "collisions.r0", "in (0, 1]"),
    ({"collisions.restitution": 1.01}, "collisions.restitution", "in (0, 1]"),
    ({"collisions.v0": 0}, "collisions.v0", "> 0"),
    ({"collisions.tangential_restitution": -1.5}, "collisions.tangential_restitution",
     "in [-1, 1]"),
    ({"collisions.contact_time": -1e-6}, "collisions.contact_time", ">= 0"),
    ({"collisions.law": "hertz"}, "collisions.law", "'mcnamara-falcon' or 'constant'"),
    ({"collisions.piston.r0": 2.0}, "collisions.piston.r0", "in (0, 1]"),
    ({"collisions.lid.law": "x"}, "collisions.lid.law", "must be one of"),
    ({"boundary.z": "box"}, "boundary.z", "'piston-lid', 'walls', 'periodic' or 'piston'"),
    ({"boundary.lid_gap": -0.003}, "boundary.lid_gap", "at least one diameter"),
    ({"boundary.height": 0.001}, "boundary.height", "at least one diameter"),
    ({"boundary.height": 0.0}, "boundary.height", "> 0"),
    ({"piston.amplitude": -0.01}, "piston.amplitude", ">= 0"),
    ({"piston.frequency": 0.0}, "piston.frequency", "must be > 0 when piston.amplitude > 0"),
    ({"piston.waveform": "square"}, "piston.waveform", "'sine'"),
    ({"initial.speed": -1.0}, "initial.speed", ">= 0"),
    ({"run.warmup_periods": -1.0}, "run.warmup_periods", ">= 0"),
    ({"run.measure_periods": 0.0}, "run.measure_periods", "> 0"),
    ({"run.measure_seconds": 0.0}, "run.measure_seconds", "> 0"),
    ({"run.samples_per_period": 0}, "run.samples_per_period", "in [1, 10000]"),
    ({"run.sample_interval": -0.1}, "run.sample_interval", "> 0"),
    ({"run.blocks": 1}, "run.blocks", "in [2, 10000]"),
    ({"run.blocks": 100, "run.measure_periods": 1}, "run.blocks", "only 32 samples"),
    ({"run.watchdog_events": 999}, "run.watchdog_events", ">= 1000"),
    ({"run.samples_per_period": 20000}, "run.samples_per_period", "in [1, 10000]"),
    ({"run.sample_interval": 1e-9}, "run.sample_interval", "more than 5e+08 samples"),
    ({"system.particles": 10**9}, "system.particles", "in [1, 200000000]"),
    ({"output.profile_bins": 10**6}, "output.profile_bins", "in [1, 100000]"),
    ({"run.watchdog_seconds": 0.0}, "run.watchdog_seconds", "> 0"),
    ({"output.snapshots": -1}, "output.snapshots", ">= 0"),
    ({"output.profile_bins": 0}, "output.profile_bins", "in [1, 100000]"),
    ({"version": 2}, "version", "must be 1"),
    ({"seed": -1}, "seed", "in [0, "),
    ({"seed": True}, "seed", "must be an integer"),
])
def test_invalid_values_name_their_key(overrides: dict, key: str, text: str) -> None:
    err = error_for(overrides)
    assert isinstance(err, ValueError)
    assert err.keys == [key]
    assert str(err).startswith(key)
    assert text in str(err)


def test_layers_that_do_not_fit() -> None:
    err = error_for({"system.layers": 20, "boundary.height": 0.005})
    assert err.keys == ["system.layers"]
    assert f"must be < {MAX_AREA_FRACTION}" in str(err)
    err = error_for({"system.particles": 3000, "boundary.height": 0.005})
    assert err.keys == ["system.particles"]


def test_unknown_key_lists_the_allowed_ones() -> None:
    err = error_for({"system.diamter": 0.002})
    assert str(err) == ("unknown key 'system.diamter' (allowed: layers, particles, diameter, "
                        "mass, width, gravity, dimensions, depth)")
    with pytest.raises(vb.ConfigError, match="unknown key 'system.diamter'"):
        Config.from_toml_str("[system]\ndiamter = 0.002\n")
    with pytest.raises(vb.ConfigError, match="unknown key 'sytem'"):
        Config.from_toml_str("[sytem]\nlayers = 1\n")
    with pytest.raises(vb.ConfigError, match="unknown key 'collisions.piston.rr'"):
        Config.from_toml_str("[collisions.piston]\nrr = 1\n")


def test_unknown_dotted_override_keys() -> None:
    assert error_for({"system.layers.x": 1}).keys == ["system.layers.x"]
    assert "unknown key 'nosuch'" in str(error_for({"nosuch.key": 1}))
    assert "unknown key 'run.foo'" in str(error_for({"run.foo": 1}))
    with pytest.raises(vb.ConfigError):
        Config.default().with_overrides({"": 1})


def test_exclusive_pairs_refuse_both() -> None:
    for table, first, second, v1, v2 in [
        ("system", "layers", "particles", 2.0, 200),
        ("boundary", "lid_gap", "height", 0.015, 0.02),
        ("run", "warmup_periods", "warmup_seconds", 5.0, 1.0),
        ("run", "measure_periods", "measure_seconds", 5.0, 1.0),
        ("run", "samples_per_period", "sample_interval", 8, 0.01),
    ]:
        with pytest.raises(vb.ConfigError) as info:
            Config.from_dict({table: {first: v1, second: v2}})
        assert info.value.keys == [f"{table}.{second}"]
        assert "not both" in str(info.value)


def test_nonzero_amplitude_without_piston() -> None:
    with pytest.raises(vb.ConfigError) as info:
        Config.from_dict({"boundary": {"z": "walls"}, "piston": {"amplitude": 0.01},
                          "run": {"warmup_seconds": 1, "measure_seconds": 1,
                                  "sample_interval": 0.1}})
    assert info.value.keys == ["piston.amplitude"]


def test_several_problems_are_all_reported() -> None:
    with pytest.raises(vb.ConfigError) as info:
        Config.from_dict({"system": {"diameter": -1, "mass": -1}, "collisions": {"r0": 3}})
    assert sorted(info.value.keys) == ["collisions.r0", "system.diameter", "system.mass"]
    assert len(str(info.value).splitlines()) == 3


def test_a_table_given_as_a_value() -> None:
    with pytest.raises(vb.ConfigError, match=r"^system = 3: must be a table$"):
        Config.from_dict({"system": 3})


def test_bad_toml_and_missing_files(tmp_path) -> None:
    with pytest.raises(vb.ConfigError, match="not valid TOML"):
        Config.from_toml_str("[system\nlayers = 1\n")
    with pytest.raises(vb.ConfigError, match="cannot read config file"):
        Config.from_toml(tmp_path / "missing.toml")


def test_no_pydantic_error_escapes() -> None:
    import pydantic

    for bad in ({"system": {"layers": [1, 2]}}, {"run": "x"}, {"output": {"snapshots": "4"}},
                {"collisions": {"piston": 3}}):
        try:
            Config.from_dict(bad)
        except vb.ConfigError as exc:
            assert not isinstance(exc, pydantic.ValidationError)
            assert exc.__cause__ is None and exc.__suppress_context__
        else:  # pragma: no cover
            pytest.fail(f"{bad} was accepted")
