"""The vibrobox version string, taken from the compiled engine when it is present."""

from __future__ import annotations


def _find_version() -> str:
    try:
        from vibrobox import _core

        return str(_core.__version__)
    except ImportError:
        pass
    try:
        from importlib.metadata import PackageNotFoundError, version

        return version("vibrobox")
    except (ImportError, PackageNotFoundError):
        return "0+unknown"


__version__ = _find_version()
