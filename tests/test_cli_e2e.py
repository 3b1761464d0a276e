"""End to end: `vibrobox run` in a subprocess with the compiled engine, on every example config.

These are the tests that keep the documented examples from rotting: each file in examples/ must
run and write every output file.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pandas as pd
import pytest
from support import ROOT, cli_env, requires_core, run_cli

import vibrobox as vb
from vibrobox._compat import tomllib
from vibrobox.config.features import engine_features, features_used
from vibrobox.io.writers import OUTPUT_FILES

pytestmark = requires_core

EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))


def test_there_are_examples() -> None:
    assert {p.name for p in EXAMPLES} >= {"paper_bed.toml", "fig3_rv.toml", "fig3_r07.toml",
                                          "elastic_periodic.toml", "bed_3d.toml",
                                          "sine_bed.toml", "walled_bed.toml",
                                          "brazil_nut.toml"}


@pytest.mark.parametrize("example", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_and_writes_every_file(example: Path, tmp_path: Path) -> None:
    # An example of engine v2 (examples/bed_3d.toml, sine_bed.toml) waits for its feature.
    missing = [f for f in features_used(vb.Config.from_toml(example).engine_config())
               if f not in engine_features()]
    if missing:
        pytest.skip(f"this build of the engine lacks {', '.join(missing)} (vibrobox._core "
                    f"refuses a config that asks for it); the example runs once it has them")
    out = tmp_path / "out"
    proc = run_cli("run", str(example), "--out", str(out), "--quiet", timeout=240)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    for name in OUTPUT_FILES:
        assert (out / name).is_file(), name

    cfg = vb.Config.from_toml(example)
    written = vb.Config.from_toml(out / "config.toml")
    assert written.engine_config() == cfg.engine_config()
    assert tomllib.loads((out / "config.toml").read_text())["vibrobox_version"] == vb.__version__

    summary = json.loads((out / "summary.json").read_text())
    assert summary["partial"] is False
    assert summary["seed"] == cfg.seed
    assert summary["particles"] == cfg.resolved.particles
    assert summary["collisions"] > 0
    assert summary["measured_seconds"] == pytest.approx(cfg.resolved.measure_seconds)

    series = pd.read_parquet(out / "timeseries.parquet")
    assert {"time", "kinetic_energy", "measuring"} <= set(series.columns)
    assert len(series) > 0
    profiles = pd.read_parquet(out / "profiles.parquet")
    assert list(profiles.columns) == ["species", "z", "density", "kinetic_energy"]
    # The rows of all particles, then (a mixture) those of each species.
    species = [sp["name"] for sp in cfg.resolved.species]
    assert list(dict.fromkeys(profiles["species"])) == ["all", *species]
    assert len(profiles) == cfg.output.profile_bins * (1 + len(species))
    phase = pd.read_parquet(out / "profiles_phase.parquet")
    assert len(phase) == cfg.resolved.phase_bins * cfg.output.profile_bins

    k = cfg.output.snapshots
    if k:
        index = ET.parse(out / "snapshots.pvd").getroot()
        sets = index.findall("Collection/DataSet")
        frames = [d for d in sets if d.get("part") == "0"]
        assert len(frames) == k
        for d in sets:
            ET.parse(out / d.get("file"))
        times = [float(d.get("timestep")) for d in frames]
        assert times == pytest.approx(list(cfg.resolved.snapshot_times))
    else:
        assert not (out / "snapshots.pvd").exists()


def test_bad_config_exits_2_naming_the_key(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[collisions]\nr0 = 1.5\n")
    proc = run_cli("run", str(bad), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    assert "collisions.r0 = 1.5: must be in (0, 1]" in proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    assert not (tmp_path / "out").exists()


def test_bad_override_exits_2(tmp_path: Path) -> None:
    proc = run_cli("run", "--out", str(tmp_path / "out"), "--set", "system.diameter=-0.002")
    assert proc.returncode == 2
    assert "system.diameter = -0.002: must be > 0" in proc.stderr


def test_existing_output_dir_is_not_overwritten(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.txt").write_text("a week of computing")
    proc = run_cli("run", str(ROOT / "examples" / "elastic_periodic.toml"), "--out", str(out))
    assert proc.returncode == 2
    assert "--force" in proc.stderr
    assert [p.name for p in out.iterdir()] == ["results.txt"]
    assert (out / "results.txt").read_text() == "a week of computing"


def test_version() -> None:
    proc = run_cli("--version")
    assert proc.returncode == 0 and vb.__version__ in proc.stdout


def test_bench_quick_json() -> None:
    """`vibrobox bench` in a subprocess: two of its cases, JSON on stdout."""
    proc = run_cli("bench", "--json", "--quick", "--case", "gas-2d-1000", "--case", "bed-2d-n4",
                   timeout=240)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    cases = {c["name"]: c for c in report["cases"]}
    assert set(cases) == {"gas-2d-1000", "bed-2d-n4"}
    for case in cases.values():
        assert case["collisions_per_second"] > 0
        assert case["events_per_second"] >= case["collisions_per_second"]
        assert case["bytes_per_particle"] > 0
        assert case["simulated_seconds_per_cpu_second"] > 0
    assert cases["gas-2d-1000"]["particles"] == 1_000
    assert cases["bed-2d-n4"]["particles"] == 400


def test_ctrl_c_stops_the_run_and_writes_partial_results(tmp_path: Path) -> None:
    out = tmp_path / "out"
    # A long run whose 10 000 blocks each last 10 periods, so some complete before Ctrl-C.
    args = [sys.executable, "-m", "vibrobox", "run", "--out", str(out), "--log-every", "0.2",
            "--set", "run.measure_periods=100000", "--set", "run.blocks=10000"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=cli_env(),
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # Ctrl-C once the run is running (its first progress line), not after a guessed delay:
    # on a loaded machine start-up alone can take seconds.
    assert proc.stderr is not None
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if line.startswith("progress:"):
            break
    else:
        raise AssertionError("the run never reported progress: " + "".join(seen))
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    started = time.monotonic()
    _, rest = proc.communicate(timeout=60)
    stderr = "".join(seen) + rest
    assert time.monotonic() - started < 10
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["partial"] is True
    assert 0 < summary["simulated_seconds"] < 5002.5
    for name in OUTPUT_FILES:
        assert (out / name).is_file()
