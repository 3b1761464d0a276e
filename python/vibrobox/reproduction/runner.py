"""The reproduction's runner: run (or reuse) the sweeps of the targets, then derive each
target's tables, check its claims and draw its figures.

How it works:

- A target (``fig1`` … ``gamma``, ``convergence``, or ``all``) names the sweeps of
  :mod:`vibrobox.reproduction.studies`. Their points run on an executor of
  :mod:`vibrobox.sweep.executor` (with dask, on one client for every target), all in one points
  folder (``RUNS/points``, by default ``OUT/runs/points``), so a point shared by several
  targets runs once, and a rerun reuses every finished point.
- For each sweep, ``OUT/sweeps/NAME.toml`` records it (``vibrobox sweep`` runs it again) and
  ``OUT/tables/NAME.csv`` / ``.parquet`` hold its results table (one row per point).
- Each target's module (:data:`TARGETS`) derives its tables (``OUT/tables/``), checks the
  paper's claims about it (they go to ``OUT/claims.json`` and ``OUT/claims.md``: claim,
  measured, verdict) and draws its figures (``OUT/TARGET.png`` and ``.pdf``); a figure that
  fails to draw does not lose the target's claims. ``all`` runs the targets one after
  another, so the figures already drawn survive an interruption.
- ``OUT/timing.json`` records, per target, the points run and skipped, the wall time of this
  call and the CPU time of every point (summed over the tables, so it counts the runs however
  many calls they took), plus the machine.
"""

from __future__ import annotations

import json
import os
import platform
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager, ExitStack, nullcontext
from pathlib import Path
from types import ModuleType
from typing import Any

from vibrobox.io.atomic import make_dirs, write_text, write_with
from vibrobox.io.writers import json_text
from vibrobox.observables import count_names
from vibrobox.reproduction import (
    convergence,
    dim3,
    fig1,
    fig2,
    fig3,
    fig4,
    gamma,
    gap,
    rough,
    studies,
    tc,
    waveform,
    width,
)
from vibrobox.reproduction.context import Context, write_derived
from vibrobox.sweep import (
    POINTS,
    ProgressHook,
    collect,
    open_client,
    point_status,
    run_points,
    write_table,
)
from vibrobox.sweep.executor import choose

__all__ = ["TARGETS", "TARGET_NAMES", "machine_description", "reproduce"]

#: Every target, in the order ``all`` runs them.
TARGET_NAMES: tuple[str, ...] = tuple(studies.TARGETS)


#: Each target's module: ``tables(ctx)``, ``claims(ctx, derived)``, ``draw(ctx, derived)``.
TARGETS: dict[str, ModuleType] = {
    "fig1": fig1, "fig2": fig2, "fig3": fig3, "fig4": fig4, "convergence": convergence,
    "tc": tc, "gap": gap, "width": width, "rough": rough, "gamma": gamma, "dim3": dim3,
    "waveform": waveform,
}


