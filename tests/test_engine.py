"""The compiled engine behind the facade: the contract, determinism, and quick physics checks.

The physics checks here are the quick tier; longer validation runs are marked slow
(``pytest --runslow``).
"""

from __future__ import annotations

import numpy as np
import pytest
from support import requires_core

import vibrobox as vb

pytestmark = requires_core


def small_bed(**overrides) -> vb.Config:
    base = vb.Config.from_dict({
        "system": {"layers": 1.0},
        "run": {"warmup_periods": 5, "measure_periods": 10, "samples_per_period": 16,
                "blocks": 5},
        "output": {"snapshots": 3, "profile_bins": 20},
    })
    return base.with_overrides(overrides) if overrides else base


def elastic_gas(**overrides) -> vb.Config:
    base = vb.Config.from_dict({
        "system": {"particles": 200, "width": 0.05, "gravity": 0.0},
        "boundary": {"z": "periodic", "height": 0.05},
        "collisions": {"law": "constant", "restitution": 1.0, "contact_time": 0.0},
        "initial": {"speed": 0.5},
        "run": {"warmup_seconds": 0.02, "measure_seconds": 0.1, "sample_interval": 0.001},
    })
    return base.with_overrides(overrides) if overrides else base


def test_result_follows_the_contract() -> None:
    cfg = small_bed()
    sim = vb.Simulation(cfg)
    assert sim.time == 0.0
    assert sim.end_time == pytest.approx(cfg.resolved.end_time)
    result = sim.run()
    assert not result.partial
    assert sim.time == pytest.approx(sim.end_time)
    sim.check()

    s = result.summary
    for key in ("lid_pressure", "lid_collision_rate", "lid_impulse", "piston_pressure",
                "piston_collision_rate", "piston_impulse", "temperature",
                "rotational_temperature", "power_injected", "power_dissipated"):
        assert key in s and f"{key}_err" in s
    assert s["particles"] == 100
    assert s["measured_seconds"] == pytest.approx(cfg.resolved.measure_seconds)
    assert s["simulated_seconds"] == pytest.approx(cfg.resolved.end_time)
    assert s["collisions"] > 0 and s["wall_seconds"] > 0

    ts = result.timeseries
    assert list(ts.columns) == ["time", "piston_phase", "piston_z", "kinetic_energy",
                                "rotational_energy", "potential_energy", "pair_collisions",
                                "lid_momentum", "piston_momentum", "measuring"]
    assert ts["measuring"].dtype == bool
    measuring = ts[ts["measuring"]]
    assert len(measuring) >= 10 * 16
    assert (np.diff(ts["time"]) > 0).all()
    assert (ts["piston_z"] >= -0.025 - 1e-12).all() and (ts["piston_z"] <= 1e-12).all()

    assert len(result.profiles) == 20
    assert len(result.profiles_phase) == 16 * 20
    # The time-averaged density integrates to N over the box: sum(density * dz) * L = N.
    dz = np.diff(result.profiles["z"]).mean()
    total = result.profiles["density"].sum() * dz * cfg.system.width
    assert total == pytest.approx(100, rel=0.02)

    assert [snap["time"] for snap in result.snapshots] == pytest.approx(
        list(cfg.resolved.snapshot_times))
    for snap in result.snapshots:
        assert snap["x"].shape == (100,)
        # At the piston's lowest point the piston is at -A.
        assert snap["piston_z"] == pytest.approx(-0.025, abs=1e-9)
        r = cfg.system.diameter / 2
        assert (snap["z"] >= snap["piston_z"] + r - 1e-9).all()
        assert (snap["z"] <= cfg.resolved.height - r + 1e-9).all()
        assert ((snap["x"] >= 0) & (snap["x"] <= cfg.system.width)).all()

    snap = sim.snapshot()
    assert snap["time"] == pytest.approx(sim.end_time)
    assert sim.memory_bytes() > 0
    counters = sim.counters()
    assert counters["collisions"] == counters["pair_collisions"] + counters[
        "piston_collisions"] + counters["lid_collisions"]


def test_same_seed_same_results_other_seed_other_results() -> None:
    cfg = small_bed(**{"output.snapshots": 0})
    a = vb.Simulation(cfg).run()
    b = vb.Simulation(cfg).run()
    np.testing.assert_array_equal(a.timeseries["kinetic_energy"], b.timeseries["kinetic_energy"])
    for key in ("lid_pressure", "collisions", "events"):
        assert a.summary[key] == b.summary[key]
    c = vb.Simulation(cfg.with_overrides({"seed": 2})).run()
    assert not np.array_equal(a.timeseries["kinetic_energy"], c.timeseries["kinetic_energy"])


def test_elastic_gas_conserves_energy() -> None:
    cfg = elastic_gas()
    result = vb.Simulation(cfg).run()
    energy = result.timeseries["kinetic_energy"].to_numpy()
    expected = 200 * 0.5 * cfg.system.mass * 0.5**2
    np.testing.assert_allclose(energy, expected, rtol=1e-9)
    assert result.summary["temperature"] == pytest.approx(expected / 200, rel=1e-9)
    assert result.summary["collisions"] > 1000
    assert result.summary["tc_elastic_collisions"] == 0


def test_ctrl_c_gives_a_partial_result_that_can_be_resumed() -> None:
    cfg = small_bed(**{"output.snapshots": 0})
    sim = vb.Simulation(cfg)
    calls = []

    def interrupt(t: float, end: float, rate: float) -> None:
        calls.append(t)
        if len(calls) == 1:
            raise KeyboardInterrupt

    sim._chunk_events = 2000  # several chunks even on a fast machine
    result = sim.run(progress=interrupt)
    assert result.partial and result.summary["partial"] is True
    assert 0 < sim.time < sim.end_time
    sim.check()
    rest = sim.run()
    assert not rest.partial and sim.time == pytest.approx(sim.end_time)


def test_engine_config_errors_become_vibrobox_config_errors() -> None:
    from vibrobox import _core
    from vibrobox.simulation import _engine_errors

    engine = vb.Config.default().engine_config()
    engine["height"] = 0.001
    import json

    with pytest.raises(vb.ConfigError, match="boundary.height") as info:
        with _engine_errors(_core):
            _core.Engine(json.dumps(engine))
    assert info.value.keys == ["boundary.height"]


def test_no_piston_static_floor_runs() -> None:
    cfg = small_bed(**{"piston.amplitude": 0.0, "run.warmup_seconds": 0.05,
                       "run.measure_seconds": 0.1, "run.sample_interval": 0.005,
                       "output.snapshots": 2})
    result = vb.Simulation(cfg).run()
    assert len(result.snapshots) == 2
    assert result.profiles_phase.empty

