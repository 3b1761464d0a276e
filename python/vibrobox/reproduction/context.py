"""What every target of the reproduction gets: the :class:`Context` (where things are, the
tables of its sweeps, the claims recorded so far) and small helpers shared by the targets'
tables and claims. No matplotlib here."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibrobox.io.atomic import write_with
from vibrobox.reproduction.studies import Scale
from vibrobox.sweep import SweepSpec

__all__ = ["Context", "Derived", "done", "fmt", "momentum_claim", "point_dir", "point_label",
           "write_derived"]

#: A target's derived tables, by the stem of their file in ``OUT/tables``.
Derived = dict[str, Any]


@dataclass
class Context:
    """Where a target's files are and the tables of its sweeps."""

    target: str
    scale: Scale
    out: Path
    points_dir: Path
    sweeps: dict[str, SweepSpec]
    tables: dict[str, pd.DataFrame]
    claims: list[dict[str, Any]] = field(default_factory=list)

    def claim(self, claim: str, measured: str, verdict: str, note: str = "",
              key: str = "") -> None:
        """Record a claim of the paper with what was measured. ``verdict`` is ``"agrees"``,
        ``"partly"``, ``"disagrees"`` or ``"n/a"`` (nothing to compare)."""
        self.claims.append({"target": self.target, "key": key, "claim": claim,
                            "measured": measured, "verdict": verdict, "note": note})


def write_derived(ctx: Context, derived: Derived) -> None:
    """Write the DataFrames of ``derived`` as ``OUT/tables/STEM.csv``."""
    for stem, frame in derived.items():
        if isinstance(frame, pd.DataFrame):
            write_with(ctx.out / "tables" / f"{stem}.csv", _csv_writer(frame))


def _csv_writer(frame: pd.DataFrame) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        frame.to_csv(path, index=False)

    return write


def done(table: pd.DataFrame) -> pd.DataFrame:
    """The rows of the points that finished."""
    return table[table["status"] == "done"]


def fmt(x: float | None, digits: int = 3) -> str:
    """A number for a claim's text (``nan`` for a missing one)."""
    return "nan" if x is None or not np.isfinite(x) else f"{x:.{digits}g}"


def momentum_claim(ctx: Context, deviation: pd.Series, claim: str, key: str) -> None:
    """vibrobox's own check that P_piston − P_lid is the weight (per length or area): the largest
    relative ``deviation`` over the points, within 5 % at every point to agree (nothing when
    there are no points)."""
    if len(deviation):
        ctx.claim(claim, f"largest relative deviation {fmt(float(deviation.abs().max()))} over "
                  f"{len(deviation)} points",
                  "agrees" if deviation.abs().max() < 0.05 else "partly", key=key,
                  note="criterion: within 5 % at every point")


def point_dir(ctx: Context, table: pd.DataFrame, **match: Any) -> Path | None:
    """The directory of the first finished point of ``table`` whose columns equal ``match``."""
    sel = table
    for col, value in match.items():
        sel = sel[sel[col] == value]
    sel = done(sel)
    if sel.empty:
        return None
    return ctx.points_dir / str(sel["point_id"].iloc[0])


def point_label(row: pd.Series) -> str:
    """A short name of a point: its law, n and f (and g = 0 when so)."""
    law = "r(v)" if row["collisions.law"] == "mcnamara-falcon" else \
        f"r={row['collisions.restitution']:g}"
    g = "g=0, " if row["system.gravity"] == 0 else ""
    return f"{g}{law}, n={row['system.layers']:g}, f={row['piston.frequency']:g}"