def machine_description() -> dict[str, Any]:
    """The machine: host, processor, cores, memory, Python."""
    info: dict[str, Any] = {"host": platform.node(), "system": platform.platform(),
                            "python": platform.python_version(), "cores": os.cpu_count()}
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["processor"] = line.split(":", 1)[1].strip()
                    break
        with open("/proc/meminfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("MemTotal"):
                    info["memory_gib"] = round(int(line.split()[1]) / 2**20, 1)
                    break
    except OSError:
        pass
    return info


def _load_json(path: Path, default: Any) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return default


def _write_json(path: Path, value: Any) -> None:
    write_text(path, json_text(value, sort_keys=False))


def reproduce(targets: Sequence[str], out: str | Path, *, quick: bool = False,
              runs: str | Path | None = None, scheduler: str | None = None,
              workers: int | None = None, executor: str = "auto", draw: bool = True,
              progress: Callable[[str], AbstractContextManager[ProgressHook | None]]
              | None = None,
              log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run the sweeps of ``targets`` (``"all"`` for every one) and draw their figures.

    Args:
        targets: target names, or ``["all"]``.
        out: where figures, tables, sweep files, claims and timing go.
        quick: the reduced scale (:data:`vibrobox.reproduction.studies.QUICK`).
        runs: where the point directories go (default ``OUT/runs``).
        scheduler, workers: as for :func:`vibrobox.sweep.open_client`.
        executor: as for :func:`vibrobox.sweep.run_points`; ``auto`` is dask with a scheduler,
            else chosen for each target's points.
        draw: draw figures and check claims after the runs.
        progress: ``progress(target)`` gives a context manager that yields the progress
            callback for that target's points.
        log: where one-line messages go.

    Returns:
        the timing record (also written to ``OUT/timing.json``).
    """
    names = list(TARGET_NAMES) if "all" in targets else list(dict.fromkeys(targets))
    unknown = [t for t in names if t not in studies.TARGETS]
    if unknown:
        raise ValueError(f"unknown target(s) {', '.join(unknown)} "
                         f"(known: {', '.join(TARGET_NAMES)}, all)")
    scale = studies.QUICK if quick else studies.FULL
    out = Path(out)
    runs_dir = Path(runs) if runs is not None else out / "runs"
    points_dir = runs_dir / POINTS
    for sub in ("tables", "sweeps"):
        make_dirs(out / sub)
    make_dirs(points_dir)
    gitignore = out / ".gitignore"
    if runs is None and not gitignore.exists():
        write_text(gitignore, "# raw point directories (time series, profiles): not committed\n"
                              "runs/\n")

    timing_path = out / "timing.json"
    timing = _load_json(timing_path, {})
    timing.setdefault("targets", {})
    timing["scale"] = scale.name
    timing["machine"] = machine_description()
    claims_path = out / "claims.json"
    claims_all = _load_json(claims_path, [])

    t_start = time.perf_counter()
    specs_by_target = {t: studies.sweeps_for(t, scale) for t in names}
    stack = ExitStack()
    clients: list[Any] = []

    use_dask = executor == "dask" or (executor == "auto" and bool(scheduler))
    choose(executor, points=0, cost=0.0, scheduler=scheduler)  # refuses a bad pairing now

    def client_for(points: Sequence[Any]) -> Any:
        """The dask client, opened when the first point that is not finished needs it."""
        if not use_dask:
            return None
        if not clients and any(point_status(points_dir, p.id) != "done" for p in points):
            clients.append(stack.enter_context(open_client(scheduler, workers)))
        return clients[0] if clients else None

    with stack:
        for target in names:
            specs = specs_by_target[target]
            t0 = time.perf_counter()
            points: dict[str, Any] = {}
            for spec in specs:
                write_text(out / "sweeps" / f"{spec.name}.toml", spec.to_toml())
                for p in spec.points():
                    points.setdefault(p.id, p)
            report = None
            if points:
                log(f"[{target}] {len(points)} points")
                with (progress(target) if progress else nullcontext(None)) as hook:
                    todo = list(points.values())
                    report = run_points(todo, points_dir, client=client_for(todo),
                                        executor="dask" if use_dask else executor,
                                        workers=workers, progress=hook)
                    if report.interrupted:  # Ctrl-C: run_points stops and returns
                        raise KeyboardInterrupt
            tables = {}
            for spec in specs:
                table = collect(spec.points(), points_dir)
                write_table(table, out / "tables", spec.name)
                tables[spec.name] = table
            wall = time.perf_counter() - t0
            record = timing["targets"].get(target, {})
            cpu_total = sum(float(t["cpu_seconds"].fillna(0).sum()) for t in
                            _distinct_tables(tables))
            record.update({
                "points": len(points),
                "skipped": report.skipped if report else 0,
                "run": report.done if report else 0,
                "failed": report.failed if report else 0,
                "wall_seconds_this_call": round(wall, 2),
                "cpu_seconds_all_points": round(cpu_total, 2),
            })
            # The wall time of the call that ran most of the points is the one to report.
            if report and report.done and report.done >= record.get("run_wall_points", 0):
                record["run_wall_seconds"] = round(report.wall_seconds, 2)
                record["run_wall_points"] = report.done
            timing["targets"][target] = record
            if report and report.failed:
                log(f"[{target}] {report.failed} point(s) failed: "
                    + "; ".join(list(report.errors.values())[:3]))
            if report and report.interrupted:
                _write_json(timing_path, timing)
                raise KeyboardInterrupt
            if draw:
                ctx = Context(target=target, scale=scale, out=out, points_dir=points_dir,
                              sweeps={s.name: s for s in specs}, tables=tables)
                claims_all = _check_target(ctx, out, claims_all, log)
            _write_json(timing_path, timing)
            order = {t: i for i, t in enumerate(TARGET_NAMES)}
            claims_all.sort(key=lambda c: order.get(c.get("target"), 99))
            _write_json(claims_path, claims_all)
            _write_claims_md(out / "claims.md", claims_all)
    timing["last_call_wall_seconds"] = round(time.perf_counter() - t_start, 2)
    _write_cost_tables(out)
    _write_json(timing_path, timing)
    return timing


def _check_target(ctx: Context, out: Path, claims_all: list[dict[str, Any]],
                  log: Callable[[str], None]) -> list[dict[str, Any]]:
    """Derive the target's tables, check its claims, draw its figures; returns the claims of
    every target with this one's replaced. A failure is logged and kept in
    ``OUT/TARGET.error.txt``; it does not stop the other targets."""
    module = TARGETS[ctx.target]
    err_file = out / f"{ctx.target}.error.txt"
    stage = "deriving tables"
    try:
        derived = module.tables(ctx)
        write_derived(ctx, derived)
        stage = "checking claims"
        module.claims(ctx, derived)
        claims_all = [c for c in claims_all if c.get("target") != ctx.target]
        claims_all.extend(ctx.claims)
        stage = "drawing"
        module.draw(ctx, derived)
        log(f"[{ctx.target}] figures drawn, {len(ctx.claims)} claims checked")
    except Exception as exc:  # noqa: BLE001 - one broken figure must not stop all
        log(f"[{ctx.target}] {stage} failed: {type(exc).__name__}: {exc}")
        write_text(err_file, traceback.format_exc())
    else:
        if err_file.exists():
            err_file.unlink()
    return claims_all


def _write_cost_tables(out: Path) -> None:
    """Where the time goes: CPU time and events by sweep (``tables/cost-by-sweep.csv``) and the
    30 most expensive points (``tables/cost-slowest-points.csv``), from the sweep tables in
    ``OUT/tables`` (each point counted once)."""
    import pandas as pd

    frames = []
    for path in sorted((out / "tables").glob("*.parquet")):
        frame = pd.read_parquet(path)
        if "point_id" in frame.columns and "cpu_seconds" in frame.columns:
            frames.append(frame.assign(sweep=path.stem))
    if not frames:
        return
    every = pd.concat(frames, ignore_index=True)
    every = every[every["status"] == "done"]
    # The engine's event counts (the number of disks is not a cost).
    counts = [c for c in count_names() if c != "particles"]
    by_sweep = every.groupby("sweep").agg(points=("point_id", "size"),
                                          cpu_seconds=("cpu_seconds", "sum"),
                                          simulated_seconds=("simulated_seconds", "sum"),
                                          **{c: (c, "sum") for c in counts})
    write_with(out / "tables" / "cost-by-sweep.csv",
               lambda p: by_sweep.reset_index().to_csv(p, index=False))
    distinct = every.drop_duplicates("point_id")
    cols = ["sweep", "point_id", "collisions.law", "collisions.restitution", "system.gravity",
            "system.layers", "system.width", "piston.frequency", "piston.amplitude",
            "run.measure_periods", "cpu_seconds", "wall_seconds", "simulated_seconds",
            *counts, "events_per_second"]
    slowest = distinct.sort_values("cpu_seconds", ascending=False).head(30)[cols]
    write_with(out / "tables" / "cost-slowest-points.csv",
               lambda p: slowest.to_csv(p, index=False))
    total = {"points": len(distinct),
             "cpu_seconds": float(distinct["cpu_seconds"].sum()),
             "events": int(distinct["events"].sum()),
             "collisions": int(distinct["collisions"].sum())}
    _write_json(out / "tables" / "cost-total.json", total)


def _distinct_tables(tables: dict[str, Any]) -> Iterator[Any]:
    """The tables with each point counted once (sweeps of a target may share points)."""
    seen: set[str] = set()
    for table in tables.values():
        mask = ~table["point_id"].isin(seen)
        seen.update(table["point_id"].tolist())
        yield table[mask]


def _write_claims_md(path: Path, claims: list[dict[str, Any]]) -> None:
    lines = ["| target | claim (paper) | measured (vibrobox) | verdict | why / note |",
             "|---|---|---|---|---|"]
    for c in claims:
        cells = [c.get("target", ""), c.get("claim", ""), c.get("measured", ""),
                 c.get("verdict", ""), c.get("note", "")]
        lines.append("| " + " | ".join(str(x).replace("|", "\\|").replace("\n", " ")
                                       for x in cells) + " |")
    write_text(path, "\n".join(lines) + "\n")
