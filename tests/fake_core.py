"""A stand-in for the compiled engine, implementing the ``vibrobox._core`` contract with no
physics, so the Python side (facade, writers, CLI) can be tested without the Rust build.

Time advances at a fixed number of events per simulated second; samples and snapshots are
recorded at the requested times; the state is a fixed lattice. Class attributes let a test make
``advance`` raise (a KeyboardInterrupt to test Ctrl-C, an EngineError to test error mapping).
"""

from __future__ import annotations

import json
import math
import types

import numpy as np

__version__ = "0.0.0+fake"


class ConfigError(ValueError):
    pass


class EngineError(RuntimeError):
    pass


class Engine:
    events_per_second = 20_000.0
    #: raise this exception from advance() on the given call number (1-based), if set
    raise_on_call: tuple[int, BaseException] | None = None

    def __init__(self, config_json: str) -> None:
        cfg = json.loads(config_json)
        if cfg["particles"] > 10**7:
            raise ConfigError("particles = too many for the fake engine")
        self.cfg = cfg
        self.time = 0.0
        self.end_time = cfg["warmup_seconds"] + cfg["measure_seconds"]
        self._events = 0
        self._calls = 0
        n = cfg["particles"]
        d, width = cfg["diameter"], cfg["width"]
        per_row = max(1, int(width // (1.1 * d)))
        idx = np.arange(n)
        self._x = (idx % per_row + 0.5) * (width / per_row)
        self._z = (idx // per_row + 0.5) * 1.1 * d
        rng = np.random.default_rng(cfg["seed"])
        angle = rng.uniform(0, 2 * math.pi, n)
        self._vx = cfg["initial_speed"] * np.cos(angle)
        self._vz = cfg["initial_speed"] * np.sin(angle)
        self._omega = np.zeros(n)
        self._samples: list[float] = []
        self._next_sample = 0.0
        self._snapshot_times = list(cfg["snapshot_times"])
        self._snapshots: list[dict] = []

    def _piston_z(self, t: float) -> float:
        a, f = self.cfg["amplitude"], self.cfg["frequency"]
        if a == 0 or f == 0:
            return 0.0
        t0 = 1 / (4 * f)
        s = (t + t0) % (4 * t0) - t0
        if s <= t0:
            return a / 2 * (s / t0) ** 2 - a
        return -a / 2 * ((s - 2 * t0) / t0) ** 2

    def advance(self, until: float, max_events: int) -> bool:
        self._calls += 1
        if self.raise_on_call is not None and self._calls == self.raise_on_call[0]:
            raise self.raise_on_call[1]
        target = min(until, self.end_time)
        reachable = self.time + max_events / self.events_per_second
        new_time = min(target, reachable)
        self._events += int(round((new_time - self.time) * self.events_per_second))
        while self._snapshot_times and self._snapshot_times[0] <= new_time:
            t = self._snapshot_times.pop(0)
            self.time = t
            self._snapshots.append(self.snapshot())
        while self._next_sample <= new_time + 1e-15:
            self._samples.append(self._next_sample)
            self._next_sample = len(self._samples) * self.cfg["sample_interval"]
        self.time = new_time
        return new_time >= target

    def counters(self) -> dict:
        collisions = self._events // 2
        return {"events": self._events, "collisions": collisions,
                "pair_collisions": collisions // 2, "piston_collisions": collisions // 4,
                "lid_collisions": collisions // 8, "wall_collisions": 0,
                "tc_elastic_collisions": 0, "cell_crossings": self._events // 2,
                "stale_events": 0}

    def summary(self) -> dict:
        out: dict = {}
        for key in ("lid_pressure", "lid_collision_rate", "lid_impulse", "piston_pressure",
                    "piston_collision_rate", "piston_impulse", "temperature",
                    "rotational_temperature", "power_injected", "power_dissipated"):
            out[key] = 1.0
            out[f"{key}_err"] = 0.1
        out["rotational_temperature_err"] = float("nan")
        if self.cfg["boundary"] == "periodic":
            out["virial_pressure"] = 1.0
            out["virial_pressure_err"] = 0.1
        c = self.counters()
        out.update(particles=self.cfg["particles"], pair_collisions=c["pair_collisions"],
                   collisions=c["collisions"], tc_elastic_collisions=0, events=c["events"],
                   simulated_seconds=self.time,
                   measured_seconds=max(0.0, self.time - self.cfg["warmup_seconds"]))
        return out

    def timeseries(self) -> dict:
        t = np.asarray(self._samples, dtype=np.float64)
        n = t.size
        f = self.cfg["frequency"]
        return {"time": t, "piston_phase": (t * f) % 1.0 if f else np.zeros(n),
                "piston_z": np.array([self._piston_z(x) for x in t]),
                "kinetic_energy": np.ones(n), "rotational_energy": np.zeros(n),
                "potential_energy": np.ones(n), "pair_collisions": np.arange(n, dtype=np.int64),
                "lid_momentum": np.zeros(n), "piston_momentum": np.zeros(n),
                "measuring": t >= self.cfg["warmup_seconds"]}

    def profiles(self) -> dict:
        bins = self.cfg["profile_bins"]
        phases = self.cfg["phase_bins"]
        z = (np.arange(bins) + 0.5) * self.cfg["height"] / bins
        return {"z": z, "density": np.ones(bins), "kinetic_energy": np.ones(bins),
                "phase": (np.arange(phases) + 0.5) / phases if phases else np.zeros(0),
                "phase_density": np.ones((phases, bins)),
                "phase_kinetic_energy": np.ones((phases, bins))}

    def snapshot(self) -> dict:
        return {"x": self._x.copy(), "z": self._z.copy(), "vx": self._vx.copy(),
                "vz": self._vz.copy(), "omega": self._omega.copy(), "time": self.time,
                "piston_z": self._piston_z(self.time)}

    def snapshots(self) -> list:
        return list(self._snapshots)

    def check(self) -> None:
        return None

    def memory_bytes(self) -> int:
        return 200 * self.cfg["particles"]

    def save_checkpoint(self) -> bytes:
        """The stand-in's whole state (pickled; the real engine writes its own format)."""
        import pickle

        return pickle.dumps(self.__dict__)

    @staticmethod
    def load_checkpoint(data: bytes) -> Engine:
        import pickle

        engine = Engine.__new__(Engine)
        engine.__dict__.update(pickle.loads(data))
        return engine


def module() -> types.ModuleType:
    """This module, fresh: class attributes reset."""
    Engine.raise_on_call = None
    Engine.events_per_second = 20_000.0
    import sys

    return sys.modules[__name__]
