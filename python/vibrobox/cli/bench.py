"""``vibrobox bench``: time the engine on the cases of :mod:`vibrobox.bench`."""

from __future__ import annotations

import json
import sys
from typing import Annotated

import typer
from rich.table import Table

from vibrobox._version import __version__
from vibrobox.bench import CASES as BENCH_CASES
from vibrobox.cli.common import ERR, EXIT_ENGINE, EXIT_USAGE, OUT, fail
from vibrobox.errors import EngineError

__all__ = ["bench"]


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
) -> None:
    """Time the engine: elastic-periodic (10 000 elastic disks) and paper-bed (n = 4, r(v))."""
    from vibrobox import bench as cases

    names = case or list(cases.CASES)
    unknown = [n for n in names if n not in cases.CASES]
    if unknown:
        raise fail(f"--case {', '.join(unknown)}: no such bench case; the cases are "
                   f"{', '.join(cases.CASES)}", EXIT_USAGE)
    try:
        results = []
        for name in names:
            if not as_json:
                ERR.print(f"running {name} ...")
            results.append(cases.run_case(cases.CASES[name], quick))
    except EngineError as exc:
        raise fail(f"engine error: {exc}", EXIT_ENGINE) from None
    except ImportError as exc:
        raise fail(str(exc), EXIT_ENGINE) from None
    if as_json:
        sys.stdout.write(json.dumps(results, indent=2) + "\n")
        return
    table = Table(title=f"vibrobox {__version__} bench" + (" (quick)" if quick else ""))
    for col in ("case", "N", "collisions", "coll/s", "events/s", "sim s/s", "B/disk"):
        table.add_column(col, justify="left" if col == "case" else "right")
    for r in results:
        table.add_row(r["name"], str(r["particles"]), f"{r['collisions']:,}",
                      f"{r['collisions_per_second']:.3g}", f"{r['events_per_second']:.3g}",
                      f"{r['simulated_seconds_per_wall_second']:.3g}",
                      f"{r['bytes_per_particle']:.0f}")
    OUT.print(table)
