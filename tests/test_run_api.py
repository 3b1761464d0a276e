"""The Python API's run contract, with the compiled engine and real processes and signals:
`Simulation.advance` (no hidden event cap, no running past the end), `Simulation.run` with
checkpoints and SIGTERM, the wall time of a resumed run, and the cost estimate."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pandas as pd
import pytest
from support import cli_env, requires_core

import vibrobox as vb
import vibrobox.simulation as simulation

pytestmark = requires_core

_CLOCK = {"wall_seconds", "collisions_per_second", "events_per_second", "partial"}


def _small() -> vb.Config:
    return vb.Config.default().with_overrides(
        {"system.layers": 1.5, "run.warmup_periods": 2, "run.measure_periods": 10})


# ----- advance ------------------------------------------------------------------------------


def test_advance_without_max_events_has_no_hidden_cap(monkeypatch) -> None:
    # The old facade gave the engine at most 50 M events when max_events was None and returned
    # False. With a cap of 500 events per chunk the run (about 4 x 10^4 events) needs dozens
    # of chunks: advance() must still reach the end.
    monkeypatch.setattr(simulation, "_FIRST_CHUNK_EVENTS", 500)
    monkeypatch.setattr(simulation, "_MAX_CHUNK_EVENTS", 500)
    sim = vb.Simulation(_small())
    assert sim.advance() is True
    assert sim.time == sim.end_time
    assert sim.counters()["events"] > 50 * 500
    assert sim.wall_seconds > 0


def test_advance_with_max_events_stops_there() -> None:
    sim = vb.Simulation(_small())
    assert sim.advance(sim.end_time, max_events=5_000) is False
    assert sim.counters()["events"] == 5_000
    assert sim.advance(0.0) is True  # at or before the clock: nothing to do
    assert sim.counters()["events"] == 5_000
    assert sim.advance(0.2) is True and sim.time == 0.2


def test_advance_past_the_end_is_refused() -> None:
    sim = vb.Simulation(_small())
    with pytest.raises(ValueError, match="past the end of the run"):
        sim.advance(sim.end_time + 1.0)
    with pytest.raises(ValueError):
        sim.advance(float("nan"))
    with pytest.raises(ValueError):
        sim.advance(1.0, max_events=-1)
    assert sim.time == 0.0 and sim.counters()["events"] == 0
    assert sim.advance(sim.end_time) is True
    assert sim.run().summary["simulated_seconds"] == sim.end_time


# ----- run: signals and checkpoints in process ----------------------------------------------


def test_run_restores_the_signal_handlers() -> None:
    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    seen = []
    vb.Simulation(_small()).run(
        progress=lambda t, end, rate: seen.append(signal.getsignal(signal.SIGTERM)))
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before
    assert seen and all(h is not before[0] for h in seen), "no SIGTERM handler during the run"


def test_sigterm_during_run_gives_a_partial_result_and_a_checkpoint(tmp_path: Path) -> None:
    path = tmp_path / "state.vbx"
    sim = vb.Simulation(_small().with_overrides({"run.measure_periods": 5000}))
    calls = []

    def progress(t: float, end: float, rate: float) -> None:
        calls.append(t)
        if len(calls) == 2:
            signal.raise_signal(signal.SIGTERM)  # as the cluster would, between two chunks

    result = sim.run(progress=progress, checkpoint=path)
    assert result.partial and result.stopped_by == "SIGTERM"
    assert len(calls) == 2, "the run went on after SIGTERM"
    assert result.checkpoint == path and path.is_file()
    resumed = vb.Simulation.from_checkpoint(path)
    assert resumed.time == sim.time
    assert resumed.wall_seconds == result.summary["wall_seconds"]


def test_run_in_a_thread_installs_no_handler(tmp_path: Path) -> None:
    box: dict = {}
    thread = threading.Thread(target=lambda: box.update(r=vb.Simulation(_small()).run(
        checkpoint=tmp_path / "c.vbx")))
    thread.start()
    thread.join(120)
    assert not box["r"].partial and (tmp_path / "c.vbx").is_file()


def test_periodic_checkpoints_are_written_atomically(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "c.vbx"
    written = []
    real = vb.Simulation.save_checkpoint

    def spy(self, p):
        written.append(self.time)
        return real(self, p)

    monkeypatch.setattr(vb.Simulation, "save_checkpoint", spy)
    monkeypatch.setattr(simulation, "_CHUNK_WALL_SECONDS", 0.02)
    sim = vb.Simulation(_small().with_overrides({"run.measure_periods": 1500}))
    result = sim.run(checkpoint=path, checkpoint_every=0.05)
    assert not result.partial
    assert len(written) >= 3, written  # periodic ones, then the last one at the end
    assert written[-1] == sim.end_time
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.vbx"], "temporary files left"
    with pytest.raises(ValueError):
        sim.run(checkpoint_every=1.0)


def test_a_checkpoint_that_cannot_be_written_does_not_stop_the_run(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("")
    with pytest.warns(simulation.CheckpointWarning, match="could not write the checkpoint"):
        result = vb.Simulation(_small()).run(checkpoint=tmp_path / "file" / "c.vbx")
    assert not result.partial and result.checkpoint is None


# ----- run: a real process killed by SIGTERM -------------------------------------------------

_CONFIG = """
import json, signal, sys
import vibrobox as vb
cfg = vb.Config.default().with_overrides({"system.layers": 1.5, "run.warmup_periods": 20,
    "run.measure_periods": 6000, "run.samples_per_period": 8})
