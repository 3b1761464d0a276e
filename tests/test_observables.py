"""One table of names (item 11): every summary value and counter a real run reports is described
by ``vibrobox._core.observables()`` (or by the facade's few additions, vibrobox.observables),
and every list of those names in the package is built from it, none written by hand."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import vibrobox as vb
from vibrobox import _core
from vibrobox import observables as obs

PACKAGE = Path(vb.__file__).parent

SHORT = {"system": {"layers": 1.0}, "run": {"warmup_periods": 1, "measure_periods": 2,
                                            "samples_per_period": 8, "blocks": 4}}
GAS = {"boundary": {"z": "periodic", "height": 0.03}, "system": {"particles": 60, "gravity": 0.0,
                                                                 "width": 0.03},
       "piston": {"amplitude": 0.0},
       "collisions": {"law": "constant", "restitution": 1.0, "contact_time": 0.0},
       "run": {"warmup_seconds": 0.01, "measure_seconds": 0.02, "sample_interval": 0.002,
               "blocks": 4}}


OBSERVED = {**SHORT, "output": {"velocity_histograms": True, "fields": [4, 2]}}


@pytest.mark.parametrize("config, periodic, velocities",
                         [(SHORT, False, False), (GAS, True, False), (OBSERVED, False, True)],
                         ids=["piston-lid", "periodic", "velocity-histograms"])
def test_every_key_of_a_real_run_is_described(config, periodic, velocities) -> None:
    result = vb.Simulation(config).run()
    assert set(result.summary) == obs.summary_keys(periodic=periodic, velocities=velocities)
    for key in result.summary:
        base = key.removesuffix("_err")
        assert key in obs.SUMMARY or obs.SUMMARY[base].kind == "mean", key
    assert list(result.counters) == list(obs.counter_names())
    for name in obs.count_names("any"):
        assert isinstance(result.summary[name], int), name


def test_the_engine_table_is_the_source() -> None:
    engine = _core.observables()
    assert [o.name for o in obs.OBSERVABLES if o.source == "engine"] == [o["name"] for o in engine]
    assert {o.kind for o in obs.OBSERVABLES if o.source == "engine"} <= {"mean", "count", "value"}
    # The facade adds names of its own, never one of the engine's.
    assert not {o.name for o in obs.FACADE} & {o["name"] for o in engine}


def test_the_package_lists_derive_from_the_table() -> None:
    from vibrobox.cli.run import _summary_table
    from vibrobox.sweep import table

    assert set(table.SUMMARY_COLUMNS) == obs.summary_keys(periodic=True, velocities=True,
                                                          dimensions=3) - {"seed"}
    assert set(obs.count_names()) <= table._INT_COLUMNS
    summary = vb.Simulation(SHORT).run().summary
    rows = _summary_table(summary).columns[0]._cells
    shown = {str(cell).split(" ")[0] for cell in rows}
    assert shown == {k for k in summary if k in obs.SUMMARY and obs.SUMMARY[k].kind in
                     ("mean", "count", "value") and obs.SUMMARY[k].source == "engine"} | {
        "tc_elastic_fraction", "bookkeeping_fraction", "wall_seconds", "collisions_per_second",
        "events_per_second"}


NAMES = {o["name"] for o in _core.observables()} | {o.name for o in obs.FACADE}


def hand_written_lists(source: str, filename: str = "<source>") -> list[tuple[int, list[str]]]:
    """The literal lists (tuples, sets) in ``source`` that are mostly observable names, three or
    more of them: each as its line and the names. An element may be a tuple whose first item is
    the name (``("lid_pressure", "N/m")``)."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if not isinstance(node, (ast.Tuple, ast.List, ast.Set)):
            continue
        strings = []
        for e in node.elts:
            if isinstance(e, (ast.Tuple, ast.List)) and e.elts:
                e = e.elts[0]
            if isinstance(e, ast.Constant) and isinstance(e.value, str):
                strings.append(e.value)
        names = sorted({s for s in strings if s in NAMES})
        if len(names) >= 3 and 2 * len(names) >= len(strings):
            found.append((node.lineno, names))
    return found


def test_no_hand_written_list_of_observables_in_the_package() -> None:
    """A literal list (tuple, set, dict keys) naming three or more observables is a second copy
    of the table; build it from vibrobox.observables instead."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "observables.py":
            continue
        for line, names in hand_written_lists(path.read_text(), str(path)):
            found.append(f"{path.relative_to(PACKAGE)}:{line}: {names}")
    assert not found, "\n".join(found)


def test_the_scan_finds_the_lists_it_replaced() -> None:
    """The lists this test replaced are found by it (so it would catch a new one)."""
    old_cli = """for key, unit in (("lid_pressure", "N/m"), ("lid_collision_rate", "1/s"),
                      ("lid_impulse", "kg m/s"), ("temperature", "J")): pass"""
    old_runner = """counts = ["events", "collisions", "pair_collisions", "lid_collisions"]"""
    assert hand_written_lists(old_cli) and hand_written_lists(old_runner)
