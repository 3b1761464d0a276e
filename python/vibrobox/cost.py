"""What a run will cost, measured rather than guessed: a short timed calibration run.

:func:`estimate_cost` builds the simulation (the engine places the disks, which for a big bed
is itself measurable work) and runs it for a small wall-time budget from t = 0. The rates
measured over the second half of that calibration (the first chunks are the bed falling from
its random start) are extrapolated linearly to the whole run:

- events expected = events per simulated second x ``end_time``, the same for collisions;
- wall time = wall seconds per simulated second x ``end_time`` + the set-up time.

The estimate is honest about its limits: it extrapolates from the start of the warm-up, so a
bed that later fluidises, packs or collapses collides at another rate, and the wall time
depends on the machine's load. Expect it within a factor of about two; it is exact only when
the calibration reaches the end of the run (a short run). Nothing is written to disk.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vibrobox.config import Config

__all__ = ["CALIBRATION_SECONDS", "CostEstimate", "estimate_cost"]

#: The wall-time budget of the calibration run [s].
CALIBRATION_SECONDS = 2.0


@dataclass(frozen=True)
class CostEstimate:
    """The expected cost of a run, from a calibration run.

    Attributes:
        end_time: simulated seconds the run covers (warm-up plus measurement).
        setup_seconds: wall time to build the engine (placing the disks).
        calibration_wall_seconds: wall time of the calibration run.
        calibration_simulated_seconds: simulated time it covered.
        calibration_events: events it processed.
        rate_from: simulated time from which the rates were measured (the second half of the
            calibration).
        events: events expected for the whole run.
        collisions: collisions expected for the whole run.
        wall_seconds: wall time expected for the whole run (set-up included).
        memory_bytes: memory the engine holds after the calibration.
        exact: the calibration ran the whole run, so the numbers are measured, not
            extrapolated.
    """

    end_time: float
    setup_seconds: float
    calibration_wall_seconds: float
    calibration_simulated_seconds: float
    calibration_events: int
    rate_from: float
    events: float
    collisions: float
    wall_seconds: float
    memory_bytes: int
    exact: bool


def estimate_cost(config: Config | str | Path | Mapping[str, Any] | None = None, *,
                  budget: float = CALIBRATION_SECONDS) -> CostEstimate:
    """Estimate what running ``config`` costs, from a calibration run of about ``budget``
    seconds of wall time (see the module docstring for how, and how far to trust it).

    Raises:
        ConfigError: the config is invalid.
        EngineError: the engine failed during the calibration.
    """
    from vibrobox.simulation import Simulation

    started = time.perf_counter()
    sim = Simulation(config)
    setup = time.perf_counter() - started
    end = sim.end_time
    # (wall, simulated time, events, collisions) after each chunk.
    marks = [(0.0, sim.time, 0, 0)]
    chunk = 2_000
    t0 = time.perf_counter()
    done = sim.time >= end
    while not done:
        done = sim.advance(end, chunk)
        counters = sim.counters()
        wall = time.perf_counter() - t0
        marks.append((wall, sim.time, counters["events"], counters["collisions"]))
        if wall >= budget:
            break
        chunk = min(chunk * 2, 1_000_000)
    wall, t, events, collisions = marks[-1]
    if done:
        return CostEstimate(end_time=end, setup_seconds=setup, calibration_wall_seconds=wall,
                            calibration_simulated_seconds=t, calibration_events=events,
                            rate_from=0.0, events=float(events), collisions=float(collisions),
                            wall_seconds=setup + wall, memory_bytes=sim.memory_bytes(),
                            exact=True)
    # The rates over the second half of the calibration (by wall time), or over all of it
    # when a single chunk took the whole budget.
    base = next((m for m in marks if m[0] >= wall / 2 and m is not marks[-1]), marks[0])
    span = t - base[1]
    if not span > 0:
        base, span = marks[0], t - marks[0][1]
    if not span > 0:
        # The clock did not move at all: nothing to extrapolate from.
        per_second = float("inf")
        return CostEstimate(end_time=end, setup_seconds=setup, calibration_wall_seconds=wall,
                            calibration_simulated_seconds=t, calibration_events=events,
                            rate_from=base[1], events=per_second, collisions=per_second,
                            wall_seconds=per_second, memory_bytes=sim.memory_bytes(),
                            exact=False)
    events_rate = (events - base[2]) / span
    collisions_rate = (collisions - base[3]) / span
    wall_rate = (wall - base[0]) / span
    remaining = end - t
    return CostEstimate(
        end_time=end, setup_seconds=setup, calibration_wall_seconds=wall,
        calibration_simulated_seconds=t, calibration_events=events, rate_from=base[1],
        events=events + events_rate * remaining,
        collisions=collisions + collisions_rate * remaining,
        wall_seconds=setup + wall + wall_rate * remaining,
        memory_bytes=sim.memory_bytes(), exact=False)
