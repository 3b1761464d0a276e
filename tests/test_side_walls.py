"""Side walls (engine v2): ``boundary.x`` / ``boundary.y`` = "walls" with the law of
``[collisions.walls]`` (inheriting from ``[collisions]``), through the config, the engine JSON,
the resolved config and real runs of the engine in 2D and 3D (docs/config.md, ``[boundary]``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from support import requires_core

import vibrobox as vb
from vibrobox.config import Config

WALLED = {"system": {"width": 0.04, "layers": 4.0},
          "boundary": {"x": "walls"},
          "run": {"warmup_periods": 2, "measure_periods": 6}, "output": {"snapshots": 3}}


def test_side_walls_inherit_the_pair_law_unless_collisions_walls_says_otherwise() -> None:
    e = Config.from_dict(WALLED).engine_config()
    assert e["boundary_x"] == "walls" and "boundary_y" not in e
    assert e["side_law"] == e["pair_law"] == {"law": "mcnamara-falcon", "r0": 0.95, "v0": 0.3}
    assert e["side_tangential_restitution"] == -1.0
    data: dict[str, Any] = {**WALLED, "collisions": {
        "walls": {"law": "constant", "restitution": 0.7, "tangential_restitution": 0.2}}}
    e = Config.from_dict(data).engine_config()
    assert e["side_law"] == {"law": "constant", "restitution": 0.7}
    assert e["side_tangential_restitution"] == 0.2
    assert e["pair_law"]["law"] == "mcnamara-falcon"


def test_a_periodic_box_says_nothing_about_side_walls() -> None:
    cfg = Config.from_dict({"collisions": {"walls": {"restitution": 0.5}}})
    e = cfg.engine_config()
    assert not any(k.startswith(("boundary_", "side_")) for k in e)
    assert set(cfg.to_dict()["boundary"]) == {"z", "lid_gap"}


def test_the_resolved_config_round_trips_with_side_walls() -> None:
    cfg = Config.from_dict({**WALLED, "collisions": {"walls": {"restitution": 0.8}}})
    d = cfg.to_dict()
    assert d["boundary"]["x"] == "walls" and "y" not in d["boundary"]
    assert d["collisions"]["walls"] == {"restitution": 0.8}
    again = Config.from_dict({k: v for k, v in d.items() if k != "vibrobox_version"})
    assert again.engine_config() == cfg.engine_config()


@pytest.mark.parametrize(("data", "key"), [
    ({"boundary": {"y": "walls"}}, "boundary.y"),
    ({"boundary": {"x": "wall"}}, "boundary.x"),
    ({**WALLED, "collisions": {"walls": {"restitution": 1.5}}}, "collisions.walls.restitution"),
])
def test_bad_side_walls_are_refused_by_key(data: dict[str, Any], key: str) -> None:
    with pytest.raises(vb.ConfigError) as info:
        Config.from_dict(data)
    assert key in [k for k, _ in info.value.problems], info.value.problems


@requires_core
def test_a_walled_bed_keeps_its_disks_between_the_walls() -> None:
    cfg = Config.from_dict(WALLED)
    result = vb.Simulation(cfg).run()
    r = 0.5 * cfg.system.diameter
    for snap in result.snapshots:
        x = snap["x"]
        assert x.min() >= r * (1 - 1e-9) and x.max() <= cfg.system.width - r * (1 - 1e-9)
    s = result.summary
    assert s["side_wall_collisions"] > 100
    assert s["collisions"] == (s["pair_collisions"] + s["piston_collisions"] + s["lid_collisions"]
                               + s["side_wall_collisions"])


@requires_core
def test_a_3d_box_closed_on_four_sides_runs() -> None:
    cfg = Config.from_dict({"system": {"dimensions": 3, "width": 0.02, "layers": 2.0},
                            "boundary": {"x": "walls", "y": "walls"},
                            "run": {"warmup_periods": 2, "measure_periods": 4},
                            "output": {"snapshots": 2}})
    result = vb.Simulation(cfg).run()
    r = 0.5 * cfg.system.diameter
    snap = result.snapshots[-1]
    for axis, extent in (("x", cfg.system.width), ("y", cfg.resolved.depth)):
        assert np.all(snap[axis] >= r * (1 - 1e-9))
        assert np.all(snap[axis] <= extent - r * (1 - 1e-9))
    assert result.summary["side_wall_collisions"] > 100
