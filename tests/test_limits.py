"""Limits defined once (item 13): the Python config takes every bound the engine also enforces
from ``vibrobox._core.limits()``, and at each shared bound Python and Rust accept and reject the
same values: just below, at and just above it (the area fraction of 0.8 and the number of
samples included, computed the same way on both sides)."""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

from vibrobox import _core
from vibrobox.config import Config, limits
from vibrobox.config.engine_keys import ENGINE_KEYS
from vibrobox.errors import ConfigError

# Long enough for 10 000 blocks (12 800 samples), so run.blocks meets only its own bound.
BASE: dict[str, Any] = {"system": {"particles": 200}, "run": {"measure_periods": 400}}
# Run lengths in seconds: a bed whose piston stands still (amplitude 0) has no period.
SECONDS: dict[str, Any] = {"system": {"particles": 200},
                           "run": {"warmup_seconds": 1.0, "measure_seconds": 2.0,
                                   "sample_interval": 0.01}}
OBSERVED: dict[str, Any] = {**BASE, "output": {"velocity_histograms": True}}
BIG_BOX: dict[str, Any] = {"system": {"particles": 200, "width": 1000.0},
                           "boundary": {"height": 1000.0}, "run": {"measure_periods": 400}}


def python_accepts(base: dict[str, Any], key: str, value: Any) -> bool:
    try:
        Config.from_dict(base).with_overrides({key: value})
    except ConfigError:
        return False
    return True


def engine_accepts(base: dict[str, Any], field: str, value: Any,
                   extra: dict[str, Any] | None = None) -> bool:
    cfg = json.loads(Config.from_dict(base).engine_json())
    cfg.update(extra or {})
    head, _, sub = field.partition(".")
    if sub:
        cfg[head][sub] = value
    else:
        cfg[head] = value
    try:
        _core.memory_estimate(json.dumps(cfg))
    except _core.ConfigError:
        return False
    return True


def around(bound: float, integer: bool) -> list[float]:
    if integer:
        return [bound - 1, bound, bound + 1]
    return [math.nextafter(bound, -math.inf), bound, math.nextafter(bound, math.inf)]


# (engine field, its bound's name in limits(), the user's key, integer, base, engine extras)
SHARED = [
    ("particles", "particles", "system.particles", True, BIG_BOX, {}),
    ("diameter", "diameter", "system.diameter", False, BASE, {}),
    ("mass", "mass", "system.mass", False, BASE, {}),
    ("width", "width", "system.width", False, BASE, {}),
    ("height", "height", "boundary.height", False, BASE, {}),
    ("amplitude", "amplitude", "piston.amplitude", False, SECONDS, {}),
    ("pair_law.r0", "r0", "collisions.r0", False, BASE, {}),
    ("pair_law.v0", "v0", "collisions.v0", False, BASE, {}),
    ("pair_tangential_restitution", "pair_tangential_restitution",
     "collisions.tangential_restitution", False, BASE, {}),
    ("contact_time", "contact_time", "collisions.contact_time", False, BASE, {}),
    ("initial_speed", "initial_speed", "initial.speed", False, BASE, {}),
    ("warmup_seconds", "warmup_seconds", "run.warmup_seconds", False, BASE, {}),
    ("measure_seconds", "measure_seconds", "run.measure_seconds", False, BASE, {}),
    ("blocks", "blocks", "run.blocks", True, BASE, {}),
    ("watchdog_events", "watchdog_events", "run.watchdog_events", True, BASE, {}),
    ("watchdog_seconds", "watchdog_seconds", "run.watchdog_seconds", False, BASE, {}),
    ("profile_bins", "profile_bins", "output.profile_bins", True, BASE, {}),
    ("velocity_bands", "velocity_bands", "output.velocity_bands", True, OBSERVED, {}),
    ("velocity_bins", "velocity_bins", "output.velocity_bins", True, OBSERVED, {}),
]
CASES = [(field, name, key, integer, base, extra, end, value)
         for field, name, key, integer, base, extra in SHARED
         for end in ("min", "max") if math.isfinite(_core.limits()[name][end])
         for value in around(_core.limits()[name][end], integer)
         # A measurement of 5e-324 s holds no sample: Python refuses it for its run.blocks
         # cross-check (every block needs a sample), which is not a bound.
         if not (key == "run.measure_seconds" and value > 0)]


@pytest.mark.parametrize("field, name, key, integer, base, extra, end, value", CASES,
                         ids=[f"{c[2]}-{c[6]}-{c[7]!r}" for c in CASES])
def test_python_and_the_engine_agree_at_each_shared_bound(field, name, key, integer, base,
                                                          extra, end, value) -> None:
    v = int(value) if integer else float(value)
    assert python_accepts(base, key, v) == engine_accepts(base, field, v, extra), (key, v)


