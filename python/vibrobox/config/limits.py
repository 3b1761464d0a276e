"""The config format's version, its limits and its defaults, shared by the schema, the
resolution and the messages."""

from __future__ import annotations

from typing import Literal

__all__ = [
    "CONFIG_VERSION",
    "DEFAULT_LAYERS",
    "DEFAULT_LID_GAP",
    "DEFAULT_MEASURE_PERIODS",
    "DEFAULT_SAMPLES_PER_PERIOD",
    "DEFAULT_WARMUP_PERIODS",
    "EXCLUSIVE",
    "MAX_AREA_FRACTION",
    "MAX_PARTICLES",
    "MAX_SAMPLES",
    "BoundaryKind",
    "LawName",
]

#: The only configuration format version this vibrobox reads.
CONFIG_VERSION = 1

#: Upper bound on the area fraction of the disks in the box at rest (between the piston's lowest
#: position and the lid). Random close packing of disks is about 0.82 and the hexagonal crystal
#: 0.907; beyond this bound the initial placement could not find room for the disks.
MAX_AREA_FRACTION = 0.8

#: Upper bound on the number of samples over a run (the engine keeps every one in memory).
MAX_SAMPLES = 5e8

#: Upper bound on the number of disks.
MAX_PARTICLES = 200_000_000

BoundaryKind = Literal["piston-lid", "walls", "periodic"]
LawName = Literal["mcnamara-falcon", "constant"]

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
