"""Benchmark cases for ``vibrobox bench``.

Each case is a config plus a collision budget. The bed is first warmed up (not timed), then the
engine runs until the budget of collisions is spent (or the configured measurement ends) and
that part alone is timed.

- ``elastic-periodic``: N = 10 000 elastic disks (constant r = 1) at area fraction 0.5 in a
  square box periodic in both directions, no gravity, no TC model. The pure cost of the event
  loop: the hard-disk benchmark of the event-driven literature.
- ``paper-bed``: the paper's bed at n = 4 layers (400 disks), f = 20 Hz, A = 25 mm, r(v),
  g = 9.8, lid gap 15 mm: the production workload, with piston, lid and TC model.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from vibrobox._version import __version__
from vibrobox.config import Config

__all__ = ["CASES", "BenchCase", "run_case"]


@dataclass(frozen=True)
class BenchCase:
    """A benchmark: how to build its config, and how many collisions to time."""

    name: str
    description: str
    build: Callable[[bool], Config]
    collisions: int
    quick_collisions: int


def elastic_periodic(quick: bool = False) -> Config:
    """10 000 elastic disks at area fraction 0.5, square periodic box, g = 0."""
    n, d, fraction = 10_000, 0.002, 0.5
    side = math.sqrt(n * math.pi * (d / 2) ** 2 / fraction)
    return Config.from_dict({
        "seed": 1,
        "system": {"particles": n, "diameter": d, "width": side, "gravity": 0.0},
        "boundary": {"z": "periodic", "height": side},
        "collisions": {"law": "constant", "restitution": 1.0, "contact_time": 0.0},
        "initial": {"speed": 0.5},
        # About 6e6 collisions per simulated second (Enskog, chi(0.5) ~ 3.1); the budget, not
        # the measurement length, ends the timed part.
        "run": {"warmup_seconds": 0.002 if quick else 0.01, "measure_seconds": 10.0,
                "sample_interval": 0.01, "blocks": 2},
    })


def paper_bed(quick: bool = False) -> Config:
    """The paper's bed at n = 4, f = 20 Hz, r(v), g = 9.8."""
    return Config.from_dict({
        "seed": 1,
        "system": {"layers": 4.0},
        "piston": {"frequency": 20.0},
        # One sample per period: the time series then stays small, so bytes_per_particle
        # measures the engine's own state.
        "run": {"warmup_periods": 2.0 if quick else 20.0, "measure_periods": 200.0,
                "samples_per_period": 1, "blocks": 2},
    })


CASES: dict[str, BenchCase] = {
    case.name: case
    for case in (
        BenchCase("elastic-periodic", elastic_periodic.__doc__ or "", elastic_periodic,
                  collisions=3_000_000, quick_collisions=200_000),
        BenchCase("paper-bed", paper_bed.__doc__ or "", paper_bed,
                  collisions=1_000_000, quick_collisions=100_000),
    )
}


def run_case(case: BenchCase, quick: bool = False) -> dict[str, Any]:
    """Warm the case up, then time it over its collision budget."""
    from vibrobox.simulation import Simulation

    cfg = case.build(quick)
    sim = Simulation(cfg)
    warmup = cfg.resolved.warmup_seconds
    while not sim.advance(warmup, 1_000_000):
        pass
    budget = case.quick_collisions if quick else case.collisions
    start = sim.counters()
    t0 = sim.time
    chunk = 100_000
    wall0 = time.perf_counter()
    counts = start
    while True:
        done = sim.advance(sim.end_time, chunk)
        counts = sim.counters()
        if done or counts["collisions"] - start["collisions"] >= budget:
            break
    wall = time.perf_counter() - wall0
    collisions = counts["collisions"] - start["collisions"]
    events = counts["events"] - start["events"]
    simulated = sim.time - t0
    particles = cfg.resolved.particles
    return {
        "name": case.name,
        "particles": particles,
        "collisions": collisions,
        "events": events,
        "simulated_seconds": simulated,
        "wall_seconds": wall,
        "collisions_per_second": collisions / wall if wall > 0 else 0.0,
        "events_per_second": events / wall if wall > 0 else 0.0,
        "simulated_seconds_per_wall_second": simulated / wall if wall > 0 else 0.0,
        "bytes_per_particle": sim.memory_bytes() / particles,
        "quick": quick,
        "vibrobox_version": __version__,
    }
