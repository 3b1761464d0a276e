"""Mixtures (engine v2): ``[[species]]`` through the config, the engine JSON, the resolved
config, real runs of the engine, the per-species outputs (summary, profiles), the snapshots as
OVITO and VTK's own reader see them, and the movie (docs/config.md, ``[[species]]``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from support import requires_core, run_cli

import vibrobox as vb
from vibrobox.config import Config

ROOT = Path(__file__).resolve().parents[1]

#: A small bed: one intruder of 3 d under 60 small disks, 4 + 10 periods.
MIXTURE: dict[str, Any] = {
    "system": {"width": 0.04},
    "species": [{"name": "intruder", "particles": 1, "diameter": 0.006, "mass": 9e-5},
                {"name": "bed", "particles": 60, "diameter": 0.002, "mass": 3e-5}],
    "run": {"warmup_periods": 4, "measure_periods": 10},
    "output": {"snapshots": 2},
}


def test_species_go_to_the_engine_in_place_of_one_diameter_and_mass() -> None:
    cfg = Config.from_dict(MIXTURE)
    e = cfg.engine_config()
    assert e["particles"] == 61
    assert "diameter" not in e and "mass" not in e
    assert e["species"] == MIXTURE["species"]
    r = cfg.resolved
    # h0 = Σ N d² / L (2D): the height the species fill as layers of their own.
    assert r.rest_height == pytest.approx((0.006**2 + 60 * 0.002**2) / 0.04)
    assert r.layers == pytest.approx((0.006 + 60 * 0.002) / 0.04)
    assert r.area_fraction == pytest.approx(
        np.pi / 4 * (0.006**2 + 60 * 0.002**2) / (0.04 * (r.height + r.amplitude)))
    assert r.particle_diameters(0.0) == [0.006] + [0.002] * 60
    assert r.particle_species() == [0] + [1] * 60


def test_the_resolved_config_round_trips_and_names_species_by_default() -> None:
    data = json.loads(json.dumps(MIXTURE))
    del data["species"][1]["name"]
    cfg = Config.from_dict(data)
    d = cfg.to_dict()
    assert [sp["name"] for sp in d["species"]] == ["intruder", "species2"]
    assert "particles" not in d["system"] and "diameter" not in d["system"]
    again = Config.from_toml_str(cfg.to_toml())
    assert again.engine_config() == cfg.engine_config()


@pytest.mark.parametrize(("change", "key"), [
    ({"system": {"width": 0.04, "diameter": 0.002}}, "system.diameter"),
    ({"system": {"width": 0.04, "layers": 2.0}}, "system.layers"),
    ({"system": {"width": 0.04, "particles": 10}}, "system.particles"),
    ({"system": {"width": 0.015}}, "system.width"),
])
def test_bad_mixtures_are_refused_by_key(change: dict[str, Any], key: str) -> None:
    with pytest.raises(vb.ConfigError) as info:
        Config.from_dict({**MIXTURE, **change})
    assert key in [k for k, _ in info.value.problems], info.value.problems


@pytest.mark.parametrize(("index", "field", "value", "key", "allowed"), [
    (0, "diameter", -0.001, "species.0.diameter", "> 0"),
    (1, "mass", 0.0, "species.1.mass", "> 0"),
    (1, "particles", 0, "species.1.particles", "in [1, "),
    (1, "name", "intruder", "species.1.name", "a name of its own"),
    (1, "name", "two words", "species.1.name", "without spaces"),
    (0, "diameter", 0.05, "species", "at most 20 times"),
])
def test_bad_species_are_refused_by_key(index: int, field: str, value: Any, key: str,
                                        allowed: str) -> None:
    data = json.loads(json.dumps(MIXTURE))
    data["species"][index][field] = value
    if key == "species":
        data["system"]["width"] = 0.2
    with pytest.raises(vb.ConfigError) as info:
        Config.from_dict(data)
    problems = dict(info.value.problems)
    assert key in problems, info.value.problems
    assert allowed in problems[key], problems[key]


def test_an_unknown_species_key_lists_the_allowed_ones() -> None:
    data = json.loads(json.dumps(MIXTURE))
    data["species"][0]["radius"] = 0.003
    with pytest.raises(vb.ConfigError) as info:
        Config.from_dict(data)
    message = str(info.value)
    assert "species.0.radius" in message and "diameter" in message, message


@requires_core
def test_a_mixture_has_coarse_grained_fields() -> None:
    # The fields of a mixture weigh each particle by its mass (docs/config.md); their densities
    # add up to the particles inside the range (1e-9).
    cfg = Config.from_dict({**MIXTURE, "output": {"fields": [4, 6]}})
    result = vb.Simulation(cfg).run()
    fields = result.fields
    assert fields is not None
    r = cfg.resolved
    volume = cfg.system.width / 4 * (r.height + r.amplitude) / 6
    assert (fields["density"] * volume).sum() == pytest.approx(61, rel=1e-9)
    assert np.isfinite(fields["temperature"][fields["density"] > 0]).all()


@requires_core
def test_a_mixture_runs_and_reports_each_species() -> None:
    cfg = Config.from_dict(MIXTURE)
    result = vb.Simulation(cfg).run()
    s = result.summary
    for name in ("intruder", "bed"):
        z, err = s[f"mean_height.{name}"], s[f"mean_height.{name}_err"]
        assert -cfg.resolved.amplitude < z < cfg.resolved.height and err > 0, (name, z, err)
    # Momentum balance of the mixture's weight: P_piston − P_lid = Σ N m g / L (SPEC §3), here
    # within 4σ + 2 % over a short run.
    weight = (9e-5 + 60 * 3e-5) * 9.8 / 0.04
    dp = s["piston_pressure"] - s["lid_pressure"]
    err = np.hypot(s["piston_pressure_err"], s["lid_pressure_err"])
    assert abs(dp - weight) < 4 * err + 0.02 * weight, (dp, err, weight)
    p = result.profiles
    assert list(dict.fromkeys(p["species"])) == ["all", "intruder", "bed"]
    by = {name: g.reset_index(drop=True) for name, g in p.groupby("species")}
    # The species' profiles add up to the whole (NaN-free densities; 1e-9 relative).
    np.testing.assert_allclose(by["intruder"]["density"] + by["bed"]["density"],
                               by["all"]["density"], rtol=1e-9, atol=1e-9)
    bin_h = float(np.diff(by["all"]["z"]).mean())
    cross = cfg.system.width * bin_h
    # Each species' profile integrates to its number of particles (those inside the range).
    assert (by["intruder"]["density"].sum() * cross) == pytest.approx(1.0, rel=1e-6)
    assert (by["bed"]["density"].sum() * cross) == pytest.approx(60.0, rel=1e-6)


@requires_core
def test_mixture_snapshots_carry_each_radius_and_species_in_ovito_and_vtk(tmp_path: Path
                                                                         ) -> None:
    ovito_io = pytest.importorskip("ovito.io")
    from test_vtk import vtk_array, vtk_read
    from vibrobox.io.vtk import read_pvd

    out = tmp_path / "run"
    (tmp_path / "mix.toml").write_text(Config.from_dict(MIXTURE).to_toml())
    proc = run_cli("run", str(tmp_path / "mix.toml"), "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr + proc.stdout
    radius = np.array([0.003] + [0.001] * 60)
    species = np.array([0] + [1] * 60)
    entries = read_pvd(out / "snapshots.pvd")
    assert len(entries) == 2
    for entry in entries:
        data = vtk_read(out / entry.file)
        np.testing.assert_array_equal(vtk_array(data, "point", "radius"), radius)
        np.testing.assert_array_equal(vtk_array(data, "point", "species"), species)
    pipeline = ovito_io.import_file(str(out / "snapshots.pvd"))
    frame = pipeline.compute(1)
    np.testing.assert_array_equal(frame.particles["Radius"], radius.astype(np.float32))
    kinds = frame.particles["species"]
    np.testing.assert_array_equal(np.asarray(kinds), species)
    profiles = pd.read_parquet(out / "profiles.parquet")
    assert set(profiles["species"]) == {"all", "intruder", "bed"}
    # The movie draws each particle to its own size, coloured by species.
    proc = run_cli("movie", str(out), "--frame", "1", "--color", "species")
    assert proc.returncode == 0, proc.stderr + proc.stdout
    from PIL import Image

    picture = np.asarray(Image.open(out / "frame.png").convert("RGB")).reshape(-1, 3)
    colours = {tuple(c) for c in picture[::7]}
    assert (0x3a, 0x6e, 0xa5) in colours and (0xd1, 0x49, 0x5b) in colours, "both species shown"


def test_the_brazil_nut_example_is_a_mixture() -> None:
    cfg = Config.from_toml(ROOT / "examples" / "brazil_nut.toml")
    assert [sp["name"] for sp in cfg.resolved.species] == ["intruder", "bed"]
    assert cfg.resolved.species[0]["diameter"] == 3 * cfg.resolved.species[1]["diameter"]


def test_an_override_names_a_species_by_its_index() -> None:
    cfg = Config.from_dict(MIXTURE).with_overrides({"species.0.mass": 1e-4})
    assert cfg.resolved.species[0]["mass"] == 1e-4
    assert cfg.resolved.species[1] == MIXTURE["species"][1]
    for key, words in (("species.2.mass", "has 2 entries"), ("species.mass", "an entry's index"),
                       ("species.0.radius", "allowed: name, particles, diameter, mass")):
        with pytest.raises(vb.ConfigError, match=words):
            Config.from_dict(MIXTURE).with_overrides({key: 1.0})


@requires_core
def test_a_sweep_over_a_species_key_tabulates_every_species(tmp_path: Path) -> None:
    from vibrobox.sweep import SweepSpec, run_sweep

    spec = SweepSpec.from_dict({"base": MIXTURE, "grid": {"species.0.mass": [3e-5, 9e-5]}})
    report, table = run_sweep(spec, tmp_path / "sweep", executor="inline")
    assert report.done == 2
    assert list(table["species.0.mass"]) == [3e-5, 9e-5]
    assert list(table["species.1.name"]) == ["bed", "bed"]
    assert table["system.diameter"].isna().all()
    assert table["mean_height.intruder"].notna().all()
    cols = list(table.columns)
    order = [cols.index(c) for c in ("species.0.name", "species.0.mass", "species.1.name")]
    assert order == sorted(order)
