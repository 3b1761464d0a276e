"""Shared pytest setup: the ``--runslow`` option, the fake engine fixture, and an import path
that finds the package in ``python/`` when it has not been installed."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

try:
    import vibrobox  # noqa: F401
except ImportError:
    sys.path.insert(0, str(ROOT / "python"))


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--runslow", action="store_true", default=False,
                     help="also run the tests marked slow (long validation runs)")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--runslow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def fake_engine(monkeypatch: pytest.MonkeyPatch):
    """Make vibrobox.Simulation use the pure-Python stand-in engine of tests/fake_core.py."""
    import fake_core

    import vibrobox.simulation

    module = fake_core.module()
    monkeypatch.setattr(vibrobox.simulation, "_load_core", lambda: module)
    yield module
    module.Engine.raise_on_call = None


@pytest.fixture
def root() -> Path:
    """The repository root."""
    return ROOT