"""

_STOPPED = _CONFIG + textwrap.dedent("""
    result = vb.Simulation(cfg).run(checkpoint=sys.argv[1], checkpoint_every=0.2)
    result.write(sys.argv[2])
    print(json.dumps({"partial": result.partial, "stopped_by": result.stopped_by,
                      "checkpoint": str(result.checkpoint),
                      "sigterm_restored": signal.getsignal(signal.SIGTERM) == signal.SIG_DFL}))
""")

_WHOLE = _CONFIG + "vb.Simulation(cfg).run().write(sys.argv[1])\n"

_CONTINUED = _CONFIG + "vb.Simulation.from_checkpoint(sys.argv[1]).run().write(sys.argv[2])\n"


def _python(code: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=cli_env())


def _physics(run_dir: Path) -> dict:
    summary = json.loads((run_dir / "summary.json").read_text())
    return {k: v for k, v in summary.items() if k not in _CLOCK}


def test_api_run_stopped_by_sigterm_continues_bit_identically(tmp_path: Path) -> None:
    state, cut, whole = tmp_path / "state.vbx", tmp_path / "cut", tmp_path / "whole"
    resumed_dir = tmp_path / "resumed"
    reference = _python(_WHOLE, str(whole))
    proc = _python(_STOPPED, str(state), str(cut))
    deadline = time.monotonic() + 60
    while not state.exists() and proc.poll() is None:
        assert time.monotonic() < deadline, "no checkpoint within 60 s"
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    # The script itself goes on and finishes: SIGTERM only stopped run(), between chunks.
    assert proc.returncode == 0, err
    assert json.loads(out) == {"partial": True, "stopped_by": "SIGTERM",
                               "checkpoint": str(state), "sigterm_restored": True}
    partial = json.loads((cut / "summary.json").read_text())
    assert partial["partial"] is True and partial["simulated_seconds"] < 301.0

    resumed = _python(_CONTINUED, str(state), str(resumed_dir))
    for p in (resumed, reference):
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    assert _physics(resumed_dir) == _physics(whole)
    a = pd.read_parquet(resumed_dir / "timeseries.parquet")
    assert a.equals(pd.read_parquet(whole / "timeseries.parquet"))
    final = json.loads((resumed_dir / "summary.json").read_text())
    assert final["partial"] is False
    assert final["wall_seconds"] > partial["wall_seconds"], "the first session's wall time lost"


# ----- the cost estimate --------------------------------------------------------------------


def test_cost_estimate_is_within_a_factor_of_two_of_the_run() -> None:
    from vibrobox.cost import estimate_cost

    cfg = vb.Config.default().with_overrides({"system.layers": 1.5,
                                              "run.measure_periods": 10000})
    estimate = estimate_cost(cfg, budget=1.0)
    assert not estimate.exact
    assert 0 < estimate.calibration_simulated_seconds < estimate.end_time
    result = vb.Simulation(cfg).run()
    events = result.summary["events"]
    assert events / 2 < estimate.events < events * 2
    assert result.summary["collisions"] / 2 < estimate.collisions < result.summary["collisions"] * 2
    assert estimate.wall_seconds > 0


def test_cost_estimate_of_a_short_run_is_measured() -> None:
    from vibrobox.cost import estimate_cost

    cfg = _small()
    estimate = estimate_cost(cfg, budget=30.0)
    assert estimate.exact
    assert estimate.events == vb.Simulation(cfg).run().summary["events"]
