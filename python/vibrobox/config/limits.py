"""The config format's version, its limits and its defaults, shared by the schema, the
resolution and the messages.

Every numeric bound the engine also enforces is read from the engine itself
(``vibrobox._core.limits()``, crates/vibrobox-core/src/config.rs ``LIMITS``), once, at import,
so the Python validation and the engine's can never disagree: :data:`ENGINE_LIMITS`,
:func:`engine_bound` for the schema's fields, and :data:`MAX_AREA_FRACTION`,
:data:`MAX_PARTICLES`, :data:`MAX_SAMPLES` for the resolution's cross-checks.
"""

from __future__ import annotations

import math
from typing import Literal

from vibrobox import _core

__all__ = [
    "CONFIG_VERSION",
    "DEFAULT_LAYERS",
    "DEFAULT_LID_GAP",
    "DEFAULT_MEASURE_PERIODS",
    "DEFAULT_SAMPLES_PER_PERIOD",
    "DEFAULT_WARMUP_PERIODS",
    "ENGINE_LIMITS",
    "EXCLUSIVE",
    "MAX_AREA_FRACTION",
    "MAX_PARTICLES",
    "MAX_SAMPLES",
    "MAX_VOLUME_FRACTION",
    "PISTON_BOXES",
    "VOLUME_FRACTION_FROM_ENGINE",
    "BoundaryKind",
    "SideKind",
    "LawName",
    "Waveform",
    "engine_bound",
]

#: The only configuration format version this vibrobox reads.
CONFIG_VERSION = 1

#: The engine's bounds, by engine config field (see :mod:`vibrobox.config.engine_keys` for the
#: user's keys): ``{"min", "min_inclusive", "max", "max_inclusive", "unit"}``.
ENGINE_LIMITS = _core.limits()

#: Upper bound (exclusive) on the area fraction of the disks in the box at rest (between the
#: piston's lowest position and the lid). Random close packing of disks is about 0.82 and the
#: hexagonal crystal 0.907; beyond this bound the initial placement could not find room.
MAX_AREA_FRACTION: float = ENGINE_LIMITS["area_fraction"]["max"]

#: The same bound for the spheres of a 3D box, the volume fraction N (pi/6) d^3 / (L_x L_y (h + A)):
#: the engine's own (``volume_fraction`` in ``_core.limits()``) when it gives one
#: (:data:`VOLUME_FRACTION_FROM_ENGINE`), else 0.5: below the simple cubic lattice's pi/6 = 0.524
#: (an n-layer bed in a height n d, the densest start a lattice placement of spheres one diameter
#: apart is sure to reach) and far below random close packing (about 0.64), where the 2D bound
#: 0.8 sits just below the disks' random close packing (about 0.82).
VOLUME_FRACTION_FROM_ENGINE: bool = "volume_fraction" in ENGINE_LIMITS
MAX_VOLUME_FRACTION: float = (ENGINE_LIMITS["volume_fraction"]["max"]
                              if VOLUME_FRACTION_FROM_ENGINE else 0.5)

#: Upper bound on the number of samples over a run (the engine keeps every one in memory).
MAX_SAMPLES: float = ENGINE_LIMITS["samples"]["max"]

#: Upper bound on the number of disks.
MAX_PARTICLES: int = int(ENGINE_LIMITS["particles"]["max"])


def engine_bound(field: str, *, lower: bool = True, upper: bool = True,
                 integer: bool = False) -> dict[str, float]:
    """The engine's bound of ``field`` as pydantic's ``gt``/``ge``/``lt``/``le`` (only the finite
    ends; ``lower=False`` or ``upper=False`` leaves that end to the caller; ``integer`` gives
    the ends as ints, for an integer field)."""
    b = ENGINE_LIMITS[field]
    out: dict[str, float] = {}
    if lower and math.isfinite(b["min"]):
        out["ge" if b["min_inclusive"] else "gt"] = int(b["min"]) if integer else b["min"]
    if upper and math.isfinite(b["max"]):
        out["le" if b["max_inclusive"] else "lt"] = int(b["max"]) if integer else b["max"]
    return out


BoundaryKind = Literal["piston-lid", "walls", "periodic", "piston"]
#: The boundaries with a piston (or static floor) below: the paper's cell, and the open top.
PISTON_BOXES: tuple[str, ...] = ("piston-lid", "piston")
SideKind = Literal["periodic", "walls"]
LawName = Literal["mcnamara-falcon", "constant"]
Waveform = Literal["two-parabola", "sine"]

# The pairs of keys that give one quantity two ways; the first of each pair is the default one.
EXCLUSIVE: tuple[tuple[str, str, str], ...] = (
    ("system", "layers", "particles"),
    ("boundary", "lid_gap", "height"),
    ("run", "warmup_periods", "warmup_seconds"),
    ("run", "measure_periods", "measure_seconds"),
    ("run", "samples_per_period", "sample_interval"),
)

DEFAULT_LAYERS = 2.0
DEFAULT_LID_GAP = 0.015
DEFAULT_WARMUP_PERIODS = 50.0
DEFAULT_MEASURE_PERIODS = 200.0
DEFAULT_SAMPLES_PER_PERIOD = 32
