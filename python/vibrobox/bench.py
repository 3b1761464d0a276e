"""Benchmark cases for ``vibrobox bench``, and their comparison with a saved run.

Each case is a config plus a collision budget. The system is first warmed up (not timed), then
the engine runs until the budget of collisions is spent (or the configured measurement ends)
and that part alone is timed, in CPU seconds of this process (the engine runs in this thread,
so on a shared machine the CPU time is what the engine itself cost; the wall time is reported
beside it).

The cases (issue 9):

- ``gas-2d-1000``, ``gas-2d-10000``, ``gas-2d-100000``: elastic disks (r = 1) at area
  fraction 0.5 in a square box periodic in x and z, no gravity, no TC model: the hard-disk
  benchmark of the event-driven literature, at three sizes (the cost per collision from 10³ to
  10⁵ disks).
- ``gas-3d-10976``: elastic spheres at volume fraction 0.45 in a periodic cube, N = 10 976 (the
  fcc number of the usual hard-sphere benchmark).
- ``bed-2d-n1`` … ``bed-2d-n8``: the paper's bed (r(v), f = 20 Hz, A = 25 mm, g = 9.8, lid gap
  15 mm) at n = 1, 2, 4 and 8 layers: the production workload, piston, lid and TC model.
- ``bed-3d-n2``: the same bed in 3D, n = 2 layers of spheres in a 40 mm × 40 mm box.
- ``bed-2d-n2-sine``: the bed at n = 2 on the sine piston (``piston.waveform = "sine"``, same A
  and f): the cost of the sine's bracketing contact predictor against the parabolas' roots.

A case whose engine feature this build lacks (3D, the sine) is reported as skipped, with the
reason.
"""

from __future__ import annotations

import math
import os
import platform
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from vibrobox._version import __version__
from vibrobox.config import Config

__all__ = ["CASES", "EVENT_KINDS", "RATIO_FIELDS", "BenchCase", "compare", "machine",
           "run_case", "run_cases"]

#: The event kinds whose shares of all events are reported: (name in the report, counter).
EVENT_KINDS: tuple[tuple[str, str], ...] = (
    ("pair_collision", "pair_collisions"),
    ("piston_collision", "piston_collisions"),
    ("lid_collision", "lid_collisions"),
    ("cell_crossing", "cell_crossings"),
    ("stale_pair", "stale_events"),
    ("piston_search", "piston_searches"),
    ("sample", "samples"),
)

#: The figures --baseline compares, each as (field, True if larger is better).
RATIO_FIELDS: tuple[tuple[str, bool], ...] = (
    ("collisions_per_second", True),
    ("events_per_second", True),
    ("events_per_collision", False),
    ("simulated_seconds_per_cpu_second", True),
    ("bytes_per_particle", False),
)


@dataclass(frozen=True)
class BenchCase:
    """A benchmark: how to build its config, and how many collisions to time."""

    name: str
    description: str
    build: Callable[[bool], Config]
    collisions: int
    quick_collisions: int
    #: The engine feature (of :data:`vibrobox.config.features.FEATURES`) the case needs.
    needs: str | None = None


def _gas(n: int, dimensions: int, fraction: float) -> Callable[[bool], Config]:
    def build(quick: bool = False) -> Config:
        d = 0.002
        if dimensions == 2:
            side = math.sqrt(n * math.pi * (d / 2) ** 2 / fraction)
            system: dict[str, Any] = {"particles": n, "diameter": d, "width": side,
                                      "gravity": 0.0}
        else:
            side = (n * math.pi * d**3 / 6 / fraction) ** (1 / 3)
            system = {"dimensions": 3, "particles": n, "diameter": d, "width": side,
                      "depth": side, "gravity": 0.0}
        # A disk of the 2D gas at 0.5 m/s collides about 600 times per simulated second: the
        # warm-up gives every particle a few collisions, so the timed part starts from a
        # fluid, not from the initial lattice; the budget, not the measurement length, ends it.
        return Config.from_dict({
            "seed": 1,
            "system": system,
            "boundary": {"z": "periodic", "height": side},
            "collisions": {"law": "constant", "restitution": 1.0, "contact_time": 0.0},
            "initial": {"speed": 0.5},
            "run": {"warmup_seconds": 0.002 if quick else 0.01, "measure_seconds": 100.0,
                    "sample_interval": 1.0, "blocks": 2},
        })
    build.__doc__ = (f"{n} elastic {'disks' if dimensions == 2 else 'spheres'} at "
                     f"{'area' if dimensions == 2 else 'volume'} fraction {fraction}, "
                     f"periodic box, g = 0.")
    return build