def test_the_constant_law_bound() -> None:
    base = {**BASE, "collisions": {"law": "constant"}}
    for v in around(1.0, False) + around(0.0, False):
        assert python_accepts(base, "collisions.restitution", v) == \
            engine_accepts(base, "pair_law.restitution", v), v


def test_the_fields_bounds_are_the_same_on_both_sides() -> None:
    """Each number of cells within the engine's fields bound; the cells times (blocks + phase
    bins + 1) within field_sums (BASE: 20 blocks, 32 phase bins, so 37 735 cells is the most)."""
    top = int(_core.limits()["fields"]["max"])
    most = int(_core.limits()["field_sums"]["max"]) // (20 + 32 + 1)
    for grid in ([0, 4], [1, 1], [top, 1], [top + 1, 1], [1, top + 1], [most, 1],
                 [most + 1, 1], [4], [2, 2, 2]):
        assert python_accepts(BASE, "output.fields", grid) == \
            engine_accepts(BASE, "fields", grid), grid
    assert python_accepts(BASE, "output.fields", [most, 1])
    assert not python_accepts(BASE, "output.fields", [most + 1, 1])


def test_the_samples_per_period_bound() -> None:
    top = int(_core.limits()["phase_bins"]["max"])
    for v in (top, top + 1):
        assert python_accepts(BASE, "run.samples_per_period", v) == \
            engine_accepts(BASE, "phase_bins", v), v


def test_the_area_fraction_bound_is_the_same_on_both_sides() -> None:
    """Python and Rust agree at every float around the lid height where the area fraction is
    0.8, which is rejected (the bound is exclusive) on both sides."""
    assert limits.MAX_AREA_FRACTION == _core.limits()["area_fraction"]["max"] == 0.8
    assert not _core.limits()["area_fraction"]["max_inclusive"]
    dense = {**BASE, "system": {"particles": 2000}}
    cfg = Config.from_dict(dense)
    n, d, w, a = 2000, cfg.system.diameter, cfg.system.width, cfg.piston.amplitude
    h_star = n * math.pi * 0.25 * d * d / (0.8 * w) - a
    values = [h_star * (1 - 1e-9)]
    h = h_star
    for _ in range(4):
        h = math.nextafter(h, -math.inf)
    for _ in range(9):
        values.append(h)
        h = math.nextafter(h, math.inf)
    values.append(h_star * (1 + 1e-9))
    verdicts = []
    for v in values:
        py = python_accepts(dense, "boundary.height", v)
        rust = engine_accepts(dense, "height", v)
        assert py == rust, (v, py, rust)
        verdicts.append(py)
    assert verdicts[0] is False and verdicts[-1] is True
    # Exactly at 0.8 (when a height gives it): refused.
    for v in values:
        phi = n * math.pi * 0.25 * d * d / (w * (v + a))
        if phi == 0.8:
            assert not python_accepts(dense, "boundary.height", v)


def test_the_samples_bound_is_the_same_on_both_sides() -> None:
    top = _core.limits()["samples"]["max"]
    base = {"run": {"warmup_seconds": 0.0, "measure_seconds": 1.0, "blocks": 2}}
    for si in around(1.0 / top, False):
        assert python_accepts(base, "run.sample_interval", si) == \
            engine_accepts(base, "sample_interval", si), si
    assert python_accepts(base, "run.sample_interval", 1.0 / top)
    assert not python_accepts(base, "run.sample_interval", 1.0 / top * (1 - 1e-9))


def test_the_schema_takes_its_bounds_from_the_engine() -> None:
    """The pydantic bounds of every field with an engine twin are the engine's."""
    from vibrobox.config.schema import TABLES

    def pydantic_bounds(model, name) -> dict[str, float]:
        out = {}
        for m in model.model_fields[name].metadata:
            for attr in ("gt", "ge", "lt", "le"):
                if getattr(m, attr, None) is not None:
                    out[attr] = getattr(m, attr)
        return out

    # output.fields is a list (resolve checks its entries against the engine's fields bound,
    # and the cells against field_sums: test_the_fields_bounds_are_the_same_on_both_sides);
    # size_ratio is a derived quantity of the species list, which resolve checks.
    user_to_engine = {v: k for k, v in ENGINE_KEYS.items() if k in _core.limits()
                      and k not in ("samples", "area_fraction", "volume_fraction", "phase_bins",
                                    "fields", "field_sums", "size_ratio")}
    checked = 0
    for path, model in TABLES.items():
        for name in model.model_fields:
            key = ".".join((*path, name))
            field = user_to_engine.get(key)
            if field is None:
                continue
            assert pydantic_bounds(model, name) == limits.engine_bound(field), key
            checked += 1
    assert checked >= 15, checked
