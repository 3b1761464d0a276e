"""The exception classes users catch.

Every invalid configuration value, whether it is caught by the Python-side validation or by the
engine, surfaces as :class:`ConfigError`; every failure of a simulation (watchdog stall, broken
invariant, refused checkpoint, internal panic) surfaces as :class:`EngineError`, or one of its
two subclasses when it matters what went wrong: :class:`CheckpointError` (a checkpoint file that
cannot be continued) and :class:`StallError` (the watchdog). The compiled engine defines its own
classes (``vibrobox._core.ConfigError``, ``EngineError``, ``CheckpointError``, ``StallError``,
``InternalError``); :mod:`vibrobox.simulation` converts them to these at the boundary, by type
and from their attributes, so ``except vibrobox.ConfigError`` catches both kinds.
"""

from __future__ import annotations

__all__ = ["CheckpointError", "ConfigError", "EngineError", "OutputExistsError", "StallError"]


class ConfigError(ValueError):
    """An invalid configuration.

    The message names the dotted key, the value given and what is allowed, one problem per line,
    e.g. ``system.diameter = -0.002: must be > 0``.

    Attributes:
        problems: ``(key, message)`` pairs, one per problem; ``key`` is the dotted config key
            (empty for problems that concern the whole file, such as a TOML syntax error).
    """

    def __init__(self, message: str, problems: list[tuple[str, str]] | None = None) -> None:
        super().__init__(message)
        self.problems: list[tuple[str, str]] = problems if problems is not None else [("", message)]

    @property
    def keys(self) -> list[str]:
        """The dotted keys named by the problems."""
        return [key for key, _ in self.problems]


class EngineError(RuntimeError):
    """The engine stopped: a watchdog stall, a violated invariant, a refused checkpoint or an
    internal error."""


class CheckpointError(EngineError):
    """A checkpoint file cannot be continued: not a vibrobox checkpoint, another format or
    version, damaged (the checksum does not match) or inconsistent. The message names the file
    and what is wrong."""


class StallError(EngineError):
    """The watchdog fired: events kept happening without simulated time advancing (inelastic
    collapse: without the TC model, a contact time ``collisions.contact_time`` > 0 usually
    cures it; with it on, the message says what else to change).

    Attributes:
        time: simulated time at which the stall was detected [s].
        events: events counted inside the window.
        window: the window of simulated time [s] (``run.watchdog_seconds``).
        contact_time: the run's TC contact time t_c [s] (0: the TC model was off).
    """

    def __init__(self, message: str, *, time: float, events: int, window: float,
                 contact_time: float = 0.0) -> None:
        super().__init__(message)
        self.time = time
        self.events = events
        self.window = window
        self.contact_time = contact_time


class OutputExistsError(FileExistsError):
    """The output directory exists and is not empty (pass ``force=True`` to replace it)."""
