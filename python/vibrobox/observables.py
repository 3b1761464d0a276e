"""The names of everything a run reports, from one table: the engine's own
(``vibrobox._core.observables()``, crates/vibrobox-core/src/schema.rs) plus the few summary
values the Python side adds (:data:`FACADE`). Every list of summary values and counters in the
package (the CLI's summary table, the sweep table's columns and types, the reproduction's cost
tables) is built from here, so a quantity added to the engine appears everywhere at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from vibrobox import _core

__all__ = [
    "COUNTERS",
    "RESTING_FRACTION",
    "FACADE",
    "OBSERVABLES",
    "SUMMARY",
    "VELOCITY_MOMENTS",
    "Observable",
    "count_names",
    "counter_names",
    "derived_fractions",
    "mean_names",
    "summary_keys",
    "unit_in",
    "value_names",
]

Kind = Literal["mean", "count", "value", "flag", "text"]


@dataclass(frozen=True)
class Observable:
    """One reported quantity.

    Attributes:
        name: its name in ``summary.json``, the sweep table and ``Simulation.counters()``.
        kind: ``mean`` (a time average; the summary also holds ``{name}_err``, its standard
            error), ``count`` (an integer), ``value`` (a float), ``flag`` (a bool) or ``text``.
        unit: SI unit, "" when dimensionless or a count.
        description: one line saying what it is.
        table: ``summary`` or ``counters``.
        source: ``engine`` (the Rust table) or ``facade`` (added by :class:`Simulation`).
    """

    name: str
    kind: Kind
    unit: str
    description: str
    table: Literal["summary", "counters"]
    source: Literal["engine", "facade"] = "engine"


#: The summary values :class:`~vibrobox.Simulation` adds to the engine's, in this order. The
#: two fractions are derived from the engine's counts (:func:`derived_fractions`).
FACADE: tuple[Observable, ...] = (
    Observable("tc_elastic_fraction", "value", "",
               "tc_elastic_collisions / collisions: the share of collisions the TC model made "
               "elastic (above 1/2 the bed is resting and t_c dominates)", "summary", "facade"),
    Observable("bookkeeping_fraction", "value", "",
               "1 - collisions / events: the share of events that are no collision (cell "
               "crossings, stale pair events, piston searches, samples, snapshots)", "summary",
               "facade"),
    Observable("wall_seconds", "value", "s", "wall time of the whole run, every session summed",
               "summary", "facade"),
    Observable("collisions_per_second", "value", "1/s",
               "collisions of the run per second of wall time", "summary", "facade"),
    Observable("events_per_second", "value", "1/s", "events of the run per second of wall time",
               "summary", "facade"),
    Observable("partial", "flag", "", "whether the run stopped before its end", "summary",
               "facade"),
    Observable("seed", "count", "", "the config's random seed", "summary", "facade"),
    Observable("vibrobox_version", "text", "", "the vibrobox that ran it", "summary", "facade"),
)

#: Every observable: the engine's (in its order), then :data:`FACADE`.
OBSERVABLES: tuple[Observable, ...] = tuple(
    Observable(o["name"], o["kind"], o["unit"], o["description"], o["table"])
    for o in _core.observables()
) + FACADE

#: The summary's observables, by name.
SUMMARY: dict[str, Observable] = {o.name: o for o in OBSERVABLES if o.table == "summary"}
#: The counters' observables (``Simulation.counters()``), by name.
COUNTERS: dict[str, Observable] = {o.name: o for o in OBSERVABLES if o.table == "counters"}


def mean_names() -> tuple[str, ...]:
    """The summary's time averages (each has an ``_err`` twin), in table order."""
    return tuple(name for name, o in SUMMARY.items() if o.kind == "mean")


def count_names(source: Literal["engine", "facade", "any"] = "engine") -> tuple[str, ...]:
    """The summary's integer counts, in table order (by default the engine's only)."""
    return tuple(name for name, o in SUMMARY.items()
                 if o.kind == "count" and source in ("any", o.source))


def value_names(source: Literal["engine", "facade", "any"] = "any") -> tuple[str, ...]:
    """The summary's plain floats (durations, rates), in table order."""
    return tuple(name for name, o in SUMMARY.items()
                 if o.kind == "value" and source in ("any", o.source))


def counter_names() -> tuple[str, ...]:
    """The names of ``Simulation.counters()``, in table order."""
    return tuple(COUNTERS)


#: The summary values of the velocity histograms (``output.velocity_histograms``; the
#: kurtosis of vy in 3D only).
VELOCITY_MOMENTS: tuple[str, ...] = ("kurtosis_vx", "kurtosis_vy", "kurtosis_vz", "sonine_a2")


def summary_keys(*, periodic: bool, velocities: bool = False,
                 dimensions: int = 2) -> frozenset[str]:
    """Every key of a complete run's summary: each observable, the ``_err`` twin of each mean;
    ``virial_pressure`` (and its error) only in a box periodic in z; the velocity moments
    (:data:`VELOCITY_MOMENTS`) only with ``velocities`` (the run recorded velocity histograms),
    ``kurtosis_vy`` only in 3D."""
    keys: set[str] = set()
    for name, o in SUMMARY.items():
        if name == "virial_pressure" and not periodic:
            continue
        if name in VELOCITY_MOMENTS and not velocities:
            continue
        if name == "kurtosis_vy" and dimensions != 3:
            continue
        keys.add(name)
        if o.kind == "mean":
            keys.add(f"{name}_err")
    return frozenset(keys)


#: Above this ``tc_elastic_fraction`` a bed is resting: ``vibrobox run`` warns.
RESTING_FRACTION = 0.5


def derived_fractions(counts: dict[str, Any]) -> dict[str, float]:
    """``tc_elastic_fraction`` = tc_elastic_collisions / collisions and
    ``bookkeeping_fraction`` = 1 - collisions / events, from a summary's (or the counters')
    counts since t = 0; NaN when the denominator is 0."""
    collisions = counts.get("collisions", 0) or 0
    events = counts.get("events", 0) or 0
    tc = counts.get("tc_elastic_collisions", 0) or 0
    return {
        "tc_elastic_fraction": tc / collisions if collisions > 0 else math.nan,
        "bookkeeping_fraction": 1.0 - collisions / events if events > 0 else math.nan,
    }


#: How a unit per length of a 2D box reads in a 3D box, where the same quantity is per area
#: (pressures: force per unit width, N/m, in 2D; per unit area, N/m^2, in 3D) or per volume.
_UNITS_3D = {"N/m": "N/m^2", "1/m^2": "1/m^3"}


def unit_in(name: str, dimensions: int = 2) -> str:
    """The unit of summary value ``name`` (or its ``_err`` twin) in a box of ``dimensions``:
    the engine's (``_core.observables()``, the 2D one) in 2D; in 3D a pressure's N/m is N/m^2.

    Raises:
        KeyError: ``name`` is not in the summary.
    """
    base = name[:-4] if name.endswith("_err") and name not in SUMMARY else name
    unit = SUMMARY[base].unit
    return _UNITS_3D.get(unit, unit) if dimensions == 3 else unit
