"""Parameter sweeps: a grid of configs run in this process, on a pool of worker processes or
on dask.distributed, one directory per point.

How it works:

- :mod:`~vibrobox.sweep.spec`: a sweep file (TOML, see ``docs/sweeps.md``) names a base config
  (a path or an inline table), fixed overrides (``[set]``), a cartesian product (``[grid]``) and
  zipped lists (``[[zip]]``) over dotted config keys. :meth:`SweepSpec.points` expands it into
  validated configs.
- :mod:`~vibrobox.sweep.identity`: a point is identified by its *statepoint*, the complete
  resolved config as a nested dict (every default filled in, ``vibrobox_version`` left out).
  Its id is the md5 of the statepoint's JSON with sorted keys (the rule signac uses for its job
  ids), so ``points/`` is laid out like a signac workspace, and two sweeps that contain the same
  config share its directory.
- :mod:`~vibrobox.sweep.run`: :func:`run_points` gives the points that are not finished to an
  executor (:mod:`~vibrobox.sweep.executor`: ``inline`` in this process, ``processes``, a
  pool of one worker process per core, ``dask``, a LocalCluster or an existing scheduler;
  ``auto`` chooses), longest first, and tries a failed point once more.
- :mod:`~vibrobox.sweep.task`: what a worker does with a point: build the config, run it, write
  the point's directory, and send back only the small state (status, timings, summary,
  manifest); or the Result, for workers without the client's file system.
- :mod:`~vibrobox.sweep.store`: each point's directory is written atomically (a temporary name
  in ``points/``, renamed into place when complete), so a directory named by an id is always
  whole; the client checks a directory a worker reports. A point that fails twice gets a
  directory with its config, its statepoint and ``point.json`` holding the error; the sweep
  goes on. Every point directory ends with a ``manifest.json``
  (sizes and sha256 of its files, written last); a rerun skips the points whose files verify
  and runs the failed, damaged and missing ones again.
- :mod:`~vibrobox.sweep.outdir`: a sweep writes only into a new or empty directory, or one that
  holds the same sweep (same base config, no point dropped), unless forced.
- :mod:`~vibrobox.sweep.cluster`: the worker processes (the pool's, the LocalCluster's) do not
  re-run the user's script and ignore Ctrl-C; the sweep stops them itself.
- :mod:`~vibrobox.sweep.table`: :func:`collect` turns the point directories into one table (one
  row per point: parameters, every summary value with its error, timings), written as
  ``results.parquet`` and ``results.csv``; :func:`load_sweep` reads it back.
"""

from vibrobox.sweep.cluster import open_client
from vibrobox.sweep.identity import point_id, statepoint
from vibrobox.sweep.outdir import check_sweep_dir
from vibrobox.sweep.run import (
    MAX_ATTEMPTS,
    LogHook,
    ProgressHook,
    SweepProgress,
    SweepReport,
    estimated_cost,
    run_points,
    run_sweep,
)
from vibrobox.sweep.spec import SWEEP_VERSION, SweepPoint, SweepSpec
from vibrobox.sweep.store import (
    MANIFEST_FILE,
    POINT_FILE,
    POINTS,
    STATEPOINT_FILE,
    SWEEP_FILE,
    PointState,
    point_state,
    point_status,
    verify_point,
)
from vibrobox.sweep.table import (
    PARAMETER_COLUMNS,
    RESULTS_CSV,
    RESULTS_PARQUET,
    SUMMARY_COLUMNS,
    collect,
    load_sweep,
    parameters,
    write_table,
)

__all__ = [
    "MANIFEST_FILE",
    "MAX_ATTEMPTS",
    "PARAMETER_COLUMNS",
    "POINTS",
    "POINT_FILE",
    "RESULTS_CSV",
    "RESULTS_PARQUET",
    "STATEPOINT_FILE",
    "SUMMARY_COLUMNS",
    "SWEEP_FILE",
    "SWEEP_VERSION",
    "LogHook",
    "PointState",
    "ProgressHook",
    "SweepPoint",
    "SweepProgress",
    "SweepReport",
    "SweepSpec",
    "check_sweep_dir",
    "collect",
    "estimated_cost",
    "load_sweep",
    "open_client",
    "parameters",
    "point_id",
    "point_state",
    "point_status",
    "run_points",
    "run_sweep",
    "statepoint",
    "verify_point",
    "write_table",
]
