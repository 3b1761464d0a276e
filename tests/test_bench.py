"""`vibrobox bench`: every case of issue 9 with every figure, and --baseline's ratios. Nothing
here is timed: the quick budgets only check that each case runs and reports what it should."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from support import requires_core
from typer.testing import CliRunner

from vibrobox.bench import CASES, EVENT_KINDS, RATIO_FIELDS, compare
from vibrobox.cli import app
from vibrobox.config.features import engine_features

pytestmark = requires_core
runner = CliRunner()

FIGURES = ("dimensions", "particles", "collisions", "events", "events_per_collision",
           "event_shares", "simulated_seconds", "cpu_seconds", "wall_seconds",
           "collisions_per_second", "events_per_second", "simulated_seconds_per_cpu_second",
           "bytes_per_particle", "heap_bytes")


@pytest.fixture(scope="module")
def report() -> dict[str, Any]:
    res = runner.invoke(app, ["bench", "--json", "--quick"])
    assert res.exit_code == 0, res.output
    data: dict[str, Any] = json.loads(res.stdout)
    return data


def test_every_case_is_run_with_every_figure(report: dict[str, Any]) -> None:
    assert [c["name"] for c in report["cases"]] == list(CASES)
    assert report["quick"] is True and report["machine"]["cpus"] >= 1
    assert report["machine"]["cpu_model"]
    for case in report["cases"]:
        if "skipped" in case:
            continue
        for key in FIGURES:
            assert key in case, (case["name"], key)
        assert case["collisions"] >= CASES[case["name"]].quick_collisions
        assert case["events_per_collision"] == pytest.approx(case["events"] / case["collisions"])
        assert set(case["event_shares"]) == {name for name, _ in EVENT_KINDS} | {"other"}
        assert sum(case["event_shares"].values()) == pytest.approx(1.0)
        collisions = sum(case["event_shares"][k] for k in
                         ("pair_collision", "piston_collision", "lid_collision"))
        assert collisions == pytest.approx(1 / case["events_per_collision"])
        assert case["collisions_per_second"] > 0 and case["simulated_seconds_per_cpu_second"] > 0
        heap = case["heap_bytes"]
        assert set(heap) == {"particles", "stamps", "slots", "grid", "calendar", "measurement",
                             "observers", "frames"}
        per_particle = sum(v for k, v in heap.items()
                           if k not in ("measurement", "observers", "frames"))
        assert case["bytes_per_particle"] == pytest.approx(per_particle / case["particles"])
    gas = {c["name"]: c for c in report["cases"]}
    # No pistons or lids in the periodic gases; the beds collide with both.
    assert gas["gas-2d-1000"]["event_shares"]["piston_collision"] == 0.0
    assert gas["bed-2d-n1"]["event_shares"]["piston_collision"] > 0.0


def test_3d_cases_are_skipped_only_while_the_engine_lacks_3d(report: dict[str, Any]) -> None:
    three_d = [c for c in report["cases"] if c["dimensions"] == 3]
    assert [c["name"] for c in three_d] == ["gas-3d-10976", "bed-3d-n2"]
    for case in three_d:
        if "3d" in engine_features():
            assert "skipped" not in case, case
            assert case["particles"] > 0
        else:
            assert "needs dimensions = 3" in case["skipped"]
    assert all("skipped" not in c for c in report["cases"] if c["dimensions"] == 2)


def test_baseline_prints_the_ratios_against_a_saved_run(report: dict[str, Any],
                                                         tmp_path: Path) -> None:
    """--baseline divides this run's figures by the saved run's, case by case (here a saved
    run whose rates are halved and whose memory is doubled; the rates of two runs differ, so
    the expected ratios are computed from the new run's own figures)."""
    base = json.loads(json.dumps(report))
    for case in base["cases"]:
        if "skipped" not in case:
            case["collisions_per_second"] /= 2
            case["bytes_per_particle"] *= 2
    saved = tmp_path / "base.json"
    saved.write_text(json.dumps(base))
    res = runner.invoke(app, ["bench", "--json", "--quick", "--case", "gas-2d-1000",
                              "--case", "bed-2d-n1", "--baseline", str(saved)])
    assert res.exit_code == 0, res.output
    new = json.loads(res.stdout)
    ratios = new["baseline"]["ratios"]
    assert set(ratios) == {"gas-2d-1000", "bed-2d-n1"}
    old = {c["name"]: c for c in base["cases"]}
    for case in new["cases"]:
        row = ratios[case["name"]]
        assert set(row) == {f for f, _ in RATIO_FIELDS}
        for field, _ in RATIO_FIELDS:
            assert row[field] == pytest.approx(case[field] / old[case["name"]][field])
        # The same engine and config: the same bytes.
        assert row["bytes_per_particle"] == pytest.approx(0.5)
    table = runner.invoke(app, ["bench", "--quick", "--case", "gas-2d-1000",
                                "--baseline", str(saved)])
    assert table.exit_code == 0, table.output
    assert f"this run / {saved}" in " ".join(table.output.split())


def test_compare_leaves_out_cases_missing_or_skipped_in_either_run() -> None:
    def case(name: str, rate: float) -> dict[str, Any]:
        return {"name": name, "collisions_per_second": rate, "events_per_second": 2 * rate,
                "events_per_collision": 2.0, "simulated_seconds_per_cpu_second": rate / 10,
                "bytes_per_particle": 100.0}

    new = {"cases": [case("a", 3.0), case("b", 1.0), {"name": "c", "skipped": "no 3D"}]}
    old = {"cases": [case("a", 1.5), {"name": "b", "skipped": "no 3D"}, case("c", 1.0)]}
    assert compare(new, old) == {"a": {"collisions_per_second": 2.0, "events_per_second": 2.0,
                                       "events_per_collision": 1.0,
                                       "simulated_seconds_per_cpu_second": 2.0,
                                       "bytes_per_particle": 1.0}}
    zero = {"cases": [{**case("a", 0.0), "bytes_per_particle": 0.0}]}
    assert math.isinf(compare(new, zero)["a"]["collisions_per_second"])
    with pytest.raises(ValueError, match="no list of cases"):
        compare(new, {"name": "a"})
    with pytest.raises(ValueError, match="collisions_per_second is 'fast' in the baseline"):
        compare(new, {"cases": [{**case("a", 1.0), "collisions_per_second": "fast"}]})


@pytest.mark.parametrize("content, message", [
    ("{", "not JSON"),
    ("[1, 2]", "not a vibrobox bench report"),
    ('{"cases": 3}', "no list of cases"),
])
def test_a_bad_baseline_is_refused_naming_the_file(tmp_path: Path, content: str,
                                                   message: str) -> None:
    path = tmp_path / "base.json"
    path.write_text(content)
    res = runner.invoke(app, ["bench", "--quick", "--case", "bed-2d-n1", "--baseline", str(path)])
    assert res.exit_code == 2
    text = " ".join(res.output.split())
    assert f"--baseline {path}" in text and message in text


def test_a_missing_baseline_is_refused_before_anything_runs(tmp_path: Path) -> None:
    res = runner.invoke(app, ["bench", "--case", "gas-2d-100000",
                              "--baseline", str(tmp_path / "nope.json")])
    assert res.exit_code == 2
    assert "cannot read it" in " ".join(res.output.split())
