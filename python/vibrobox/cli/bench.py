"""``vibrobox bench``: time the engine on the cases of :mod:`vibrobox.bench`."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from vibrobox._version import __version__
from vibrobox.bench import CASES as BENCH_CASES
from vibrobox.cli.common import ERR, EXIT_ENGINE, EXIT_USAGE, OUT, fail
from vibrobox.errors import EngineError

__all__ = ["bench"]

_SHORT = {"pair_collision": "pair", "piston_collision": "piston", "lid_collision": "lid",
          "cell_crossing": "cell", "stale_pair": "stale", "piston_search": "search",
          "sample": "sample", "other": "other"}


def _read_baseline(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise fail(f"--baseline {path}: cannot read it ({exc.strerror})", EXIT_USAGE) from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise fail(f"--baseline {path}: not JSON ({exc}); save one with vibrobox bench --json",
                   EXIT_USAGE) from None
    if not isinstance(data, dict):
        raise fail(f"--baseline {path}: not a vibrobox bench report (save one with vibrobox "
                   f"bench --json)", EXIT_USAGE)
    return data


def bench(
    as_json: Annotated[bool, typer.Option("--json", help="Print the results as JSON.")] = False,
    quick: Annotated[
        bool, typer.Option("--quick", help="Small collision budgets (smoke test).")
    ] = False,
    case: Annotated[
        list[str] | None,
        typer.Option("--case", metavar="CASE", show_default=False,
                     help=f"Run only this case (repeatable): {', '.join(BENCH_CASES)}."),
    ] = None,
    baseline: Annotated[
        Path | None,
        typer.Option("--baseline", metavar="FILE", show_default=False,
                     help="A saved --json run: print this run's ratios against it."),
    ] = None,
) -> None:
    """Time the engine: 2D gases of 10^3 to 10^5 disks, a 3D gas, the paper's bed at n = 1 to 8
    in 2D and in 3D. Rates are per CPU second of the engine."""
    from vibrobox import bench as cases

    names = case or list(cases.CASES)
    unknown = [n for n in names if n not in cases.CASES]
    if unknown:
        raise fail(f"--case {', '.join(unknown)}: no such bench case; the cases are "
                   f"{', '.join(cases.CASES)}", EXIT_USAGE)
    base = _read_baseline(baseline) if baseline is not None else None
    try:
        report = cases.run_cases(
            names, quick, on_case=None if as_json else lambda n: ERR.print(f"running {n} ..."))
    except EngineError as exc:
        raise fail(f"engine error: {exc}", EXIT_ENGINE) from None
    except ImportError as exc:
        raise fail(str(exc), EXIT_ENGINE) from None
    ratios = None
    if base is not None:
        try:
            ratios = cases.compare(report, base)
        except ValueError as exc:
            raise fail(f"--baseline {baseline}: {exc}", EXIT_USAGE) from None
        report["baseline"] = {"file": str(baseline), "vibrobox_version": base.get(
            "vibrobox_version"), "ratios": ratios}
    if as_json:
        sys.stdout.write(json.dumps(report, indent=2) + "\n")
        return
    OUT.print(_figures_table(report, quick))
    if ratios is not None:
        OUT.print(_ratios_table(ratios, str(baseline)))


def _figures_table(report: dict[str, Any], quick: bool) -> Table:
    m = report["machine"]
    table = Table(title=f"vibrobox {__version__} bench" + (" (quick)" if quick else "")
                  + f" on {m['cpus']} x {m['cpu_model']}; rates per CPU second")
    for col in ("case", "N", "collisions", "coll/s", "events/s", "ev/coll", "event shares",
                "sim s/CPU s", "B/particle"):
        table.add_column(col, justify="left" if col in ("case", "event shares") else "right")
    for r in report["cases"]:
        if "skipped" in r:
            table.add_row(r["name"], "", "", "", "", "", f"skipped: {r['skipped']}", "", "")
            continue
        shares = ", ".join(f"{_SHORT[k]} {v:.0%}" for k, v in r["event_shares"].items()
                           if v >= 0.005)
        table.add_row(r["name"], str(r["particles"]), f"{r['collisions']:,}",
                      f"{r['collisions_per_second']:.3g}", f"{r['events_per_second']:.3g}",
                      f"{r['events_per_collision']:.2f}", shares,
                      f"{r['simulated_seconds_per_cpu_second']:.3g}",
                      f"{r['bytes_per_particle']:.0f}")
    return table


def _ratios_table(ratios: dict[str, dict[str, float]], path: str) -> Table:
    from vibrobox.bench import RATIO_FIELDS

    table = Table(title=f"this run / {path}")
    table.add_column("case")
    heads = {"collisions_per_second": "coll/s", "events_per_second": "events/s",
             "events_per_collision": "ev/coll", "simulated_seconds_per_cpu_second": "sim s/CPU s",
             "bytes_per_particle": "B/particle"}
    for field, _ in RATIO_FIELDS:
        table.add_column(heads[field], justify="right")
    for name, row in ratios.items():
        table.add_row(name, *(f"{row[f]:.3g}" if math.isfinite(row[f]) else "-"
                              for f, _ in RATIO_FIELDS))
    if not ratios:
        table.add_row("(no case in common)", *("" for _ in RATIO_FIELDS))
    return table
