"""The unit of every quantity a plot can put on an axis, from one mapping.

- Summary values (and their ``_err`` twins): from :mod:`vibrobox.observables`, i.e. the
  engine's own table ``_core.observables()``.
- Config keys (``system.diameter``, ``piston.frequency``, ...): from the schema's field
  descriptions, whose ``[unit]`` is the unit docs/config.md's tables give (a test checks that
  the two agree, row by row).
- The sweep table's derived columns and the time-series and profile columns: :data:`DERIVED`,
  :data:`COLUMNS`.

:func:`unit` looks a name up in that order; :func:`label` gives an axis label, ``name [unit]``.
"""

from __future__ import annotations

import re
from functools import cache

from vibrobox.observables import SUMMARY

__all__ = ["COLUMNS", "DERIVED", "config_units", "label", "unit"]

#: The sweep table's derived parameter columns.
DERIVED: dict[str, str] = {
    "rest_height": "m",
    "area_fraction": "",
    "piston_speed": "m/s",
    "piston_acceleration": "m/s^2",
    "gamma": "",
}

#: The columns of timeseries.parquet and profiles.parquet, and the cell centres (x, z) of
#: fields.parquet.
COLUMNS: dict[str, str] = {
    "time": "s",
    "piston_phase": "",
    "phase": "",
    "piston_z": "m",
    "x": "m",
    "z": "m",
    "kinetic_energy": "J",
    "rotational_energy": "J",
    "potential_energy": "J",
    "lid_momentum": "kg m/s",
    "piston_momentum": "kg m/s",
    "density": "1/m^2",
}

_UNIT = re.compile(r"\[([^\]]+)\]\s*(?:\(|$)")


@cache
def config_units() -> dict[str, str]:
    """Every config key (dotted) and its unit ("" when dimensionless), from the schema."""
    from vibrobox.config.messages import config_keys
    from vibrobox.config.schema import TABLES

    units: dict[str, str] = {}
    for path, model in TABLES.items():
        for name, field in config_keys(model).items():
            if (*path, name) in TABLES:
                continue  # a sub-table, not a value
            match = _UNIT.search(field.description or "")
            units[".".join((*path, name))] = match.group(1) if match else ""
    return units


def unit(name: str) -> str:
    """The SI unit of ``name`` ("" when dimensionless or a count).

    Raises:
        KeyError: ``name`` is none of the quantities this module knows.
    """
    base = name[:-4] if name.endswith("_err") else name
    if base in SUMMARY:
        return SUMMARY[base].unit
    config = config_units()
    if name in config:
        return config[name]
    if name in DERIVED:
        return DERIVED[name]
    if name in COLUMNS:
        return COLUMNS[name]
    raise KeyError(name)


def label(name: str) -> str:
    """An axis label: ``name [unit]`` (powers as superscripts), or ``name`` alone when
    dimensionless or unknown."""
    try:
        u = unit(name)
    except KeyError:
        u = ""
    u = u.replace("^2", "²").replace("^3", "³")
    return f"{name} [{u}]" if u else name
