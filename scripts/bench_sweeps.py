"""What a sweep costs beyond its runs: start-up, per-point overhead, and the client's memory.

Each measurement is a real ``vibrobox sweep`` process (``python -m vibrobox sweep ... --quiet``)
on tiny points (5 disks, 0.6 piston periods: well under a millisecond of engine time each), so
that what is measured is the sweep machinery, not the physics (``--size medium``: points with
0.4 MB of files, for the per-point measurement):

- start-up: the wall time of a 1-point sweep, from the process's start to its exit;
- per-point overhead, for each executor: ``(W * (wall_N - wall_1) - sum of the N runs' engine
  wall time) / (N - 1)`` for a sweep of N points on W workers; it is what a point costs a
  worker beyond its run (scheduling, the result's journey, writing and checking its
  directory), start-up excluded;
- the client's peak resident memory (``resource.getrusage(RUSAGE_SELF).ru_maxrss`` of the
  sweep's own process, taken as it exits: the worker processes are not counted) for a sweep
  of ``--memory-points`` points.

``--python`` and ``--pythonpath`` choose the vibrobox measured, so that another checkout (main's,
say) is measured the same way in the same session. A checkout whose ``vibrobox sweep`` has no
``--executor`` option is measured with what it has (its dask LocalCluster), named ``dask``.

Usage:
    python scripts/bench_sweeps.py                                   # this checkout
    python scripts/bench_sweeps.py --pythonpath /tmp/sweepbase/python --label main
    python scripts/bench_sweeps.py --executors inline,processes --points 200 --memory-points 0
    python scripts/bench_sweeps.py --size medium --points 100 --memory-points 0
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

#: The points measured: ``tiny`` (5 disks, a warm-up of 0.1 periods and a measurement of 0.5:
#: the sweep's machinery alone) and ``medium`` (one layer of 100 disks, 100 periods sampled 64
#: times each, profiles of 200 bins: about 0.06 s of engine time and 0.4 MB of files, whose
#: journey and writing a sweep pays per point).
POINTS = {
    "tiny": {"system.particles": 5, "run.warmup_periods": 0.1, "run.measure_periods": 0.5,
             "run.blocks": 2},
    "medium": {"system.layers": 1.0, "run.warmup_periods": 2.0, "run.measure_periods": 100.0,
               "run.blocks": 4, "run.samples_per_period": 64, "output.profile_bins": 200},
}

# Runs the CLI in this process and prints the process's peak RSS as it exits.
_DRIVER = (
    "import atexit, resource, runpy, sys\n"
    "atexit.register(lambda: print('MAXRSS_KIB', resource.getrusage(resource.RUSAGE_SELF)"
    ".ru_maxrss, file=sys.stderr))\n"
    "sys.argv = ['vibrobox', *sys.argv[1:]]\n"
    "runpy.run_module('vibrobox', run_name='__main__')\n"
)


def sweep_file(path: Path, points: int, size: str = "tiny") -> Path:
    """A sweep of ``points`` points of ``size`` (distinct seeds)."""
    lines = ['name = "bench"', "[set]"]
    lines += [f'"{k}" = {v!r}' for k, v in POINTS[size].items()]
    lines += ["[grid]", f"seed = {list(range(1, points + 1))!r}"]
    path.write_text("\n".join(lines) + "\n")
    return path


class Checkout:
    """How to run the vibrobox being measured."""

    def __init__(self, python: str, pythonpath: str | None) -> None:
        self.python = python
        self.env = dict(os.environ)
        if pythonpath:
            self.env["PYTHONPATH"] = os.pathsep.join(
                p for p in (pythonpath, self.env.get("PYTHONPATH", "")) if p)
        helptext = subprocess.run([python, "-m", "vibrobox", "sweep", "--help"],
                                  capture_output=True, text=True, env=self.env | {
                                      "COLUMNS": "200"}, check=True).stdout
        self.has_executor = "--executor" in helptext

    def sweep(self, spec: Path, out: Path, executor: str, workers: int) -> dict[str, float]:
        """Run one sweep; its wall time, peak client RSS and the runs' summed engine time."""
        args = ["sweep", str(spec), "--out", str(out), "--quiet", "--workers", str(workers)]
        if self.has_executor:
            args += ["--executor", executor]
        elif executor != "dask":
            raise SystemExit(f"this checkout has no --executor option: cannot run {executor}")
        t0 = time.perf_counter()
        proc = subprocess.run([self.python, "-c", _DRIVER, *args], capture_output=True,
                              text=True, env=self.env)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise SystemExit(f"sweep failed ({proc.returncode}):\n{proc.stderr}")
        rss = [line for line in proc.stderr.splitlines() if line.startswith("MAXRSS_KIB")]
        table = pd.read_parquet(out / "results.parquet")
        if not (table["status"] == "done").all():
            raise SystemExit(f"not every point is done in {out}")
        return {"wall": wall, "rss_mib": int(rss[-1].split()[1]) / 1024 if rss else float("nan"),
                "engine": float(table["wall_seconds"].sum()), "points": len(table)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--python", default=sys.executable)
    parser.add_argument("--pythonpath", default=None)
    parser.add_argument("--label", default="this checkout")
    parser.add_argument("--executors", default="inline,processes,dask")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--points", type=int, default=200)
    parser.add_argument("--size", choices=sorted(POINTS), default="tiny",
                        help="the points of the per-point measurement")
    parser.add_argument("--memory-points", type=int, default=10_000)
    parser.add_argument("--memory-executor", default="processes")
    parser.add_argument("--repeat", type=int, default=3, help="1-point sweeps per executor")
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = parser.parse_args()

    checkout = Checkout(args.python, args.pythonpath)
    executors = [e for e in args.executors.split(",") if e]
    if not checkout.has_executor:
        executors = ["dask"]
    work = Path(tempfile.mkdtemp(prefix="bench-sweeps-"))
    one = sweep_file(work / "one.toml", 1)
    many = sweep_file(work / "many.toml", args.points, args.size)
    record: dict[str, object] = {"label": args.label, "workers": args.workers,
                                 "points": args.points, "size": args.size, "executors": {}}
    try:
        for executor in executors:
            workers = 1 if executor == "inline" else args.workers
            starts = [checkout.sweep(one, work / f"one-{executor}-{i}", executor, workers)
                      for i in range(args.repeat)]
            start = min(s["wall"] for s in starts)
            run = checkout.sweep(many, work / f"many-{executor}", executor, workers)
            overhead = (workers * (run["wall"] - start) - run["engine"]) / (args.points - 1)
            record["executors"][executor] = {  # type: ignore[index]
                "startup_seconds": round(start, 3),
                "startup_all": [round(s["wall"], 3) for s in starts],
                "sweep_wall_seconds": round(run["wall"], 3), "workers": workers,
                "engine_seconds": round(run["engine"], 3),
                "overhead_per_point_seconds": round(overhead, 4),
                "client_rss_mib": round(run["rss_mib"], 1)}
            print(f"[{args.label}] {executor:9s} start-up {start:6.2f} s (1 point; "
                  f"min of {args.repeat}); {args.points} {args.size} points on {workers} "
                  f"worker(s): "
                  f"{run['wall']:6.2f} s, overhead {overhead:.4f} s per point; client "
                  f"{run['rss_mib']:.0f} MiB", flush=True)
        if args.memory_points:
            executor = args.memory_executor if checkout.has_executor else "dask"
            big = sweep_file(work / "big.toml", args.memory_points)
            run = checkout.sweep(big, work / "big", executor, args.workers)
            record["memory"] = {"executor": executor, "points": args.memory_points,
                                "wall_seconds": round(run["wall"], 1),
                                "client_peak_rss_mib": round(run["rss_mib"], 1)}
            print(f"[{args.label}] {args.memory_points} points ({executor}, {args.workers} "
                  f"workers): client peak RSS {run['rss_mib']:.0f} MiB, wall "
                  f"{run['wall']:.0f} s", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if args.json:
        args.json.write_text(json.dumps(record, indent=1) + "\n")


if __name__ == "__main__":
    main()
