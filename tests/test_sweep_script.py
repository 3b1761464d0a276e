"""`vb.run_sweep` from a plain script, without ``if __name__ == "__main__":``: the worker
processes (the process pool's, the LocalCluster's) must not run the script again
(multiprocessing's spawn and forkserver methods import the main module in each). Real scripts
run by a real Python process."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from support import cli_env, requires_core

pytestmark = requires_core

SCRIPT = """
import sys
from pathlib import Path

import vibrobox as vb
from vibrobox.sweep import SweepSpec

here = Path(__file__).resolve().parent
with open(here / "ran.txt", "a") as f:  # one line each time this file is executed
    f.write("ran\\n")
spec = SweepSpec.from_dict({
    "name": "plain",
    "set": {"run.warmup_periods": 2.0, "run.measure_periods": 10.0, "run.blocks": 4,
            "system.layers": 1.0},
    "grid": {"piston.frequency": [15.0, 25.0]},
})
report, table = vb.run_sweep(spec, here / "out", workers=2, executor=EXECUTOR)
print("executor", report.executor)
print("statuses", ",".join(table["status"]))
print("main spec restored", sys.modules["__main__"].__spec__ is SPEC_BEFORE)
"""


@pytest.mark.parametrize("executor", ["processes", "dask"])
@pytest.mark.parametrize("how", ["script", "module"])
def test_run_sweep_from_a_script_without_a_main_guard(tmp_path: Path, how: str,
                                                      executor: str) -> None:
    code = SCRIPT.replace("import sys\n", "import sys\nSPEC_BEFORE = sys.modules['__main__']"
                                          ".__spec__\n", 1).replace("EXECUTOR", repr(executor))
    (tmp_path / "plain_sweep.py").write_text(code)
    args = ["plain_sweep.py"] if how == "script" else ["-m", "plain_sweep"]
    proc = subprocess.run([sys.executable, *args], cwd=tmp_path, env=cli_env(),
                          capture_output=True, text=True, timeout=300)
    output = proc.stdout + proc.stderr
    assert proc.returncode == 0, output
    assert "Traceback" not in output
    assert "statuses done,done" in proc.stdout
    assert f"executor {executor}" in proc.stdout
    assert "main spec restored True" in proc.stdout
    # The workers did not execute the script: it ran once, in its own process.
    assert (tmp_path / "ran.txt").read_text() == "ran\n"
