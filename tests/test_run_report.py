"""Honest run reports: the summary gives the TC-elastic fraction and the share of events that
are no collision, and ``vibrobox run`` warns, in one paragraph on stderr, when the bed is
resting (more than half of its collisions made elastic by the TC model)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from support import requires_core, run_cli

from vibrobox.observables import SUMMARY, summary_keys

pytestmark = requires_core

# A bed at rest: r = 0.5, gravity, a static floor (two fixed walls), a short run.
RESTING = """
[system]
particles = 40
width = 0.05
[boundary]
z = "walls"
[collisions]
law = "constant"
restitution = 0.5
[run]
warmup_seconds = 0.1
measure_seconds = 0.05
sample_interval = 0.001
blocks = 2
"""

# The paper's bed (r(v), f = 20 Hz, A = 25 mm, n = 2), short.
FLUIDISED = """
[run]
warmup_periods = 3
measure_periods = 3
blocks = 3
"""


def _run(tmp_path: Path, text: str) -> tuple[dict, str]:
    config = tmp_path / "bed.toml"
    config.write_text(text)
    out = tmp_path / "out"
    done = run_cli("run", str(config), "--out", str(out))
    assert done.returncode == 0, done.stderr
    return json.loads((out / "summary.json").read_text()), done.stderr


def _check_fractions(summary: dict) -> None:
    assert summary["tc_elastic_fraction"] == (summary["tc_elastic_collisions"]
                                              / summary["collisions"])
    assert summary["bookkeeping_fraction"] == 1 - summary["collisions"] / summary["events"]
    assert 0 <= summary["bookkeeping_fraction"] < 1


def test_a_resting_bed_warns_that_tc_dominates(tmp_path: Path) -> None:
    summary, stderr = _run(tmp_path, RESTING)
    _check_fractions(summary)
    assert summary["tc_elastic_fraction"] > 0.5
    warnings = [line for line in stderr.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1  # one paragraph
    text = warnings[0]
    assert text.startswith("warning: the bed is resting: ")
    assert f"{100 * summary['tc_elastic_fraction']:.1f} % of its collisions" in text
    for words in ("collisions.contact_time = 1e-05 s", "depend on t_c",
                  "piston.amplitude or piston.frequency", "The resting regime and its cost"):
        assert words in text


def test_a_fluidised_paper_bed_gives_no_warning(tmp_path: Path) -> None:
    summary, stderr = _run(tmp_path, FLUIDISED)
    _check_fractions(summary)
    assert summary["tc_elastic_fraction"] < 0.5
    assert "warning" not in stderr
    assert "resting" not in stderr


def test_the_fractions_are_summary_values_of_the_facade() -> None:
    for name in ("tc_elastic_fraction", "bookkeeping_fraction"):
        assert SUMMARY[name].source == "facade" and SUMMARY[name].kind == "value"
        assert name in summary_keys(periodic=False)


@pytest.mark.parametrize(("counts", "tc", "book"), [
    ({"collisions": 0, "events": 0, "tc_elastic_collisions": 0}, math.nan, math.nan),
    ({"collisions": 4, "events": 10, "tc_elastic_collisions": 3}, 0.75, 0.6),
])
def test_the_fractions_of_no_collisions_are_nan(counts: dict, tc: float, book: float) -> None:
    from vibrobox.observables import derived_fractions

    got = derived_fractions(counts)
    for name, want in (("tc_elastic_fraction", tc), ("bookkeeping_fraction", book)):
        assert (math.isnan(got[name]) and math.isnan(want)) or got[name] == want
