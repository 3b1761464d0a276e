"""The config keys of engine v2 (issue 8): system.dimensions, system.depth, piston.waveform.

Resolution in 3D (docs/config.md): n = N d^2 / (L_x L_y), h0 = N d^3 / (L_x L_y) = n d,
L_y = width unless system.depth is given, the volume fraction N (pi/6) d^3 / (L_x L_y (h + A))
below the bound; the sine piston z_p = -(A/2)(1 + cos 2 pi f t) has V = pi A f and peak
acceleration (A/2)(2 pi f)^2. The engine JSON of every 2D two-parabola config is what it was
before these keys existed: checked against the recorded 2D traces' configs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

import vibrobox as vb
from vibrobox import _core
from vibrobox.config import Config
from vibrobox.config.engine_keys import engine_config_error, user_key
from vibrobox.config.features import FEATURES, engine_features, features_used, require_features
from vibrobox.config.limits import MAX_VOLUME_FRACTION

ROOT = Path(__file__).resolve().parents[1]
TRACES = ROOT / "crates" / "vibrobox-core" / "tests" / "data" / "traces"

BED_3D = {"system": {"dimensions": 3, "width": 0.02, "depth": 0.03, "layers": 2.0},
          "run": {"warmup_periods": 1, "measure_periods": 2}}


def error_for(data: dict[str, Any]) -> vb.ConfigError:
    with pytest.raises(vb.ConfigError) as info:
        Config.from_dict(data)
    return info.value


def keys_of(err: vb.ConfigError) -> list[str]:
    return [key for key, _ in err.problems]


# ----- resolution in 3D ------------------------------------------------------------------------


def test_layers_give_n_d2_over_area_spheres() -> None:
    r = Config.from_dict(BED_3D).resolved
    assert r.dimensions == 3 and r.depth == 0.03
    # N = n L_x L_y / d^2 = 2 * 0.02 * 0.03 / 0.002^2 = 300
    assert r.particles == 300
    assert r.layers == 2.0
    assert r.rest_height == pytest.approx(300 * 0.002**3 / (0.02 * 0.03), rel=1e-12)
    assert r.rest_height == pytest.approx(2 * 0.002, rel=1e-12)
    assert r.height == pytest.approx(r.rest_height + 0.015, rel=1e-12)


def test_particles_give_layers_in_3d() -> None:
    cfg = Config.from_dict({"system": {"dimensions": 3, "width": 0.02, "particles": 150}})
    r = cfg.resolved
    assert r.layers == pytest.approx(150 * 0.002**2 / (0.02 * 0.02), rel=1e-12)  # 1.5
    assert r.rest_height == pytest.approx(150 * 0.002**3 / 0.02**2, rel=1e-12)


def test_depth_defaults_to_the_width() -> None:
    cfg = Config.from_dict({"system": {"dimensions": 3, "width": 0.025}})
    assert cfg.resolved.depth == 0.025
    assert cfg.to_dict()["system"]["depth"] == 0.025
    assert cfg.engine_config()["depth"] == 0.025


def test_volume_fraction_is_of_spheres_between_piston_bottom_and_lid() -> None:
    r = Config.from_dict(BED_3D).resolved
    expected = 300 * (math.pi / 6) * 0.002**3 / (0.02 * 0.03 * (r.height + 0.025))
    assert r.area_fraction == pytest.approx(expected, rel=1e-12)
    assert r.volume_fraction == r.area_fraction
    assert Config.default().resolved.volume_fraction is None


def test_a_3d_bed_too_dense_names_the_key_and_the_bound() -> None:
    err = error_for({"system": {"dimensions": 3, "width": 0.02, "particles": 2000},
                     "boundary": {"height": 0.01}})
    assert keys_of(err) == ["system.particles"]
    assert "volume fraction" in str(err) and f"< {MAX_VOLUME_FRACTION}" in str(err)


def test_a_full_lid_gap_bed_always_fits_in_3d() -> None:
    # n layers in a height n d: (pi/6) h0 / (h0 + gap + A) < pi/6, below the bound for any gap
    # of at least a few tenths of h0.
    Config.from_dict({"system": {"dimensions": 3, "width": 0.02, "layers": 8.0}})


@pytest.mark.parametrize(("data", "key", "text"), [
    ({"system": {"depth": 0.1}}, "system.depth", "a 2D box has no depth"),
    ({"system": {"dimensions": 4}}, "system.dimensions", "must be an integer in [2, 3]"),
    ({"system": {"dimensions": "3"}}, "system.dimensions", "must be an integer in [2, 3]"),
    ({"piston": {"waveform": "square"}}, "piston.waveform", "'two-parabola' or 'sine'"),
    ({"system": {"dimensions": 3, "depth": 0.004}}, "system.depth", ">= 3 diameters"),
    ({"system": {"dimensions": 3, "depth": -1.0}}, "system.depth", "> 0"),
    ({"system": {"dimensions": 3, "width": 0.02, "layers": 1e9}}, "system.layers",
     "spheres"),
])
def test_errors_name_their_key(data: dict[str, Any], key: str, text: str) -> None:
    err = error_for(data)
    assert keys_of(err) == [key]
    assert text in str(err)


def test_the_sine_piston_has_its_own_peak_speed_and_acceleration() -> None:
    a, f = 0.025, 20.0
    sine = Config.from_dict({"piston": {"waveform": "sine"}}).resolved
    two = Config.default().resolved
    assert sine.waveform == "sine"
    assert sine.piston_speed == pytest.approx(math.pi * a * f, rel=1e-15)
    assert sine.piston_acceleration == pytest.approx(0.5 * a * (2 * math.pi * f) ** 2, rel=1e-15)
    assert two.piston_speed == pytest.approx(4 * a * f, rel=1e-15)
    assert two.piston_acceleration == pytest.approx(16 * a * f * f, rel=1e-15)
    none = Config.from_dict({"piston": {"amplitude": 0.0}, "run": {"warmup_seconds": 0.1,
                             "measure_seconds": 0.1, "sample_interval": 0.001}}).resolved
    assert none.piston_speed == 0.0 and none.piston_acceleration == 0.0


# ----- the resolved config -------------------------------------------------------------------


@pytest.mark.parametrize("data", [
    BED_3D,
    {"system": {"dimensions": 3, "width": 0.02, "particles": 120}},
    {"piston": {"waveform": "sine"}},
    {**BED_3D, "piston": {"waveform": "sine", "frequency": 25.0}},
], ids=["3d-layers", "3d-particles", "sine", "3d-sine"])
def test_the_resolved_toml_round_trips(data: dict[str, Any]) -> None:
    cfg = Config.from_dict(data)
    again = Config.from_toml_str(cfg.to_toml())
    assert again.to_dict() == cfg.to_dict()
    assert again.engine_json() == cfg.engine_json()
    assert again.resolved == cfg.resolved


def test_the_3d_comments_give_the_derived_numbers() -> None:
    cfg = Config.from_dict({**BED_3D, "piston": {"waveform": "sine"}})
    head = cfg.to_toml().split("\n\n")[0]
    assert "3D, N = 300 spheres in 0.02 m x 0.03 m" in head
    assert "n = N d^2 / (L_x L_y) = 2 layers" in head
    assert "h0 = N d^3 / (L_x L_y) = 0.004 m" in head
    assert "volume fraction" in head and "area fraction" not in head
    r = cfg.resolved
    gamma = r.piston_acceleration / 9.8
    assert f"sine piston: peak speed V = {r.piston_speed:.6g} m/s" in head
    assert f"Gamma = {gamma:.4g}" in head


def test_a_2d_resolved_config_is_unchanged() -> None:
    """dimensions and depth are written in 3D only, so a 2D resolved config (and the id of a
    sweep point) is what it was before they existed."""
    d = Config.default().to_dict()
    assert list(d["system"]) == ["layers", "diameter", "mass", "width", "gravity"]
    assert d["piston"] == {"amplitude": 0.025, "frequency": 20.0, "waveform": "two-parabola"}
    assert "V =" not in Config.default().to_toml()


# ----- the engine JSON -----------------------------------------------------------------------

#: The recorded 2D traces of examples/ and their run lengths (their README).
TRACED = ["paper_bed", "fig3_rv", "fig3_r07", "elastic_periodic"]
#: Fields the engine fills in by default that vibrobox never sends, with their default values.
ENGINE_DEFAULTS = {"neighbours": "cells", "dimensions": 2, "waveform": "two-parabola"}


@pytest.mark.parametrize("name", TRACED)
def test_the_2d_engine_json_is_the_traced_one(name: str) -> None:
    trace = json.loads((TRACES / f"example_{name}.json").read_text())
    cfg = Config.from_toml(ROOT / "examples" / f"{name}.toml")
    ours = cfg.engine_config()
    # The trace ran a shortened run; its snapshot times follow from that (record_trace.rs).
    ours.update(warmup_seconds=trace["warmup_seconds"], measure_seconds=trace["measure_seconds"],
                snapshot_times=trace["snapshot_times"])
    for key, default in ENGINE_DEFAULTS.items():
        if key in trace:
            assert trace.pop(key) == default
    assert list(ours) == list(trace)
    assert ours == trace
    assert cfg.engine_json() == json.dumps(cfg.engine_config())


def test_the_new_fields_are_sent_only_when_they_ask_for_something_new() -> None:
    two_d = Config.default().engine_config()
    assert not {"dimensions", "depth", "waveform"} & set(two_d)
    three = Config.from_dict(BED_3D).engine_config()
    assert list(three)[-2:] == ["dimensions", "depth"]
    assert (three["dimensions"], three["depth"]) == (3, 0.03)
    assert "waveform" not in three
    sine = Config.from_dict({"piston": {"waveform": "sine"}}).engine_config()
    assert sine["waveform"] == "sine" and "dimensions" not in sine
    assert features_used(two_d) == []
    assert features_used(three) == ["3d"]
    assert features_used({**three, **sine}) == ["3d", "sine"]


def test_engine_keys_name_the_new_user_keys() -> None:
    assert user_key("dimensions") == "system.dimensions"
    assert user_key("depth") == "system.depth"
    assert user_key("waveform") == "piston.waveform"


@pytest.mark.parametrize("feature", sorted(FEATURES))
def test_an_engine_without_a_feature_refuses_it_naming_the_key(feature: str) -> None:
    key = FEATURES[feature][0]
    uses = {"3d": BED_3D, "sine": {"piston": {"waveform": "sine"}},
            "walls": {"system": {"width": 0.04}, "boundary": {"x": "walls"}}}
    cfg = Config.from_dict(uses[feature])
    if feature in engine_features():
        require_features(cfg.engine_config())  # nothing to refuse
        return
    with pytest.raises(vb.ConfigError) as info:
        require_features(cfg.engine_config())
    assert keys_of(info.value) == [key]
    # The engine's own refusal, as the Simulation maps it, names the key too.
    with pytest.raises(_core.ConfigError) as raw:
        _core.Engine(cfg.engine_json())
    err = engine_config_error(raw.value)
    # An engine that does not know the field, or one that knows it and refuses the value.
    assert keys_of(err) == [key]
    with pytest.raises(vb.ConfigError, match=key.replace(".", r"\.")):
        vb.Simulation(cfg)


def test_the_sweep_table_gives_the_peaks_of_the_waveform_in_use() -> None:
    from vibrobox.sweep.table import parameters

    a, f, g = 0.025, 20.0, 9.8
    sine = parameters(Config.from_dict({"piston": {"waveform": "sine"}}))
    assert sine["piston_speed"] == pytest.approx(math.pi * a * f, rel=1e-15)
    assert sine["gamma"] == pytest.approx(0.5 * a * (2 * math.pi * f) ** 2 / g, rel=1e-15)
    two = parameters(Config.default())
    # Bit for bit what the table gave before the sine existed.
    assert two["piston_speed"] == 4 * a * f
    assert two["piston_acceleration"] == 16 * a * f**2
    assert two["gamma"] == 16 * a * f**2 / g
