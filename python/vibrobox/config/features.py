"""What the compiled engine (``vibrobox._core``) can run, asked of the engine itself.

Engine v2 (issue 8) adds fields to the engine config one feature at a time: ``dimensions`` and
``depth`` (3D), ``waveform`` (the sine piston), ``boundary_x`` and ``side_law`` (side walls).
An engine without a feature refuses a config that uses it: one that predates the field rejects
it as unknown, one that knows the field but not yet the physics (``dimensions`` before the 3D
engine) refuses the value, naming the field.
:func:`engine_features` asks it, once, by validating a small config that uses each feature
(``_core.memory_estimate``, which validates and runs nothing), so neither ``_core.limits()``
listing a field nor the stub is taken as the feature being there. A config may use a feature the
engine lacks (it resolves and prints like any other); the engine refuses to *run* it, and
:func:`vibrobox.config.engine_keys.engine_config_error` turns that refusal into an error naming
the key (:func:`require_features` does the same without building an engine).
"""

from __future__ import annotations

import json
from functools import cache
from typing import Any

from vibrobox import _core
from vibrobox.errors import ConfigError

__all__ = ["FEATURES", "engine_features", "features_used", "require_features"]

#: Each feature: the user's key that asks for it, the value shown, and the engine config fields
#: that carry it.
FEATURES: dict[str, tuple[str, str, dict[str, Any]]] = {
    "3d": ("system.dimensions", "3", {"dimensions": 3, "depth": 0.02}),
    "sine": ("piston.waveform", '"sine"', {"waveform": "sine"}),
    "walls": ("boundary.x", '"walls"', {"boundary_x": "walls",
                                         "side_law": {"law": "constant", "restitution": 0.9}}),
}

# A small valid 2D engine config (the paper's bed, 20 disks, a short run) to add features to.
_BASE: dict[str, Any] = {
    "seed": 1, "particles": 20, "diameter": 0.002, "mass": 3e-5, "width": 0.02,
    "gravity": 9.8, "boundary": "piston-lid", "height": 0.019, "amplitude": 0.025,
    "frequency": 20.0, "pair_law": {"law": "constant", "restitution": 0.9},
    "piston_law": {"law": "constant", "restitution": 0.9},
    "lid_law": {"law": "constant", "restitution": 0.9},
    "pair_tangential_restitution": -1.0, "piston_tangential_restitution": -1.0,
    "lid_tangential_restitution": -1.0, "contact_time": 1e-5, "initial_speed": 0.5,
    "warmup_seconds": 0.0, "measure_seconds": 0.05, "sample_interval": 0.0015625,
    "phase_bins": 32, "snapshot_times": [], "profile_bins": 50, "blocks": 2,
    "watchdog_events": 1000000, "watchdog_seconds": 1e-9,
}


@cache
def engine_features() -> frozenset[str]:
    """The features of :data:`FEATURES` this build of the engine accepts."""
    found = set()
    for name, (_, _, fields) in FEATURES.items():
        try:
            _core.memory_estimate(json.dumps({**_BASE, **fields}))
        except _core.ConfigError:
            continue
        found.add(name)
    return frozenset(found)


def features_used(engine_config: dict[str, Any]) -> list[str]:
    """The features an engine config (:meth:`Config.engine_config`) uses."""
    return [name for name, (_, _, fields) in FEATURES.items()
            if any(key in engine_config for key in fields)]


def require_features(engine_config: dict[str, Any]) -> None:
    """Refuse, before the engine is built, a config that uses a feature this engine lacks.

    Raises:
        ConfigError: naming the key that asks for the missing feature.
    """
    problems = []
    for name in features_used(engine_config):
        if name not in engine_features():
            key, shown, _ = FEATURES[name]
            problems.append((key, f"{key} = {shown}: this build of the vibrobox engine "
                                  f"(vibrobox._core {_core.__version__}) does not support it "
                                  f"yet; rebuild it (pip install -e .) once it does"))
    if problems:
        raise ConfigError("\n".join(m for _, m in problems), problems)
