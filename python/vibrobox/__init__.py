"""vibrobox: event-driven simulation of inelastic hard disks in a box shaken by a piston.

The engine is written in Rust (``vibrobox._core``); this package is the user's side::

    import vibrobox as vb

    cfg = vb.Config.from_toml("examples/paper_bed.toml").with_overrides({"system.layers": 3})
    result = vb.Simulation(cfg).run()
    print(result.summary["lid_pressure"], result.summary["lid_pressure_err"])

A run's output directory is read back with ``vb.load_run(DIR)`` (a :class:`Result`), a sweep
(many configs, run in parallel) with ``vb.load_sweep(DIR)``.

Configuration errors raise :class:`ConfigError`, engine failures :class:`EngineError` (a refused
checkpoint :class:`CheckpointError`, a watchdog stall :class:`StallError`), whichever side detects
them.
"""

from vibrobox._version import __version__
from vibrobox.config import Config
from vibrobox.errors import (
    CheckpointError,
    ConfigError,
    EngineError,
    OutputExistsError,
    StallError,
)

__all__ = [
    "CheckpointError",
    "Config",
    "ConfigError",
    "EngineError",
    "OutputExistsError",
    "Result",
    "Simulation",
    "StallError",
    "SweepSpec",
    "__version__",
    "load_run",
    "load_sweep",
    "run_sweep",
]


def __getattr__(name: str):
    # The facade imports numpy and pandas; load it on first use so `vibrobox --version` and
    # config validation stay quick.
    if name in ("Simulation", "Result"):
        from vibrobox import simulation

        return getattr(simulation, name)
    if name == "load_run":
        from vibrobox import result

        return result.load_run
    if name in ("SweepSpec", "load_sweep", "run_sweep"):
        from vibrobox import sweep

        return getattr(sweep, name)
    raise AttributeError(f"module 'vibrobox' has no attribute {name!r}")