def _bed(layers: float, dimensions: int,
         waveform: str = "two-parabola") -> Callable[[bool], Config]:
    def build(quick: bool = False) -> Config:
        system: dict[str, Any] = {"layers": layers}
        if dimensions == 3:
            system.update(dimensions=3, width=0.04, depth=0.04)
        return Config.from_dict({
            "seed": 1,
            "system": system,
            "piston": {"frequency": 20.0, "waveform": waveform},
            # One sample per period: the time series then stays small, so bytes per particle
            # measures the engine's own state.
            "run": {"warmup_periods": 2.0 if quick else 20.0, "measure_periods": 2000.0,
                    "samples_per_period": 1, "blocks": 2},
        })
    build.__doc__ = (f"The paper's bed at n = {layers:g}, f = 20 Hz, r(v), g = 9.8"
                     + (" (3D, 40 mm x 40 mm)" if dimensions == 3 else "")
                     + (", sine piston." if waveform == "sine" else "."))
    return build


def _case(name: str, build: Callable[[bool], Config], collisions: int, quick: int,
          needs: str | None = None) -> BenchCase:
    return BenchCase(name, build.__doc__ or "", build, collisions, quick, needs)


CASES: dict[str, BenchCase] = {
    case.name: case
    for case in (
        _case("gas-2d-1000", _gas(1_000, 2, 0.5), 2_000_000, 20_000),
        _case("gas-2d-10000", _gas(10_000, 2, 0.5), 3_000_000, 20_000),
        _case("gas-2d-100000", _gas(100_000, 2, 0.5), 3_000_000, 20_000),
        _case("gas-3d-10976", _gas(10_976, 3, 0.45), 3_000_000, 20_000, needs="3d"),
        _case("bed-2d-n1", _bed(1.0, 2), 1_000_000, 20_000),
        _case("bed-2d-n2", _bed(2.0, 2), 1_000_000, 20_000),
        _case("bed-2d-n4", _bed(4.0, 2), 1_000_000, 20_000),
        _case("bed-2d-n8", _bed(8.0, 2), 1_000_000, 20_000),
        _case("bed-3d-n2", _bed(2.0, 3), 1_000_000, 20_000, needs="3d"),
        _case("bed-2d-n2-sine", _bed(2.0, 2, "sine"), 1_000_000, 20_000, needs="sine"),
    )
}


