"""The user's configuration: a versioned TOML file, validated, resolved, and turned into the
engine's JSON.

How it works:

- :mod:`~vibrobox.config.schema`: each TOML table is a strict pydantic model (``version``,
  ``seed`` and the tables ``[system]``, ``[boundary]``, ``[piston]``, ``[collisions]`` with
  optional ``[collisions.piston]`` and ``[collisions.lid]``, ``[initial]``, ``[run]``,
  ``[output]``; ``docs/config.md`` lists every key).
- Some quantities may be given in one of two ways (``system.layers`` or ``system.particles``,
  ``boundary.lid_gap`` or ``boundary.height``, ``run.*_periods`` or ``run.*_seconds``,
  ``run.samples_per_period`` or ``run.sample_interval``). At most one of each pair may be given;
  when neither is, the first one takes its default (:mod:`~vibrobox.config.limits`).
- :mod:`~vibrobox.config.resolve` derives the numbers the engine needs and performs the
  cross-checks; the result is a frozen :class:`Resolved` kept with the config.
- :mod:`~vibrobox.config.messages`: every problem is a :class:`~vibrobox.errors.ConfigError`
  naming the dotted key, the value and what is allowed.
- :mod:`~vibrobox.config.overrides`: :meth:`Config.with_overrides` applies dotted keys to the
  input the config was given (so overriding ``collisions.r0`` also changes the piston's and
  lid's laws unless they override it), while :meth:`Config.to_toml` writes the complete
  resolved configuration, every default filled in, for the record.
"""

from vibrobox.config.limits import CONFIG_VERSION, MAX_AREA_FRACTION
from vibrobox.config.resolve import Resolved
from vibrobox.config.schema import Config

__all__ = ["CONFIG_VERSION", "MAX_AREA_FRACTION", "Config", "Resolved"]
