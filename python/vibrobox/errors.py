"""The two exception classes users catch.

Every invalid configuration value, whether it is caught by the Python-side validation or by the
engine, surfaces as :class:`ConfigError`; every failure of a running simulation (watchdog stall,
broken invariant, internal panic) surfaces as :class:`EngineError`. The compiled engine defines
its own classes of the same names (``vibrobox._core.ConfigError`` and
``vibrobox._core.EngineError``); :mod:`vibrobox.simulation` converts them to these at the boundary,
so ``except vibrobox.ConfigError`` catches both kinds.
"""

from __future__ import annotations

__all__ = ["ConfigError", "EngineError", "OutputExistsError"]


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
    """The engine stopped: a watchdog stall, a violated invariant or an internal error."""


class OutputExistsError(FileExistsError):
    """The output directory exists and is not empty (pass ``force=True`` to replace it)."""