def machine() -> dict[str, Any]:
    """The machine the figures were measured on: cores, CPU model, OS, Python."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpus": os.cpu_count(), "cpu_model": model, "system": platform.platform(),
            "python": platform.python_version()}


def _skip_reason(case: BenchCase) -> str | None:
    if case.needs is None:
        return None
    from vibrobox.config.features import FEATURES, engine_features

    if case.needs in engine_features():
        return None
    key, shown, _ = FEATURES[case.needs]
    return f"needs {key.split('.')[-1]} = {shown}, which this build of the engine does not run yet"


def run_case(case: BenchCase, quick: bool = False) -> dict[str, Any]:
    """Warm the case up, then time it over its collision budget.

    Returns the case's figures (rates per CPU second of this process), or, for a case whose
    engine feature this build lacks, its name and ``skipped`` with the reason.
    """
    cfg = case.build(quick)
    reason = _skip_reason(case)
    if reason is not None:
        return {"name": case.name, "dimensions": cfg.system.dimensions, "skipped": reason}
    from vibrobox.simulation import Simulation

    sim = Simulation(cfg)
    warmup = cfg.resolved.warmup_seconds
    while not sim.advance(warmup, 1_000_000):
        pass
    budget = case.quick_collisions if quick else case.collisions
    start = sim.counters()
    t0 = sim.time
    chunk = 100_000
    wall0, cpu0 = time.perf_counter(), time.process_time()
    counts = start
    while True:
        done = sim.advance(sim.end_time, chunk)
        counts = sim.counters()
        if done or counts["collisions"] - start["collisions"] >= budget:
            break
    cpu = time.process_time() - cpu0
    wall = time.perf_counter() - wall0
    delta = {k: counts[k] - start[k] for k in counts}
    collisions, events = delta["collisions"], delta["events"]
    simulated = sim.time - t0
    particles = cfg.resolved.particles
    heap = sim.heap_bytes()
    per_particle = sum(v for k, v in heap.items()
                       if k not in ("measurement", "observers", "frames"))
    shares = {name: delta[counter] / events if events else 0.0 for name, counter in EVENT_KINDS}
    shares["other"] = max(0.0, 1.0 - sum(shares.values()))

    def rate(x: float) -> float:
        return x / cpu if cpu > 0 else 0.0

    return {
        "name": case.name,
        "dimensions": cfg.system.dimensions,
        "particles": particles,
        "collisions": collisions,
        "events": events,
        "events_per_collision": events / collisions if collisions else math.inf,
        "event_shares": shares,
        "simulated_seconds": simulated,
        "cpu_seconds": cpu,
        "wall_seconds": wall,
        "collisions_per_second": rate(collisions),
        "events_per_second": rate(events),
        "simulated_seconds_per_cpu_second": rate(simulated),
        "bytes_per_particle": per_particle / particles,
        "heap_bytes": heap,
    }


def run_cases(names: list[str], quick: bool = False,
              on_case: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Runs the named cases; the report: version, machine, quick, and every case's figures."""
    cases = []
    for name in names:
        if on_case is not None:
            on_case(name)
        cases.append(run_case(CASES[name], quick))
    return {"vibrobox_version": __version__, "machine": machine(), "quick": quick,
            "cases": cases}


def compare(report: Mapping[str, Any], baseline: Mapping[str, Any]) -> dict[str, dict[str, float]]:
    """Ratios (this run / baseline) of :data:`RATIO_FIELDS` for every case run in both.

    A case skipped or missing in either run is left out; ``baseline`` must be a report as
    :func:`run_cases` returns it (a ``--json`` run read back), else ``ValueError`` says what is
    wrong with it.
    """
    base_cases = baseline.get("cases") if isinstance(baseline, Mapping) else None
    if not isinstance(base_cases, list):
        raise ValueError("not a vibrobox bench report: it has no list of cases "
                         "(save one with vibrobox bench --json)")
    by_name: dict[str, Mapping[str, Any]] = {}
    for c in base_cases:
        if not isinstance(c, Mapping) or not isinstance(c.get("name"), str):
            raise ValueError("not a vibrobox bench report: a case without a name")
        by_name[c["name"]] = c
    ratios: dict[str, dict[str, float]] = {}
    for case in report["cases"]:
        base = by_name.get(case["name"])
        if base is None or "skipped" in case or "skipped" in base:
            continue
        row = {}
        for field, _ in RATIO_FIELDS:
            new, old = case.get(field), base.get(field)
            if not isinstance(old, int | float) or isinstance(old, bool):
                raise ValueError(f"case {case['name']}: {field} is {old!r} in the baseline, "
                                 f"not a number")
            row[field] = new / old if old else math.inf
        ratios[case["name"]] = row
    return ratios
