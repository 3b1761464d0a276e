"""The names of everything a run reports, from one table: the engine's own
(``vibrobox._core.observables()``, crates/vibrobox-core/src/schema.rs) plus the few summary
values the Python side adds (:data:`FACADE`). Every list of summary values and counters in the
package (the CLI's summary table, the sweep table's columns and types, the reproduction's cost
tables) is built from here, so a quantity added to the engine appears everywhere at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from vibrobox import _core

__all__ = [
    "COUNTERS",
    "FACADE",
    "OBSERVABLES",
    "SUMMARY",
    "Observable",
    "count_names",
    "counter_names",
    "mean_names",
    "summary_keys",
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


#: The summary values :class:`~vibrobox.Simulation` adds to the engine's, in this order.
FACADE: tuple[Observable, ...] = (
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


def summary_keys(*, periodic: bool) -> frozenset[str]:
    """Every key of a complete run's summary: each observable, the ``_err`` twin of each mean;
    ``virial_pressure`` (and its error) only in a box periodic in z."""
    keys: set[str] = set()
    for name, o in SUMMARY.items():
        if name == "virial_pressure" and not periodic:
            continue
        keys.add(name)
        if o.kind == "mean":
            keys.add(f"{name}_err")
    return frozenset(keys)
