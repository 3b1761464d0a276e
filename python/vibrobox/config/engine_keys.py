"""The engine's field names and the user's dotted keys: the one table between them.

The engine (crates/vibrobox-core, ``EngineConfig``) names the fields of its own resolved config
(``diameter``, ``pair_law.r0``, ``phase_bins``) in its errors (``_core.ConfigError.key``) and its
bounds (``_core.limits()``); the user writes the TOML keys (``system.diameter``,
``collisions.r0``, ``run.samples_per_period``). :func:`user_key` translates, so an error the
engine finds names the key the user can change.
"""

from __future__ import annotations

from typing import Any

from vibrobox.errors import ConfigError

__all__ = ["ENGINE_KEYS", "engine_config_error", "user_key"]

#: Engine config field (or derived quantity the engine checks) -> the user's dotted key.
ENGINE_KEYS: dict[str, str] = {
    "seed": "seed",
    "particles": "system.particles",
    "diameter": "system.diameter",
    "mass": "system.mass",
    "width": "system.width",
    "gravity": "system.gravity",
    "boundary": "boundary.z",
    "height": "boundary.height",
    "amplitude": "piston.amplitude",
    "frequency": "piston.frequency",
    "pair_law": "collisions",
    "piston_law": "collisions.piston",
    "lid_law": "collisions.lid",
    "pair_tangential_restitution": "collisions.tangential_restitution",
    "piston_tangential_restitution": "collisions.piston.tangential_restitution",
    "lid_tangential_restitution": "collisions.lid.tangential_restitution",
    "contact_time": "collisions.contact_time",
    "initial_speed": "initial.speed",
    "warmup_seconds": "run.warmup_seconds",
    "measure_seconds": "run.measure_seconds",
    "sample_interval": "run.sample_interval",
    "samples": "run.sample_interval",
    "phase_bins": "run.samples_per_period",
    "snapshot_times": "output.snapshots",
    "profile_bins": "output.profile_bins",
    "profile_height": "output.profile_height",
    "blocks": "run.blocks",
    "watchdog_events": "run.watchdog_events",
    "watchdog_seconds": "run.watchdog_seconds",
    "area_fraction": "system.particles",
    # Engine v2 (issue 8): 3D and the sine piston.
    "dimensions": "system.dimensions",
    "depth": "system.depth",
    "waveform": "piston.waveform",
    "volume_fraction": "system.particles",
    "boundary_x": "boundary.x",
    "boundary_y": "boundary.y",
    "side_law": "collisions.walls",
    "side_tangential_restitution": "collisions.walls.tangential_restitution",
    "initial_state": "initial.from",
    # The observers of issue 10.
    "velocity_histograms": "output.velocity_histograms",
    "velocity_bands": "output.velocity_bands",
    "velocity_bins": "output.velocity_bins",
    "fields": "output.fields",
    "field_sums": "output.fields",
    # Mixtures: the engine's species.K.field is the user's key as it is.
    "species": "species",
    "size_ratio": "species",
    # A restitution law on its own (vibrobox._core.restitution).
    "law": "collisions",
}


def user_key(engine_key: str) -> str:
    """The user's dotted key for an engine field: ``diameter`` -> ``system.diameter``,
    ``piston_law.r0`` -> ``collisions.piston.r0``. A key the table does not know (already a
    dotted user key, or empty) is returned as it is."""
    if engine_key in ENGINE_KEYS:
        return ENGINE_KEYS[engine_key]
    head, dot, rest = engine_key.partition(".")
    if dot and head in _LAWS:  # a law's own field: pair_law.r0
        return f"{ENGINE_KEYS[head]}.{rest}"
    return engine_key


#: The engine fields that are tables (restitution laws), whose keys are ``field.name``.
_LAWS = ("pair_law", "piston_law", "lid_law", "side_law", "law")


def engine_config_error(exc: Any) -> ConfigError:
    """A :class:`~vibrobox.errors.ConfigError` from the engine's (``vibrobox._core.ConfigError``
    with ``key``, ``value`` and ``allowed``), naming the user's key."""
    missing = _missing_feature(str(exc))
    if missing is not None:
        return missing
    key = user_key(str(getattr(exc, "key", "")))
    value = getattr(exc, "value", None)
    allowed = getattr(exc, "allowed", None)
    if value is None or allowed is None:  # not the engine's own exception: keep its text
        message = str(exc)
    else:
        message = f"{key} = {value}: {allowed}" if key else f"{value}: {allowed}"
    return ConfigError(f"engine rejected the config: {message}", [(key, message)])


def _missing_feature(text: str) -> ConfigError | None:
    """The engine refuses the fields it does not know (``unknown field `dimensions```): for a
    field of engine v2 that means this build lacks the feature; say so, naming the user's
    key."""
    from vibrobox.config.features import FEATURES

    for key, shown, fields in FEATURES.values():
        if any(f"unknown field `{name}`" in text for name in fields):
            message = (f"{key} = {shown}: this build of the vibrobox engine does not support it "
                       f"yet; rebuild it (pip install -e .) once it does")
            return ConfigError(f"engine rejected the config: {message}", [(key, message)])
    return None
